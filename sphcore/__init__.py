"""sphcore: the compiled core of the SPH package (particles, kernels, neighbours, time integration, I/O)."""
