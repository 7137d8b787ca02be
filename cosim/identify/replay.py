"""Open-loop replay: a log's recorded commands (what reached the FMU, one row per
communication step) fed into a fresh instance of the FMU with chosen parameter values, its
outputs read after every step. The FMU's own feedback (a servo drive's loops in the plant)
runs as it ran on the bench; nothing outside the FMU is in the loop.

Alignment: row k of a recording holds the inputs the FMU stepped from t_k with and the outputs
it had at t_k (``cosim run``'s recording), so the replay sets row k's inputs, steps to t_k+1
and compares its outputs with row k + 1. A replay of a log with the parameters it was recorded
with reproduces it bit for bit (tests/test_identify.py).

A ``cosim hil run`` recording with the emulator's record of what it applied (``applied.py``)
is replayed tick by tick instead: tick j steps with the inputs of the row the emulator applied
at j, and row k is compared with the outputs of the tick it holds; a held or shifted step on
the bench is then one in the replay too. Without that record the rows are replayed as sent
(``Replay.note`` says which).
"""

from __future__ import annotations

import ctypes
import shutil
import tempfile
from dataclasses import dataclass

import numpy as np

from ..studies.errors import InputError
from .applied import read_schedule
from .logs import Log


class ReplayError(RuntimeError):
    """The FMU refused the values or failed during the replay (e.g. unstable)."""


@dataclass
class FmuModel:
    """An FMU's variables and its extracted files, shared by every replay of it."""

    path: str
    md: object
    unzipdir: str

    @classmethod
    def open(cls, fmu: str) -> "FmuModel":
        from fmpy import extract, read_model_description

        from .. import registry

        path = fmu
        if not fmu.endswith(".fmu"):
            if fmu not in registry.PROJECT_FMUS:
                raise InputError(f"fmu {fmu!r}: no project FMU of that name and no .fmu path")
            path = str(registry.build(fmu)[0])
        md = read_model_description(path, validate=False)
        return cls(path, md, extract(path, unzipdir=tempfile.mkdtemp(prefix="identify-")))

    def close(self) -> None:
        shutil.rmtree(self.unzipdir, ignore_errors=True)

    @property
    def variables(self) -> dict:
        return {v.name: v for v in self.md.modelVariables}

    def scalars(self, name: str, where: str = "") -> list[str]:
        """A scalar variable's name, or a vector's element names name[1]..name[n]."""
        names = self.variables
        if name in names:
            return [name]
        elems = []
        while f"{name}[{len(elems) + 1}]" in names:
            elems.append(f"{name}[{len(elems) + 1}]")
        if not elems:
            from ..scenario.problems import suggest

            raise InputError(f"{where}: the FMU has no variable {name!r}{suggest(name, names)}")
        return elems

    def nominal(self, name: str, values: dict) -> float:
        if name in values:
            return values[name]
        start = self.variables[name].start
        return float(start) if start is not None else 0.0


