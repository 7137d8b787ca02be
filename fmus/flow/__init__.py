"""Water-current disturbance FMU (build/fmus/flow.fmu); see README.md."""
