"""Build and load the C stepping loop (c_loop.c) and lay a run's schedule out for it.

The library is compiled once with the system C compiler into ``build/c_loop/<key>/``, next to
the ``c_loop_plan.h`` generated from c_loop_layout.py; the key hashes the source, that header
and the compiler command. It is loaded with ctypes. If it cannot be built, the master steps
with the Python loop (python_loop.py), which does exactly the same.
"""

from __future__ import annotations

import ctypes
import hashlib
import logging
import os
import subprocess
from ctypes import POINTER, byref, c_char_p, c_double, c_int, c_long, c_longlong, c_size_t, \
    c_uint
from pathlib import Path

import numpy as np

import cosim.stepping.c_loop_layout as c_loop_layout
from ..fmu_instance import FmuInstance
from ..recording import Recording
from ..schedule import KINDS, Schedule
from .c_loop_layout import CALLS, KComp, KOp, KPlan, KRun
from .stepper import StepFailed

log = logging.getLogger("cosim.c_loop")
SOURCE = Path(__file__).with_name("c_loop.c")
HEADER_NAME = "c_loop_plan.h"
_lib = None
_tried = False


def compile_command() -> list[str]:
    from fmus.packing import CC

    return [CC, "-O2", "-shared", "-fPIC", "-std=c99", "-D_POSIX_C_SOURCE=199309L"]


def build_key(source: bytes, header: str, cmd: list[str]) -> str:
    """The build folder's name: a change to the loop, the layout or the command rebuilds."""
    return hashlib.sha256(source + header.encode() + " ".join(cmd).encode()).hexdigest()[:16]


def _write_atomic(path: Path, data: bytes) -> None:
    tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
    tmp.write_bytes(data)
    os.replace(tmp, path)


def library():
    """The loaded C loop, or None if it cannot be built here (then Python steps)."""
    global _lib, _tried
    if _tried:
        return _lib
    _tried = True
    if os.environ.get("COSIM_PYTHON_LOOP"):
        return None
    from fmus.paths import build_dir

    cmd = compile_command()
    header = c_loop_layout.header()
    folder = build_dir().parent / "c_loop" / build_key(SOURCE.read_bytes(), header, cmd)
    out = folder / "cosim_c_loop.so"
    try:
        if not out.exists():
            folder.mkdir(parents=True, exist_ok=True)
            _write_atomic(folder / HEADER_NAME, header.encode())
            tmp = out.with_name(f"{out.name}.{os.getpid()}.tmp")
            proc = subprocess.run(cmd + [f"-I{folder}", "-o", str(tmp), str(SOURCE)],
                                  capture_output=True, text=True)
            if proc.returncode != 0:
                raise OSError(proc.stderr.strip().splitlines()[-1] if proc.stderr else "cc failed")
            os.replace(tmp, out)
        lib = ctypes.CDLL(str(out))
        lib.cosim_c_loop_run.argtypes = [POINTER(KPlan), c_long, c_long]
        lib.cosim_c_loop_run.restype = c_int
        lib.cosim_c_loop_layout.argtypes = [c_int, POINTER(c_char_p), POINTER(c_size_t)]
        lib.cosim_c_loop_layout.restype = c_int
        _lib = lib
    except OSError as e:
        log.warning("C stepping loop unavailable (%s); using the Python loop", e)
        _lib = None
    return _lib


def compiled_layout(lib) -> dict[str, int]:
    """sizeof / offsetof of the plan's structs as the C compiler laid them out."""
    out, i = {}, 0
    name, value = c_char_p(), c_size_t()
    while lib.cosim_c_loop_layout(i, byref(name), byref(value)):
        out[name.value.decode()] = value.value
        i += 1
    return out


def _int_array(values) -> ctypes.Array:
    return (c_int * max(1, len(values)))(*values)


def _double_ptr(signals: np.ndarray, slot: int):
    return ctypes.cast(signals.ctypes.data + 8 * slot, POINTER(c_double))


def _int_ptr(discrete: np.ndarray, slot: int):
    return ctypes.cast(discrete.ctypes.data + 4 * slot, POINTER(c_int))


def _fn(f) -> int:
    return ctypes.cast(f, ctypes.c_void_p).value


