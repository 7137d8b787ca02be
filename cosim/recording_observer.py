"""The recording as an observer of the run: told each record instant, it writes one row.

A row is the time, then the recorded slots of the signal vector (Real outputs, the Real copies
of Integer and Boolean outputs, values the master sets, inputs that equal an output), then the
recorded variables it must ask the FMUs for with fmi2GetReal/Integer/Boolean (states and other
locals). When there are none of the latter, the C loop records the rows itself from
``c_fast_path()``.
"""

from __future__ import annotations

from ctypes import c_double, c_int, c_size_t, c_uint

import numpy as np

from .fmu_instance import FmuInstance
from .recording import Recording
from .scenario import ResolvedScenario
from .schedule import Schedule
from .stepping.stepper import StepFailed


class Recorder:
    """Observer writing ``recording`` every ``every`` base steps."""

    def __init__(self, resolved: ResolvedScenario, schedule: Schedule,
                 instances: list[FmuInstance], signals: np.ndarray, backing=None):
        self.every = resolved.record_every
        self.signals = signals
        from_signals, from_fmus = [], {}
        for comp, var in resolved.record:
            if (comp, var) in schedule.signal_slots:
                from_signals.append((comp, var))
            else:
                from_fmus.setdefault(comp, []).append(var)
        names = [f"{c}.{v}" for c, v in from_signals]
        self.signal_slots = np.array([schedule.signal_slots[k] for k in from_signals],
                                     dtype=np.intp)
        index = {slot.name: slot.index for slot in schedule.components}
        self.reads = []  # (component index, instance, fmi2Get*, vrs, n, buffer, view, cols, call)
        col = 1 + len(names)
        for comp, vars_ in from_fmus.items():
            inst = instances[index[comp]]
            info = inst.info
            for type_ in ("Real", "Integer", "Boolean"):
                vs = [v for v in vars_ if info.variables[v].type == type_]
                if not vs:
                    continue
                n = len(vs)
                buf = ((c_double if type_ == "Real" else c_int) * n)()
                fn = {"Real": inst.c_get_real, "Integer": inst.c_get_integer,
                      "Boolean": inst.c_get_boolean}[type_]
                self.reads.append((index[comp], inst.component, fn,
                                   (c_uint * n)(*[info.variables[v].vr for v in vs]),
                                   c_size_t(n), buf, np.ctypeslib.as_array(buf),
                                   np.arange(col, col + n), f"fmi2Get{type_}"))
                names += [f"{comp}.{v}" for v in vs]
                col += n
        # backing: a file the rows go to as they are written (cosim/recording.py)
        self.recording = Recording(names, schedule.n_steps // self.every + 2, backing)

    def c_fast_path(self) -> np.ndarray | None:
        """The recorded signal slots, when a row needs nothing but them; else None."""
        return None if self.reads else self.signal_slots

    def observe(self, k: int, t: float, stale: frozenset[int] = frozenset()) -> None:
        """Write the row of base step k (time t); rows past the preallocated ones are dropped.
        Variables read from the components in ``stale`` (those that already stepped past t
        when another ended the run) are NaN."""
        rec = self.recording
        row = rec.rows
        if row >= rec.data.shape[0]:
            return
        data = rec.data
        data[row, 0] = t
        n = len(self.signal_slots)
        if n:
            data[row, 1:1 + n] = self.signals[self.signal_slots]
        for ci, instance, fn, vr, nn, buf, view, cols, call in self.reads:
            if ci in stale:
                data[row, cols] = np.nan
                continue
            st = fn(instance, vr, nn, buf)
            if st > 1:
                raise StepFailed(k, ci, call, st)
            data[row, cols] = view if call != "fmi2GetBoolean" else view != 0
        rec.rows = row + 1
