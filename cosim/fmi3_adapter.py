"""Build and load the FMI 3.0 adapter (cosim/fmi3_adapter.c): the FMI 2.0-shaped functions
both stepping loops call for an FMI 3.0 component.

Compiled once with the system C compiler into ``build/fmi3_adapter/<key>/`` (the key hashes
the source and the command), loaded with ctypes. Without a C compiler no FMI 3.0 FMU can run
(there is no Python path for them): loading one then fails with that message.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import subprocess
from ctypes import POINTER, Structure, c_double, c_int, c_ubyte, c_uint, c_void_p
from pathlib import Path

from .errors import FmuLoadError

SOURCE = Path(__file__).with_name("fmi3_adapter.c")
#: the adapter's type order (T_* in the C source), each with its fmi3Get/Set name
TYPES = ("Float32", "Float64", "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64",
         "UInt64", "Boolean")
A3_EVENT = 16  # a do-step's return when the FMU reported an event, early return or the end
_lib = None


class A3Var(Structure):
    _fields_ = [("vr", c_uint), ("type", c_int), ("elem", c_uint), ("size", c_uint),
                ("shadow", c_uint), ("round", c_int)]


class A3(Structure):
    _fields_ = [("instance", c_void_p), ("get", c_void_p * len(TYPES)),
                ("set", c_void_p * len(TYPES)), ("do_step", c_void_p),
                ("vars", POINTER(A3Var)), ("shadow", POINTER(c_double)),
                ("scratch", POINTER(c_ubyte)), ("vr_scratch", POINTER(c_uint)),
                ("event", c_int), ("terminate", c_int), ("early", c_int),
                ("last_time", c_double), ("failed_type", c_int), ("failed_set", c_int),
                ("failed_reason", c_int), ("failed_vr", c_uint)]


def library():
    """The loaded adapter library (built on first use)."""
    global _lib
    if _lib is not None:
        return _lib
    from fmus.packing import CC
    from fmus.paths import build_dir

    cmd = [CC, "-O2", "-shared", "-fPIC", "-std=c99"]
    key = hashlib.sha256(SOURCE.read_bytes() + " ".join(cmd).encode()).hexdigest()[:16]
    out = build_dir().parent / "fmi3_adapter" / key / "cosim_fmi3_adapter.so"
    if not out.exists():
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = out.with_name(f"{out.name}.{os.getpid()}.tmp")
        try:
            proc = subprocess.run(cmd + ["-o", str(tmp), str(SOURCE), "-lm"],
                                  capture_output=True, text=True)
        except OSError as e:
            raise FmuLoadError(f"FMI 3.0 FMUs need a C compiler for their adapter "
                               f"(cosim/fmi3_adapter.c): {e}") from None
        if proc.returncode != 0:
            raise FmuLoadError("cannot compile the FMI 3.0 adapter (cosim/fmi3_adapter.c): "
                               + (proc.stderr.strip().splitlines() or ["cc failed"])[-1])
        os.replace(tmp, out)
    lib = ctypes.CDLL(str(out))
    for name in ("a3_get_real", "a3_set_real", "a3_get_integer", "a3_set_integer",
                 "a3_get_boolean", "a3_set_boolean", "a3_do_step"):
        getattr(lib, name).restype = c_int
    _lib = lib
    return lib


def scratch_sizes(table) -> tuple[int, int]:
    """(scratch bytes, value-reference slots) an adapter over ``table`` needs."""
    n = len(table)
    return 8 * max(1, n), max(1, n)

