"""Command-line drivers: sph run, schemes, plot, bench."""
