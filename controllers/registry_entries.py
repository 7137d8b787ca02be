"""Registry entries (see fmus/registry.py) for the FMUs made from CasADi blocks."""

from __future__ import annotations

from pathlib import Path

from . import examples
from .casadi_fmu import block_sources


def _entry(make_block):
    def make(workdir: Path):
        return block_sources(make_block(), workdir)
    make.__doc__ = make_block.__doc__
    return make


msd_plant = _entry(examples.msd_plant)
pid = _entry(examples.pid)
gain = _entry(examples.gain)
ramp = _entry(examples.ramp)
gain3 = _entry(examples.gain3)
