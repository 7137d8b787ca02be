"""fmpy drivers of one FMU instance, and the isolated Pythons, shared by the FMU tests."""

from __future__ import annotations

import sys
import textwrap
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from cosim.fmu_instance import make_callbacks


class LoggedSlave:
    """One instance of an extracted FMU with its log messages collected in ``messages``; left
    in initialization mode with ``params`` set (``start()`` ends it)."""

    def __init__(self, md, unzipped, name: str, start: float = 0.0, logging_on: bool = False,
                 min_status: int | None = None, **params):
        self.md = md
        self.vr = {v.name: v.valueReference for v in md.modelVariables}
        self.types = {v.name: v.type for v in md.modelVariables}
        self.messages: list[str] = []
        # routed through cosim's one logger dispatcher (fmpy's proxy has a single target)
        levels = {} if min_status is None else {"min_status": min_status}
        self._cb = make_callbacks(name, self.messages, **levels)
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipped, modelIdentifier=name,
                             instanceName=name)
        self.fmu.instantiate(callbacks=self._cb, loggingOn=logging_on)
        self.fmu.setupExperiment(startTime=start)
        self.fmu.enterInitializationMode()
        self.set(**params)

    def set(self, **params):
        for name, value in params.items():
            kind = self.types[name]
            if kind == "String":
                self.fmu.setString([self.vr[name]], [value])
            elif kind == "Integer":
                self.fmu.setInteger([self.vr[name]], [int(value)])
            else:
                self.fmu.setReal([self.vr[name]], [float(value)])

    def start(self):
        self.fmu.exitInitializationMode()
        return self

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


class Slave:
    """One initialised FMU instance stepped by its sample period ``T_s``; vectors by base name."""

    def __init__(self, path, params=None, T_s: float = 1e-3):
        md = read_model_description(str(path))
        self.md = md
        self.vars = {v.name: v for v in md.modelVariables}
        self.T_s = T_s
        ident = md.coSimulation.modelIdentifier
        self.fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(path)),
                             modelIdentifier=ident, instanceName=ident)
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=0.0)
        for name, value in (params or {}).items():
            self.set(name, value)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        self.t = 0.0

    def _names(self, name, n):
        return [name] if name in self.vars else [f"{name}[{i + 1}]" for i in range(n)]

    def set(self, name, value):
        value = np.atleast_1d(np.asarray(value, float))
        names = self._names(name, value.size)
        vrs = [self.vars[n].valueReference for n in names]
        if self.vars[names[0]].type == "Integer":
            self.fmu.setInteger(vrs, [int(x) for x in value])
        else:
            self.fmu.setReal(vrs, list(value))

    def get(self, name, n=1):
        return np.array(self.fmu.getReal([self.vars[x].valueReference
                                          for x in self._names(name, n)]))

    def step(self, n=1):
        self.fmu.doStep(currentCommunicationPoint=self.t, communicationStepSize=n * self.T_s)
        self.t += n * self.T_s

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def blocking_preamble(blocked=("casadi", "controllers", "fmus", "cosim")) -> str:
    """Start of a ``python -I -c`` script in which the ``blocked`` packages cannot be imported
    (and a check that casadi really is not); it imports json and sys."""
    return textwrap.dedent(f"""
        import importlib.abc, json, sys
        class Block(importlib.abc.MetaPathFinder):
            def find_spec(self, name, path, target=None):
                if name.split('.')[0] in {tuple(blocked)!r}:
                    raise ImportError('blocked: ' + name)
        sys.meta_path.insert(0, Block())
        try:
            import casadi
            sys.exit('casadi importable')
        except ImportError:
            pass
        """)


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
                for m in ("casadi", "mujoco", "fmus", "controllers"):
                    try:
                        __import__(m)
                        raise SystemExit("importable: " + m)
                    except ImportError:
                        pass
                """)]
