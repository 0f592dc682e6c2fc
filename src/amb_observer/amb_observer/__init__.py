"""amb_observer core library."""
