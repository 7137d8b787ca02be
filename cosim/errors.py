"""Errors the CLI reports as one clear line each (no traceback)."""

from __future__ import annotations


class CosimError(Exception):
    """Base of every error the user can cause or must be told about."""


class ScenarioError(CosimError):
    """One or more problems in a scenario; each problem is one line 'file:line:col: what'."""

    def __init__(self, problems: list[str]):
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))


class FmuLoadError(CosimError):
    """An FMU file is missing, corrupt or not an FMI 2.0 Co-Simulation FMU."""


class SimulationError(CosimError):
    """An FMU call failed during a run; names the component, the call and the time."""

    def __init__(self, message: str, time: float | None = None):
        self.time = time
        super().__init__(message)


class UsageError(CosimError):
    """A command-line argument that cannot work (an --out that cannot be written, ...);
    reported before anything runs, exit code 2 like a scenario error."""


class InfrastructureError(CosimError):
    """The machinery, not the model, failed: the Dask scheduler or workers were lost, runs were
    cancelled. What finished is stored; running the same command again goes on. Exit code 4."""
