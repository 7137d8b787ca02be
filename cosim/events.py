"""Manipulators of a run: they set values on components from outside the stepping loops.

``ValueSetter`` sets values on a component's FMU (the scenario's values at set-up, events
during the run) and mirrors the recorded ones into the signal vector. ``EventQueue`` holds the
scenario's events: at its base step, an event sets values (inputs, tunable parameters) before
that step's passes. The stepping loops never look at events: the master runs them up to the
next event step (``next_stop``), applies what is due there (``apply_due``) and goes on.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from .fmu_instance import FmuInstance

# apply(component, {variable: value}, t): sets the values on that component's FMU
ApplyValues = Callable[[str, dict[str, object], float], None]


class ValueSetter:
    """Sets scalar values on components' FMUs, one fmi2Set<Type> call per type."""

    def __init__(self, instances: dict[str, FmuInstance], mirrored: dict[tuple[str, str], int],
                 signals: np.ndarray):
        self.instances, self.mirrored, self.signals = instances, mirrored, signals

    def __call__(self, comp: str, values: dict[str, object], t: float) -> None:
        inst = self.instances[comp]
        info, slave = inst.info, inst.slave
        by_type: dict[str, tuple[list[int], list]] = {}
        for n, v in values.items():
            vi = info.variables[n]
            slot = self.mirrored.get((comp, n))
            if slot is not None:  # the recording reads it from the signal vector
                self.signals[slot] = v
            vrs, vals = by_type.setdefault(vi.type, ([], []))
            vrs.append(vi.vr)
            vals.append(v)
        for type_, (vrs, vals) in by_type.items():
            fn = {"Real": slave.setReal, "Integer": slave.setInteger,
                  "Boolean": slave.setBoolean, "String": slave.setString}[type_]
            if type_ == "String":  # fmpy's setString encodes them
                vals = [str(v) for v in vals]
            try:
                fn(vrs, vals)
            except Exception as e:  # fmpy raises on a status above fmi2Warning
                raise inst.call_failed(f"fmi2Set{type_}", getattr(e, "status", 3), t) from None


class EventQueue:
    """Pending events by base step, in scenario order within a step."""

    def __init__(self, events: list[tuple[float, list[tuple[str, str, object]]]], base: float,
                 apply: ApplyValues):
        self.base, self.apply = base, apply
        pending = []
        for t_ev, sets in events:
            grouped: dict[str, dict[str, object]] = {}
            for comp, var, value in sets:
                grouped.setdefault(comp, {})[var] = value
            pending.append((int(round(t_ev / base)), grouped))
        # a stable sort keeps scenario order among events of one step; none before step 0
        self.pending = [e for e in sorted(pending, key=lambda e: e[0]) if e[0] >= 0]

    def apply_due(self, k: int) -> None:
        """Apply (and drop) every pending event due at base step k."""
        pending = self.pending
        while pending and pending[0][0] == k:
            _, grouped = pending.pop(0)
            for comp, values in grouped.items():
                self.apply(comp, values, k * self.base)

    def next_stop(self, k: int, limit: int) -> int:
        """Where a loop started at k must stop: the next event step after k, or ``limit``."""
        if self.pending and k < self.pending[0][0] < limit:
            return self.pending[0][0]
        return limit
