"""Co-simulation of FMI 2.0 co-simulation FMUs with fixed communication steps, and the `cosim` CLI."""
