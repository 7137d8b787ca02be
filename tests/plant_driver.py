"""A plant.fmu instance driven through fmpy for the realism tests: parameters and inputs by name
(vectors by base name, Booleans and Integers by their type)."""

from __future__ import annotations

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave

from cosim.fmu_instance import make_callbacks
from fmus.plant.realism_interface import PRESETS, TERMS

NOISE_OFF = {"ft_noise_std": [0.0] * 6, "ft_bias_S": [0.0] * 6, "ft_drift_rate": [0.0] * 6}
ALL_TERMS_OFF = {name: False for name in TERMS}


def only(*terms: str) -> dict:
    """The realistic preset with just these realism terms on."""
    return {"preset": PRESETS["realistic"], **ALL_TERMS_OFF, **{t: True for t in terms}}


class Plant:
    _unzipped: dict = {}

    def __init__(self, path, messages: list | None = None, **params):
        """``messages``: a list that collects the FMU's log (the instance logs everything)."""
        path = str(path)
        self.md = read_model_description(path)
        if path not in Plant._unzipped:
            Plant._unzipped[path] = extract(path)
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=Plant._unzipped[path],
                             modelIdentifier="plant", instanceName="plant")
        if messages is None:
            self.fmu.instantiate()
        else:
            self._callbacks = make_callbacks("plant", messages, min_status=0)
            self.fmu.instantiate(callbacks=self._callbacks, loggingOn=True)
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        self.set(**params)
        self.fmu.exitInitializationMode()
        self.t = 0.0

    def _names(self, name):
        if name in self.vars:
            return [name]
        n = sum(1 for v in self.vars if v.startswith(name + "["))
        return [f"{name}[{i + 1}]" for i in range(n)]

    def set(self, **values):
        for name, value in values.items():
            names = self._names(name)
            vals = np.atleast_1d(value)
            if len(vals) == 1 and len(names) > 1:
                vals = np.repeat(vals, len(names))
            kind = self.vars[names[0]].type
            vrs = [self.vars[n].valueReference for n in names]
            if kind == "Boolean":
                self.fmu.setBoolean(vrs, [bool(v) for v in vals])
            elif kind in ("Integer", "Enumeration"):
                self.fmu.setInteger(vrs, [int(v) for v in vals])
            else:
                self.fmu.setReal(vrs, [float(v) for v in vals])

    def get(self, name):
        names = self._names(name)
        out = np.array(self.fmu.getReal([self.vars[n].valueReference for n in names]))
        return out if len(names) > 1 else float(out[0])

    def step(self, h=0.001, **inputs):
        self.set(**inputs)
        self.fmu.doStep(currentCommunicationPoint=self.t, communicationStepSize=h)
        self.t += h

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()
