"""Build and load the C stepping loop (cosim/kernel.c) and give it the master's schedule.

The library is compiled once with the system C compiler into ``build/kernel/`` (named by a
hash of its source and the compiler command) and loaded with ctypes. If it cannot be built,
the master falls back to its Python loop, which does exactly the same.
"""

from __future__ import annotations

import ctypes
import hashlib
import logging
import os
import subprocess
from ctypes import (POINTER, Structure, c_double, c_int, c_long, c_longlong,
                    c_size_t, c_uint, c_void_p)
from pathlib import Path

import numpy as np

log = logging.getLogger("cosim.kernel")
SOURCE = Path(__file__).with_name("kernel.c")
_lib = None
_tried = False


class KComp(Structure):
    _fields_ = [("instance", c_void_p), ("set_real", c_void_p), ("get_real", c_void_p),
                ("do_step", c_void_p), ("h", c_double), ("out_vr", POINTER(c_uint)),
                ("n_out", c_size_t), ("out", POINTER(c_double))]


class KRun(Structure):
    _fields_ = [("comp", c_int), ("vr", POINTER(c_uint)), ("n", c_size_t),
                ("src", POINTER(c_double))]


class KOp(Structure):
    _fields_ = [("comp", c_int), ("run0", c_int), ("run1", c_int)]


class KPlan(Structure):
    _fields_ = [("n_comps", c_int), ("comps", POINTER(KComp)), ("runs", POINTER(KRun)),
                ("L", c_int), ("p1_start", POINTER(c_int)), ("p1", POINTER(KOp)),
                ("p2_start", POINTER(c_int)), ("p2", POINTER(KOp)),
                ("do_start", POINTER(c_int)), ("do_comp", POINTER(c_int)),
                ("base", c_double), ("every", c_long), ("signals", POINTER(c_double)),
                ("rec_idx", POINTER(c_long)), ("n_rec", c_long), ("rec_data", POINTER(c_double)),
                ("rec_cap", c_long), ("rec_row", c_long), ("acc_ns", POINTER(c_longlong)),
                ("fail_k", c_long), ("fail_comp", c_int), ("fail_call", c_int),
                ("fail_status", c_int)]


CALLS = ("fmi2SetReal", "fmi2GetReal", "fmi2DoStep")


def library():
    """The loaded kernel, or None if it cannot be built here (then Python steps)."""
    global _lib, _tried
    if _tried:
        return _lib
    _tried = True
    if os.environ.get("COSIM_PYTHON_LOOP"):
        return None
    from fmus.packing import CC
    from fmus.paths import build_dir

    cmd = [CC, "-O2", "-shared", "-fPIC", "-std=c99", "-D_POSIX_C_SOURCE=199309L"]
    key = hashlib.sha256(SOURCE.read_bytes() + " ".join(cmd).encode()).hexdigest()[:16]
    out = build_dir().parent / "kernel" / f"cosim_kernel_{key}.so"
    try:
        if not out.exists():
            out.parent.mkdir(parents=True, exist_ok=True)
            tmp = out.with_suffix(f".{os.getpid()}.tmp")
            proc = subprocess.run(cmd + ["-o", str(tmp), str(SOURCE)], capture_output=True,
                                  text=True)
            if proc.returncode != 0:
                raise OSError(proc.stderr.strip().splitlines()[-1] if proc.stderr else "cc failed")
            os.replace(tmp, out)
        lib = ctypes.CDLL(str(out))
        lib.cosim_kernel_run.argtypes = [POINTER(KPlan), c_long, c_long]
        lib.cosim_kernel_run.restype = c_int
        _lib = lib
    except OSError as e:
        log.warning("C stepping loop unavailable (%s); using the Python loop", e)
        _lib = None
    return _lib


def _fn_address(f) -> int:
    return ctypes.cast(f, c_void_p).value


def _int_array(values) -> ctypes.Array:
    return (c_int * max(1, len(values)))(*values)


class Plan:
    """The KPlan of a master's schedule; keeps every buffer it points to alive."""

    def __init__(self, master):
        comps = master.comps
        self.kcomps = (KComp * len(comps))()
        for c, kc in zip(comps, self.kcomps):
            kc.instance = c.inst.component.value
            kc.set_real = _fn_address(c.inst.c_set_real)
            kc.get_real = _fn_address(c.inst.c_get_real)
            kc.do_step = _fn_address(c.inst.c_do_step)
            kc.h = c.h
            kc.out_vr = ctypes.cast(c.out_vr, POINTER(c_uint))
            kc.n_out = c.out_n.value
            kc.out = ctypes.cast(c.out_buf, POINTER(c_double))
        runs: list[tuple[int, object]] = []
        run_index: dict[tuple[int, str], tuple[int, int]] = {}
        for c in comps:
            for which in ("early", "late"):
                group = getattr(c, which) or ()
                start = len(runs)
                runs += [(c.index, r) for r in group]
                run_index[(c.index, which)] = (start, len(runs))
        self.kruns = (KRun * max(1, len(runs)))()
        for kr, (ci, (vr, n, src)) in zip(self.kruns, runs):
            kr.comp, kr.vr, kr.n = ci, ctypes.cast(vr, POINTER(c_uint)), n.value
            kr.src = ctypes.cast(src, POINTER(c_double))
        p1, p2, do, p1s, p2s, dos = [], [], [], [0], [0], [0]
        for ph in range(master.L):
            for op in master.p1[ph]:
                p1.append((op[0], *run_index[(op[0], "early")]))
            for op in master.p2[ph]:
                p2.append((op[0], *run_index[(op[0], "late")]))
            do += [op[0] for op in master.do[ph]]
            p1s.append(len(p1))
            p2s.append(len(p2))
            dos.append(len(do))
        self.p1 = (KOp * max(1, len(p1)))(*[KOp(*x) for x in p1])
        self.p2 = (KOp * max(1, len(p2)))(*[KOp(*x) for x in p2])
        self.p1s, self.p2s, self.dos = _int_array(p1s), _int_array(p2s), _int_array(dos)
        self.do = _int_array(do)
        self.rec_idx = np.ascontiguousarray(master.rec_sig_idx, dtype=np.int64)
        self.acc = np.zeros(len(comps), dtype=np.int64)
        rec = master.rec
        self.plan = KPlan(
            n_comps=len(comps), comps=self.kcomps, runs=self.kruns, L=master.L,
            p1_start=self.p1s, p1=self.p1, p2_start=self.p2s, p2=self.p2,
            do_start=self.dos, do_comp=self.do, base=master.base, every=master.rec_every,
            signals=master.signals.ctypes.data_as(POINTER(c_double)),
            rec_idx=self.rec_idx.ctypes.data_as(POINTER(c_long)), n_rec=len(self.rec_idx),
            rec_data=rec.data.ctypes.data_as(POINTER(c_double)), rec_cap=rec.data.shape[0],
            rec_row=rec.rows, acc_ns=self.acc.ctypes.data_as(POINTER(c_longlong)))
        self.master = master

    def run(self, k0: int, k1: int, acc: list) -> int:
        """Steps k0 .. k1-1 in C; returns 0 or the failing (component index, call, status, k)
        through ``failure``. Component times are added to ``acc``."""
        lib = library()
        self.plan.rec_row = self.master.rec.rows
        self.acc[:] = 0
        status = lib.cosim_kernel_run(ctypes.byref(self.plan), k0, k1)
        self.master.rec.rows = self.plan.rec_row
        for i, ns in enumerate(self.acc):
            acc[i] += int(ns)
        if status:
            p = self.plan
            return p.fail_k, p.fail_comp, CALLS[p.fail_call], p.fail_status
        return None

