"""The co-simulation master, scenarios, results, metrics, sweeps, reports and the CLI."""
