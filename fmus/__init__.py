"""FMU build toolchain (C templates, packing, build cache) and the non-controller FMUs."""
