"""What a stepping loop is to the master: something that runs base steps (:class:`Stepper`)
and says where an FMU call failed (:class:`StepFailed`). Both loops (python_loop.py, and
c_loop.py over c_loop.c) are one."""

from __future__ import annotations

from typing import Protocol


class Stepper(Protocol):
    """A stepping loop: python_loop.PythonLoop, or c_loop.Plan in C."""

    def run(self, k0: int, k1: int) -> None:
        """Base steps k0 .. k1-1, with no event step inside; raises StepFailed."""


class StepFailed(Exception):
    """An FMU call in a stepping loop returned fmi2Discard or worse at base step ``k``; the
    steps before ``k`` are complete. The master turns it into a SimulationError."""

    def __init__(self, k: int, comp: int, call: str, status: int):
        self.k, self.comp, self.call, self.status = k, comp, call, status
        super().__init__(f"{call} of component {comp} returned {status} at step {k}")
