"""The one fmpy driver of an FMU instance that every FMU test uses, and isolated Pythons.

:class:`FmuDriver` instantiates a built FMU through fmpy's ``FMU2Slave`` (extracted once per
session), sets parameters in initialization mode, and then sets and gets variables by name (a
vector by its base name, ``q`` for ``q[1]`` .. ``q[6]``), steps, saves and restores the FMU
state and resets, keeping the communication time ``t0 + k h`` exact. Every message the FMU logs
(from fmi2Discard up, or from ``min_status``) is collected in ``messages``.
"""

from __future__ import annotations

import atexit
import shutil
import sys
import tempfile
import textwrap
from ctypes import c_double
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2True, fmi2ValueReference

from cosim.fmu_instance import make_callbacks

_EXTRACTED: dict[tuple, tuple] = {}
_TMP = Path(tempfile.mkdtemp(prefix="fmu-driver-"))
atexit.register(shutil.rmtree, _TMP, ignore_errors=True)


def extracted(path) -> tuple:
    """(model description, unzip folder) of an FMU file, extracted once per version of it."""
    path = Path(path).resolve()
    st = path.stat()
    key = (str(path), st.st_mtime_ns, st.st_size)
    if key not in _EXTRACTED:
        unzip = _TMP / f"{path.stem}-{len(_EXTRACTED)}"
        _EXTRACTED[key] = (read_model_description(str(path)),
                           extract(str(path), unzipdir=str(unzip)))
    return _EXTRACTED[key]


def vector_names(md) -> dict[str, list[str]]:
    """``q`` -> [``q[1]``, ..., ``q[n]``] for every vector of a model description."""
    out: dict[str, list[tuple[int, str]]] = {}
    for v in md.modelVariables:
        if v.name.endswith("]") and "[" in v.name:
            base, idx = v.name[:-1].rsplit("[", 1)
            if idx.isdigit():
                out.setdefault(base, []).append((int(idx), v.name))
    return {b: [n for _, n in sorted(items)] for b, items in out.items()}


