"""Any scenario file -> :class:`~.model.Scenario`: a YAML scenario (:mod:`.parse`) or an SSP 1.0
package (``.ssp``, :mod:`.ssp`), chosen by the file's suffix."""

from __future__ import annotations

from pathlib import Path

import cosim.scenario.parse as parse
from .model import Scenario
from .ssp import load_ssp


def load_scenario(path, variant: str | None = None, sets: list[str] | None = None) -> Scenario:
    """Read a scenario file; apply a variant and ``--set`` overrides (``.ssp``: no variants)."""
    if Path(path).suffix.lower() == ".ssp":
        return load_ssp(path, variant=variant, sets=sets)
    return parse.load_scenario(path, variant=variant, sets=sets)
