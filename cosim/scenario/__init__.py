"""Scenarios: the data model, the YAML loader and the resolution against the FMUs.

- :mod:`.model`: the data classes (:class:`Scenario` and its parts, :class:`ResolvedScenario`);
  plain data that any loader can produce, with optional source positions.
- :mod:`.parse`: scenario YAML -> :class:`Scenario` (variants), with :mod:`.yamlpos` for
  file:line:col positions; :mod:`.ssp`: SSP 1.0 packages to and from it; :mod:`.files`:
  ``load_scenario`` of either, by suffix.
- :mod:`.overrides`: values given from outside the file (``--set``, a study's points,
  ``Master.rerun``), one way before or after resolution.
- :mod:`.resolve`: :class:`Scenario` -> :class:`ResolvedScenario`, in named steps, with
  :mod:`.timegrid` (times against the step grid) and :mod:`.graph` (feedthrough order,
  algebraic loops).
- :mod:`.problems`: every problem collected and reported at once, one line each.
"""

from .files import load_scenario
from .model import (ComponentSpec, Connection, EventSpec, Pos, ResolvedScenario, Scenario,
                    SourcePos, Value)
from .overrides import apply_sets
from .parse import BASE, apply_variant
from .problems import suggest
from .resolve import resolve, resolve_fmu

__all__ = ["BASE", "ComponentSpec", "Connection", "EventSpec", "Pos", "ResolvedScenario",
           "Scenario", "SourcePos", "Value", "apply_sets", "apply_variant", "load_scenario",
           "resolve", "resolve_fmu", "suggest"]
