"""Registry entries (fmus/registry.py) of the outer-loop FMUs: admittance, IK, task generator."""

from __future__ import annotations

from pathlib import Path

from .casadi_fmu import block_sources


def admittance(workdir: Path):
    """build/fmus/admittance.fmu: traditional / variable admittance (eqs. 3, 21-24)."""
    from .admittance import admittance as make
    return block_sources(make(), workdir)


def ik(workdir: Path):
    """build/fmus/ik.fmu: damped least-squares differential IK of the tool tip."""
    from .ik import ik as make
    return block_sources(make(), workdir)


def task(workdir: Path):
    """build/fmus/task.fmu: point / path inspection trajectories and desired force."""
    from .task import task as make
    return block_sources(make(), workdir)
