"""CasADi definitions of the controllers and their export to FMI 2.0 Co-Simulation FMUs."""
