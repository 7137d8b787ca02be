"""Registry entries (fmus/registry.py) of the inner-loop FMUs: ft_estimator, position_controller."""

from __future__ import annotations

from pathlib import Path

from .casadi_fmu import block_sources


def _wrench_units(sources, name: str) -> None:
    """Per-element units of a 6-vector wrench: N for elements 1-3, N.m for 4-6.

    A BlockBuilder port has one unit; the GUID is already fixed, so only the XML changes.
    """
    for v in sources.interface.variables:
        if v.name.startswith(name + "["):
            v.unit = "N" if int(v.name[len(name) + 1:-1]) <= 3 else "N.m"


def ft_estimator(workdir: Path):
    """F/T estimator, eq. (13) (controllers/ft_estimator.py)."""
    from .ft_estimator import ft_estimator_block

    sources, extra = block_sources(ft_estimator_block(), workdir)
    _wrench_units(sources, "ft_raw_S")
    _wrench_units(sources, "F_ext_B")
    return sources, extra


def position_controller(workdir: Path):
    """CTC / CTC-USDE / CTC-USDE-ST (controllers/position_controller.py)."""
    from .position_controller import position_controller_block

    sources, extra = block_sources(position_controller_block(), workdir)
    for name in ("F_ext_B", "F_ef"):
        _wrench_units(sources, name)
    return sources, extra