class FmuDriver:
    """One instance of an FMU, initialised with ``params`` (or left in initialization mode with
    ``initialize=False``: :meth:`start` ends it)."""

    def __init__(self, path, params: dict | None = None, *, name: str | None = None,
                 initialize: bool = True, start_time: float = 0.0, step: float | None = None,
                 logging_on: bool = False, min_status: int | None = None,
                 messages: list | None = None):
        self.path = Path(path)
        self.md, self.unzipdir = extracted(path)
        ident = self.md.coSimulation.modelIdentifier
        self.name = name or ident
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.vr = {n: v.valueReference for n, v in self.vars.items()}
        self.vectors = vector_names(self.md)
        default = self.md.defaultExperiment
        self.h = step or (float(default.stepSize) if default and default.stepSize else 1e-3)
        self.params = dict(params or {})
        self.messages: list[str] = [] if messages is None else messages  # the FMU's log
        levels = {} if min_status is None else {"min_status": min_status}
        # routed through cosim's one logger dispatcher (fmpy's proxy has a single target)
        self._callbacks = make_callbacks(self.name, self.messages, **levels)
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzipdir,
                             modelIdentifier=ident, instanceName=self.name)
        self.fmu.instantiate(callbacks=self._callbacks, loggingOn=logging_on)
        self.started = False
        self._initialize(start_time, self.params)
        if initialize:
            self.start()

    # ------------------------------------------------------------------ life cycle
    def _initialize(self, start_time: float, params: dict) -> None:
        self.fmu.setupExperiment(startTime=start_time)
        self.t0 = self.t = start_time
        self._base, self._k, self._h_last = start_time, 0, None
        self.fmu.enterInitializationMode()
        self.set_many(params)

    def start(self) -> "FmuDriver":
        """Leave initialization mode."""
        self.fmu.exitInitializationMode()
        self.started = True
        return self

    def reset(self, params: dict | None = None) -> "FmuDriver":
        """fmi2Reset, then initialise again with ``params`` (default: those of the constructor)
        from the same start time."""
        self.fmu.reset()
        self.started = False
        self._initialize(self.t0, self.params if params is None else params)
        return self.start()

    def close(self) -> None:
        if self.started:
            self.fmu.terminate()
        self.fmu.freeInstance()

    # ------------------------------------------------------------------ values
    def names(self, name: str) -> list[str]:
        """The scalar names of a scalar or vector variable."""
        if name in self.vars:
            return [name]
        if name in self.vectors:
            return self.vectors[name]
        raise KeyError(f"{self.name} has no variable {name!r}")

    def set(self, name: str, value) -> None:
        """A scalar, or a vector from a sequence (or one value for every element); an
        Enumeration takes an item name or its value."""
        names = self.names(name)
        values = list(value) if isinstance(value, (list, tuple, np.ndarray)) else \
            [value] * len(names)
        if len(values) != len(names):
            raise ValueError(f"{name}: {len(values)} values for {len(names)} elements")
        v = self.vars[names[0]]
        vrs = [self.vr[n] for n in names]
        if v.type == "Real":
            self.fmu.setReal(vrs, [float(x) for x in values])
        elif v.type in ("Integer", "Enumeration"):
            self.fmu.setInteger(vrs, [self._integer(v, x) for x in values])
        elif v.type == "Boolean":
            self.fmu.setBoolean(vrs, [bool(x) for x in values])
        else:
            self.fmu.setString(vrs, [str(x) for x in values])

    @staticmethod
    def _integer(v, x) -> int:
        if isinstance(x, str) and v.declaredType is not None:
            items = {i.name: int(i.value) for i in v.declaredType.items}
            if x not in items:
                raise ValueError(f"{v.name}: {x!r} is not one of {sorted(items)}")
            return items[x]
        return int(x)

    def set_many(self, values: dict) -> None:
        for name, value in values.items():
            self.set(name, value)

    def get(self, name: str):
        """A float (an int for Integer and Enumeration, a str for String) for a scalar, an array
        for a vector."""
        names = self.names(name)
        vrs = [self.vr[n] for n in names]
        t = self.vars[names[0]].type
        if t == "Real":
            out = np.array(self.fmu.getReal(vrs))
        elif t in ("Integer", "Enumeration"):
            out = np.array(self.fmu.getInteger(vrs))
        elif t == "Boolean":
            out = np.array(self.fmu.getBoolean(vrs))
        else:
            texts = [b.decode() for b in self.fmu.getString(vrs)]
            return texts[0] if name in self.vars else texts
        return out[0].item() if name in self.vars else out

    def output_names(self) -> list[str]:
        """The Real outputs, in the order of the model description."""
        return [v.name for v in self.md.modelVariables
                if v.causality == "output" and v.type == "Real"]

    def outputs(self) -> np.ndarray:
        return np.array(self.fmu.getReal([self.vr[n] for n in self.output_names()]))

    # ------------------------------------------------------------------ time
    def _advance(self, h: float, n: int = 1) -> None:
        """t = t_base + k h while h stays the same: no drift over many steps."""
        if h != self._h_last:
            self._base, self._k, self._h_last = self.t, 0, h
        self._k += n
        self.t = self._base + self._k * h

    def step(self, h: float | None = None) -> None:
        """One communication step of ``h`` (default: the FMU's default experiment step)."""
        h = self.h if h is None else h
        self.fmu.doStep(currentCommunicationPoint=self.t, communicationStepSize=h)
        self._advance(h)

    def run(self, n: int, outputs: list[str], inputs: list[str] | None = None,
            values=None, h: float | None = None) -> np.ndarray:
        """``n`` communication steps of ``h`` through the raw C calls (10^5 steps take about a
        second): before step j the scalar Real ``inputs`` get ``values[j]`` (an (n, len(inputs))
        array); returns the scalar Real ``outputs`` after each step, an (n, len(outputs))
        array. Any status but fmi2OK (a warning too) raises FMICallException."""
        h = self.h if h is None else h
        f, c = self.fmu, self.fmu.component
        inputs = inputs or []
        vin = (fmi2ValueReference * max(1, len(inputs)))(*[self.vr[x] for x in inputs])
        vout = (fmi2ValueReference * len(outputs))(*[self.vr[x] for x in outputs])
        uin, buf = (c_double * max(1, len(inputs)))(), (c_double * len(outputs))()
        values = np.asarray(values, float).reshape(n, len(inputs)) if inputs else None
        out = np.empty((n, len(outputs)))
        for j in range(n):
            if inputs:
                uin[:] = values[j]
                self._check(f.fmi2SetReal(c, vin, len(inputs), uin), "fmi2SetReal")
            self._check(f.fmi2DoStep(c, self.t, h, fmi2True), "fmi2DoStep")
            self._advance(h)
            self._check(f.fmi2GetReal(c, vout, len(outputs), buf), "fmi2GetReal")
            out[j] = buf
        return out

    def _check(self, status: int, call: str) -> None:
        if status != 0:
            raise FMICallException(call, status)

    # ------------------------------------------------------------------ FMU state
    def save_state(self):
        """The FMU state and the driver's clock, for :meth:`restore_state`."""
        return self.fmu.getFMUstate(), (self.t, self._base, self._k, self._h_last)

    def restore_state(self, saved) -> None:
        state, clock = saved
        self.fmu.setFMUstate(state)
        self.t, self._base, self._k, self._h_last = clock

    def free_state(self, saved) -> None:
        self.fmu.freeFMUstate(saved[0])


def fmpy_only_python(tmp_path: Path) -> list[str]:
    """A command running Python with only fmpy and its dependencies importable, which first
    checks that this project, casadi and mujoco are not; append the script to its last item."""
    import fmpy

    site = Path(fmpy.__file__).resolve().parents[1]
    lib = tmp_path / "fmpy_only"
    lib.mkdir()
    for name in ("fmpy", "lxml", "attr", "attrs", "numpy", "numpy.libs"):
        if (site / name).exists():
            (lib / name).symlink_to(site / name)
    return [sys.executable, "-I", "-S", "-c", f"import sys; sys.path.insert(0, {str(lib)!r})\n"
            + textwrap.dedent("""
                for m in ("casadi", "mujoco", "fmus", "controllers", "cosim", "hardware"):
                    try:
                        __import__(m)
                        raise SystemExit("importable: " + m)
                    except ImportError:
                        pass
                """)]
