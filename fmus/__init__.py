"""FMU build toolchain (shared C in c/, packing, build cache) and the non-controller FMUs."""
