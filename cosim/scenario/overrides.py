"""Values given to a scenario from outside its file, one way for all of them.

Text ``component.variable=value`` (``--set``, a study's point or case, a tuner's trial) is
read into :class:`~.model.Value` by :func:`read_sets`, and a mapping ``{"comp.var": value}``
(``Master.rerun``) by :func:`values_of`. Either is then laid over the scenario through the
checks and coercion of resolution (:func:`.resolve.assign_value`: a known component, a
variable that may be set, not connected, a value of its type), at one of two moments:

* :func:`apply_sets`, before resolution: the values join the component's own (later ones win;
  ``scenario.stop_time`` is the scenario's);
* :func:`override_values`, after it: over ``ResolvedScenario.values``, for a master that runs
  again or a study's worker that keeps one resolution and lays each point over it.

The same value is refused with the same line at either moment.
"""

from __future__ import annotations

import re

import yaml

from .model import ResolvedScenario, Scenario, SourcePos, Value
from .problems import Problems, number, suggest
from .resolve import assign_value

#: the numbers YAML 1.1 reads the same way: an int without a leading zero (YAML reads 010 as
#: octal), a float with a point and a signed exponent if any (YAML reads 1.5e3 as a string)
_INT = re.compile(r"^[+-]?(0|[1-9]\d*)$")
_FLOAT = re.compile(r"^([+-]?\d+\.\d*|\.\d+)([eE][+-]\d+)?$")


def plain_number(text: str):
    """A --set value that is a plain decimal number, as YAML would read it, without the YAML
    parser (a sweep reads thousands); None for anything else."""
    t = text.strip()
    if _INT.match(t):
        return int(t)
    if _FLOAT.match(t):
        return float(t)
    return None


def _value(key: str, value, pos: SourcePos, p: Problems) -> Value | None:
    comp, dot, var = str(key).strip().partition(".")
    if not dot or not comp or not var:
        p.add(pos, f"{key!r} must be 'component.variable'")
        return None
    return Value(comp, var, value, pos)


def read_sets(sets: list[str], origins: dict[str, str] | None = None) -> list[Value]:
    """``comp.var=value`` texts -> Values (value read as YAML: numbers, lists, booleans), each
    placed at ``--set TEXT`` or, when ``origins`` names where it was written (a study file's
    ``file:line:col: cases.x``), there. A ScenarioError lists every one that cannot be read."""
    p = Problems()
    out = []
    for s in sets:
        where = (origins or {}).get(s) or f"--set {s}"
        key, eq, text = s.partition("=")
        if not eq:
            p.add(where, "expected component.variable=value")
            continue
        value = plain_number(text)
        if value is None:
            try:
                value = yaml.safe_load(text)
            except yaml.YAMLError:
                p.add(where, f"cannot read the value {text!r}")
                continue
        v = _value(key, value, where, p)
        if v is not None:
            out.append(v)
    p.raise_if_any()
    return out


def values_of(mapping: dict[str, object], what: str = "rerun value") -> list[Value]:
    """``{"comp.var": value}`` -> Values, each placed at ``WHAT comp.var``."""
    p = Problems()
    out = [_value(k, x, f"{what} {k}", p) for k, x in mapping.items()]
    p.raise_if_any()
    return out


def add_value(scenario: Scenario, v: Value, p: Problems) -> None:
    """``v`` joins its component's values (checked against the FMU at resolution)."""
    comp = scenario.components.get(v.component)
    if comp is None:
        p.add(v.pos, f"unknown component {v.component!r}"
                     f"{suggest(v.component, scenario.components)}")
        return
    comp.values.append(v)  # later values win


def apply_sets(scenario: Scenario, sets: list[str], origins: dict[str, str] | None = None
               ) -> None:
    """``--set comp.var=value`` overrides before resolution (see :func:`read_sets`);
    ``scenario.stop_time=T`` sets the stop time."""
    p = Problems()
    for v in read_sets(sets, origins):
        if v.component == "scenario" and v.variable == "stop_time":
            scenario.stop_time = number(v.value, v.pos, "stop_time", p, positive=True,
                                        allow_zero=False) or scenario.stop_time
            scenario.pos["stop_time"] = v.pos
            continue
        add_value(scenario, v, p)
    p.raise_if_any()


def override_values(resolved: ResolvedScenario, values: list[Value]
                    ) -> dict[str, dict[str, object]]:
    """``resolved.values`` with ``values`` over them, checked as a scenario's own are."""
    p = Problems()
    out = {c: dict(v) for c, v in resolved.values.items()}
    sources = {(c.dst, c.dst_var): c for c in resolved.connections}
    for v in values:
        assign_value(out, resolved.models, sources, v, p)
    p.raise_if_any()
    return out
