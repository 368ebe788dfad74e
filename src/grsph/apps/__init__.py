"""The applications on top of the library: command-line entry points, plots, benchmarks, doc generation."""
