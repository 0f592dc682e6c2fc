"""amb_plant core library."""