class Replay:
    """One log replayed: ``run(values)`` -> the measured outputs' predictions (samples x n)."""

    def __init__(self, model: FmuModel, log: Log, inputs: dict[str, object],
                 outputs: list[str], step: float, where: dict[str, str]):
        self.model, self.log, self.step = model, log, step
        dt = np.diff(log.time)
        if np.max(np.abs(dt - step)) > 1e-9 * max(1.0, step):
            raise InputError(f"{log.path}: samples are not {step} s apart (found "
                             f"{dt.min():.6g}..{dt.max():.6g} s); the replay needs one row per "
                             "communication step")
        var = model.variables
        real_vr, real_cols, self.constants = [], [], []
        for name, src in inputs.items():
            scalars = model.scalars(name, where.get(f"inputs.{name}", ""))
            for s in scalars:
                if var[s].causality != "input":
                    raise InputError(f"{where.get(f'inputs.{name}', '')}: {s} is not an input "
                                     "of the FMU")
            if isinstance(src, str):
                cols = log.column(src, len(scalars), where.get(f"inputs.{name}", ""))
                if any(var[s].type != "Real" for s in scalars):
                    raise InputError(f"{where.get(f'inputs.{name}', '')}: only Real inputs "
                                     "can follow a log column")
                real_vr += [var[s].valueReference for s in scalars]
                real_cols.append(cols)
            else:
                self.constants += [(s, src) for s in scalars]
        self.u = np.ascontiguousarray(np.hstack(real_cols)) if real_cols else \
            np.zeros((log.time.size, 0))
        self.u_vr = np.array(real_vr, dtype=np.uint32)
        self.out_names = outputs
        self.y_vr = np.array([var[s].valueReference for s in outputs], dtype=np.uint32)
        self.schedule = None
        if log.path.suffix == ".npz":
            self.schedule, why = read_schedule(log.path.parent, log.time, step)
        else:
            why = "a CSV log"
        self.note = self.schedule.summary() if self.schedule else \
            f"replayed the rows as recorded, no record of the applied inputs ({why})"

    def run(self, values: dict[str, object]) -> np.ndarray:
        """Outputs (rows: the log's samples) of a replay with ``values`` (scalar name -> value:
        the configuration and the fitted parameters)."""
        from fmpy.fmi2 import FMU2Slave

        md, var = self.model.md, self.model.variables
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=self.model.unzipdir,
                        modelIdentifier=md.coSimulation.modelIdentifier, instanceName="replay")
        n, t0, h = self.log.time.size, float(self.log.time[0]), self.step
        y = np.empty((n, self.y_vr.size))
        try:
            fmu.instantiate()
            fmu.setupExperiment(startTime=t0)
            for name, value in values.items():
                _set(fmu, var[name], value)
            fmu.enterInitializationMode()
            for name, value in self.constants:
                _set(fmu, var[name], value)
            # the library's own functions, not fmpy's checked wrappers: this loop is the fit's
            # whole cost, and the status is checked here
            lib = fmu.dll
            su, gr, ds = lib.fmi2SetReal, lib.fmi2GetReal, lib.fmi2DoStep
            su.restype = gr.restype = ds.restype = ctypes.c_int
            ds.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
            su.argtypes = gr.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t,
                                         ctypes.c_void_p]
            nu, ny = self.u_vr.size, self.y_vr.size
            c = fmu.component
            vr_u, vr_y = self.u_vr.ctypes.data, self.y_vr.ctypes.data
            u_base, y_base, row_u, row_y = self.u.ctypes.data, y.ctypes.data, nu * 8, ny * 8
            if nu and su(c, vr_u, nu, u_base) > 1:
                raise ReplayError("the FMU refused the first inputs")
            fmu.exitInitializationMode()
            if gr(c, vr_y, ny, y_base) > 1:
                raise ReplayError("the FMU refused to give its outputs")
            sched = self.schedule
            if sched is None:
                rows, out, y_step = range(n - 1), y, 1
            else:  # the ticks' outputs, then the rows' from them
                rows, out, y_step = sched.rows.tolist(), np.empty((sched.rows.size, ny)), 0
            o_base = out.ctypes.data
            for j, k in enumerate(rows):
                if nu:
                    su(c, vr_u, nu, u_base + k * row_u)
                if ds(c, t0 + j * h, h, 1) > 1:
                    raise ReplayError(f"the FMU failed at t = {t0 + j * h:.6g} s")
                gr(c, vr_y, ny, o_base + (j + y_step) * row_y)
            if sched is not None:
                y[1:] = np.where(sched.ticks[1:, None] >= 0, out[np.maximum(sched.ticks[1:], 0)],
                                 y[0])
            fmu.terminate()
        except ReplayError:
            raise
        except Exception as e:  # fmpy raises FMICallException on an fmi2Error
            raise ReplayError(str(e)) from None
        finally:
            try:
                fmu.freeInstance()
            except Exception:
                pass
        return y


def _set(fmu, v, value) -> None:
    vr = [v.valueReference]
    if v.type == "Real":
        fmu.setReal(vr, [float(value)])
    elif v.type in ("Integer", "Enumeration"):
        fmu.setInteger(vr, [int(value)])
    elif v.type == "Boolean":
        fmu.setBoolean(vr, [bool(value)])
    else:
        raise InputError(f"{v.name}: a {v.type} variable cannot be set by the replay")