class Plan:
    """A schedule laid out as a KPlan over the run's FMUs, signal vector and recording; keeps
    every buffer the plan points to alive."""

    def __init__(self, schedule: Schedule, instances: list[FmuInstance], signals: np.ndarray,
                 discrete: np.ndarray, rec_slots: np.ndarray, every: int,
                 recording: Recording, acc: list):
        slots = schedule.components
        self.keep: list = []  # the ctypes arrays the plan points into
        self.kcomps = (KComp * len(slots))()
        for slot, inst, kc in zip(slots, instances, self.kcomps):
            n_out = len(slot.out_vrs)
            out_vr = (c_uint * max(1, n_out))(*slot.out_vrs)
            self.keep.append(out_vr)
            kc.instance = inst.component.value
            kc.set_real, kc.get_real = _fn(inst.c_set_real), _fn(inst.c_get_real)
            kc.do_step = _fn(inst.c_do_step)
            kc.set_integer, kc.set_boolean = _fn(inst.c_set_integer), _fn(inst.c_set_boolean)
            kc.get_integer, kc.get_boolean = _fn(inst.c_get_integer), _fn(inst.c_get_boolean)
            kc.h = slot.h
            kc.out_vr = ctypes.cast(out_vr, POINTER(c_uint))
            kc.n_out = n_out
            if n_out:
                kc.out = _double_ptr(signals, slot.out_offset)
            else:  # nothing is written through it; still a valid buffer
                dummy = (c_double * 1)()
                self.keep.append(dummy)
                kc.out = ctypes.cast(dummy, POINTER(c_double))
            int_vr = (c_uint * max(1, len(slot.int_vrs)))(*slot.int_vrs)
            bool_vr = (c_uint * max(1, len(slot.bool_vrs)))(*slot.bool_vrs)
            self.keep += [int_vr, bool_vr]
            kc.int_vr, kc.n_int = ctypes.cast(int_vr, POINTER(c_uint)), len(slot.int_vrs)
            kc.bool_vr, kc.n_bool = ctypes.cast(bool_vr, POINTER(c_uint)), len(slot.bool_vrs)
            kc.discrete = _int_ptr(discrete, slot.discrete_offset)
            kc.copies = _double_ptr(signals, slot.copy_offset)
        # every component's early runs, then its late runs, each group Real runs first; an op
        # names its ranges (Real [run0, run1), Integer and Boolean [run1, run2))
        runs: list[tuple[int, object]] = []
        early_range, late_range = {}, {}
        for slot in slots:
            for group, ranges in ((slot.early, early_range), (slot.late, late_range)):
                start = len(runs)
                real = [r for r in group if r.kind == "Real"]
                runs += [(slot.index, r) for r in real]
                middle = len(runs)
                runs += [(slot.index, r) for r in group if r.kind != "Real"]
                ranges[slot.index] = (start, middle, len(runs))
        self.kruns = (KRun * max(1, len(runs)))()
        for kr, (ci, run) in zip(self.kruns, runs):
            vr = (c_uint * len(run.vrs))(*run.vrs)
            self.keep.append(vr)
            kr.comp, kr.vr, kr.n = ci, ctypes.cast(vr, POINTER(c_uint)), len(run.vrs)
            kr.kind = KINDS.index(run.kind)
            if run.kind == "Real":
                kr.src = _double_ptr(signals, run.first_slot)
                kr.isrc = _int_ptr(discrete, 0)
            else:
                kr.src = _double_ptr(signals, 0)
                kr.isrc = _int_ptr(discrete, run.first_slot)
        p1, p2, do, p1s, p2s, dos = [], [], [], [0], [0], [0]
        for phase in schedule.phases:
            p1 += [KOp(i, *early_range[i], slots[i].n_discrete > 0) for i in phase.pass1]
            p2 += [KOp(i, *late_range[i], 0) for i in phase.pass2]
            do += list(phase.step)
            p1s.append(len(p1))
            p2s.append(len(p2))
            dos.append(len(do))
        self.p1 = (KOp * max(1, len(p1)))(*p1)
        self.p2 = (KOp * max(1, len(p2)))(*p2)
        self.p1s, self.p2s, self.dos = _int_array(p1s), _int_array(p2s), _int_array(dos)
        self.do = _int_array(do)
        self.rec_idx = np.ascontiguousarray(rec_slots, dtype=np.int64)
        self.acc = np.zeros(len(slots), dtype=np.int64)
        self.component_ns = acc  # the master's per-component times, ns
        self.signals, self.discrete = signals, discrete
        self.recording = recording
        self.plan = KPlan(
            n_comps=len(slots), comps=self.kcomps, runs=self.kruns, L=schedule.cycle,
            p1_start=self.p1s, p1=self.p1, p2_start=self.p2s, p2=self.p2,
            do_start=self.dos, do_comp=self.do, base=schedule.base, every=every,
            signals=_double_ptr(signals, 0),
            rec_idx=self.rec_idx.ctypes.data_as(POINTER(c_long)), n_rec=len(self.rec_idx),
            rec_data=recording.data.ctypes.data_as(POINTER(c_double)),
            rec_cap=recording.data.shape[0], rec_row=recording.rows,
            acc_ns=self.acc.ctypes.data_as(POINTER(c_longlong)))
        self.lib = library()

    def run(self, k0: int, k1: int) -> None:
        """Base steps k0 .. k1-1 in C, component times added to ``component_ns``; raises
        StepFailed at the first failing FMU call."""
        acc = self.component_ns
        self.plan.rec_row = self.recording.rows
        self.acc[:] = 0
        status = self.lib.cosim_c_loop_run(byref(self.plan), k0, k1)
        self.recording.rows = self.plan.rec_row
        for i, ns in enumerate(self.acc):
            acc[i] += int(ns)
        if status:
            p = self.plan
            raise StepFailed(p.fail_k, p.fail_comp, CALLS[p.fail_call], p.fail_status)
