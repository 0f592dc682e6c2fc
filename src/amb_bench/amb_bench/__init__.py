"""amb_bench core library."""
