"""Plant identification: replay a recorded run's commands into an FMU, fit chosen parameters to
the measured signals, validate on held-out logs, report (docs/identification.md)."""
