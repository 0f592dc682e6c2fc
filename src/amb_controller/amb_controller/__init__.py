"""amb_controller core library."""
