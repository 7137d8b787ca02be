"""The stepping loop in Python: the reference for the C loop (cosim/stepping/c_loop.c), which
makes the same calls in the same order (tested bit-identical), and the loop used where the C
one cannot run.

It binds ctypes buffers from the schedule once per run (argument arrays of value references,
views into the signal vector) and pre-binds per phase tuples of everything a call needs, so
that a base step does no allocation, dict or name lookup: that is what keeps it at about a
microsecond per component and step.
"""

from __future__ import annotations

import time
from ctypes import c_double, c_int, c_size_t, c_uint

import numpy as np

from ..fmu_instance import FmuInstance
from ..schedule import ComponentSlot, InputRun, Schedule
from .stepper import StepFailed


def _bound_runs(runs: tuple[InputRun, ...], inst: FmuInstance, signals: np.ndarray,
                discrete: np.ndarray):
    """Each run as (fmi2Set<kind>, its name, vr array, count, view of its source slots): one
    call reading straight from the signal vector or the discrete one (no copy; a numpy gather
    costs more than the call)."""
    out = []
    for run in runs:
        n = len(run.vrs)
        if run.kind == "Real":
            src = (c_double * n).from_buffer(signals, 8 * run.first_slot)
        else:
            src = (c_int * n).from_buffer(discrete, 4 * run.first_slot)
        setf = {"Real": inst.c_set_real, "Integer": inst.c_set_integer,
                "Boolean": inst.c_set_boolean}[run.kind]
        out.append((setf, f"fmi2Set{run.kind}", (c_uint * n)(*run.vrs), c_size_t(n), src))
    return tuple(out) or None


class _DiscreteOutputs:
    """A component's Integer and Boolean outputs: fmi2GetInteger and fmi2GetBoolean into the
    discrete vector, then their Real copies (Booleans as 0.0 / 1.0) into the signal vector."""

    def __init__(self, slot: ComponentSlot, inst: FmuInstance, signals: np.ndarray,
                 discrete: np.ndarray):
        n_int, n_bool = len(slot.int_vrs), len(slot.bool_vrs)
        d0, c0 = slot.discrete_offset, slot.copy_offset
        self.calls = []
        if n_int:
            self.calls.append((inst.c_get_integer, "fmi2GetInteger",
                               (c_uint * n_int)(*slot.int_vrs), c_size_t(n_int),
                               (c_int * n_int).from_buffer(discrete, 4 * d0)))
        if n_bool:
            self.calls.append((inst.c_get_boolean, "fmi2GetBoolean",
                               (c_uint * n_bool)(*slot.bool_vrs), c_size_t(n_bool),
                               (c_int * n_bool).from_buffer(discrete, 4 * (d0 + n_int))))
        self.ints, self.int_copies = discrete[d0:d0 + n_int], signals[c0:c0 + n_int]
        self.bools = discrete[d0 + n_int:d0 + n_int + n_bool]
        self.bool_copies = signals[c0 + n_int:c0 + n_int + n_bool]

    def read(self, comp) -> tuple[str, int] | None:
        """The calls; (call, status) of the first failing one, else None."""
        for getf, name, vr, n, buf in self.calls:
            st = getf(comp, vr, n, buf)
            if st > 1:
                return name, st
        self.int_copies[:] = self.ints
        self.bool_copies[:] = self.bools != 0
        return None


class _Bound:
    """One component's ctypes arguments, bound once per run."""

    def __init__(self, slot: ComponentSlot, inst: FmuInstance, signals: np.ndarray,
                 discrete: np.ndarray):
        n_out = len(slot.out_vrs)
        self.instance = inst.component
        self.get_real, self.do_step = inst.c_get_real, inst.c_do_step
        self.early = _bound_runs(slot.early, inst, signals, discrete)
        self.late = _bound_runs(slot.late, inst, signals, discrete)
        self.out_vr = (c_uint * max(1, n_out))(*slot.out_vrs)
        self.n_out = c_size_t(n_out)
        self.out = (c_double * n_out).from_buffer(signals, 8 * slot.out_offset) \
            if n_out else (c_double * 1)()
        self.discrete = _DiscreteOutputs(slot, inst, signals, discrete) \
            if slot.n_discrete else None
        self.h = c_double(slot.h)


class PythonLoop:
    """Steps the schedule in Python. ``observe(k, t)`` is called at each record instant
    (every ``every`` base steps); ``acc`` gets each component's time, ns."""

    def __init__(self, schedule: Schedule, instances: list[FmuInstance], signals: np.ndarray,
                 discrete: np.ndarray, observe, every: int, acc: list):
        self.schedule, self.observe, self.every, self.acc = schedule, observe, every, acc
        b = [_Bound(slot, inst, signals, discrete)
             for slot, inst in zip(schedule.components, instances)]
        # per phase, flat tuples in the order the hot loop unpacks them
        self.p1 = tuple(tuple((i, b[i].early, b[i].instance, b[i].get_real, b[i].out_vr,
                               b[i].n_out, b[i].out, b[i].discrete) for i in ph.pass1)
                        for ph in schedule.phases)
        self.p2 = tuple(tuple((i, b[i].late, b[i].instance) for i in ph.pass2)
                        for ph in schedule.phases)
        self.do = tuple(tuple((i, b[i].do_step, b[i].instance, b[i].h) for i in ph.step)
                        for ph in schedule.phases)

    def passes(self, ph: int, k: int) -> None:
        """Pass 1 (set early inputs, read outputs) and pass 2 (set late inputs) of phase ph at
        base step k. Time is charged to each component from one clock reading to the next."""
        perf = time.perf_counter_ns
        acc = self.acc
        t_prev = perf()
        for i, early, comp, getf, ovr, on, obuf, discrete in self.p1[ph]:
            if early is not None:
                for setf, call, vr, n, src in early:
                    st = setf(comp, vr, n, src)
                    if st > 1:
                        raise StepFailed(k, i, call, st)
            st = getf(comp, ovr, on, obuf)
            if st > 1:
                raise StepFailed(k, i, "fmi2GetReal", st)
            if discrete is not None:
                failed = discrete.read(comp)
                if failed is not None:
                    raise StepFailed(k, i, *failed)
            now = perf()
            acc[i] += now - t_prev
            t_prev = now
        for i, late, comp in self.p2[ph]:
            for setf, call, vr, n, src in late:
                st = setf(comp, vr, n, src)
                if st > 1:
                    raise StepFailed(k, i, call, st)
            now = perf()
            acc[i] += now - t_prev
            t_prev = now

    def run(self, k0: int, k1: int) -> None:
        """Base steps k0 .. k1-1 (no event falls inside: the master stops at event steps).
        This is the hot path."""
        perf = time.perf_counter_ns
        acc = self.acc
        do, L = self.do, len(self.do)
        base = self.schedule.base
        every = self.every
        observe = self.observe
        passes = self.passes
        no_prior = c_int(1)
        for k in range(k0, k1):
            t = k * base
            ph = k % L
            passes(ph, k)
            if k % every == 0:
                observe(k, t)
            ct = c_double(t)
            t_prev = perf()
            for i, step, comp, h in do[ph]:
                st = step(comp, ct, h, no_prior)
                if st > 1:
                    raise StepFailed(k, i, "fmi2DoStep", st)
                now = perf()
                acc[i] += now - t_prev
                t_prev = now
