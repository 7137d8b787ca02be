"""The co-simulation master, scenarios, results, metrics, sweeps, reports and the CLI.

From Python: :func:`simulate` runs a scenario and returns its recording as arrays (like
``fmpy.simulate_fmu``), :func:`load_study` reads a sweep's or tuning's runs as a table
(``cosim/api.py``)."""

from .api import SimulationResult, StudyTable, load_study, simulate

__all__ = ["SimulationResult", "StudyTable", "load_study", "simulate"]
