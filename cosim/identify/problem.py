"""The identification problem of one file: the FMU, its configuration, the replays of the logs
to fit, the measured samples and their noise, and the map from the fitted parameters (theta,
in the file's order) to FMU values. ``residuals(theta)`` is what the fit minimises:
(predicted - measured) / noise of every measured scalar at every sample after ``skip``, all
fitted logs one after the other."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..studies.errors import InputError
from .logs import Log, read_log
from .replay import FmuModel, Replay, ReplayError
from .spec import FitParam, IdentifySpec, load_spec

#: residual of every sample when a replay fails (an FMU error: unstable, a refused value), in
#: noise units: far above any fit, so the optimiser steps back
FAILED_RESIDUAL = 1e6


@dataclass
class Signal:
    output: str               # the measured FMU output (vector base name or scalar)
    scalars: list[str]        # its FMU scalar names
    column: str               # the log column it was measured as
    noise: np.ndarray         # std per scalar, the output's unit
    estimated: bool           # True: noise estimated from the log (third differences)


def noise_estimate(y: np.ndarray, valid: np.ndarray | None = None) -> np.ndarray:
    """Per column, the std of white measurement noise from the third differences of a signal
    that is smooth at the sampling rate: var(d3 y) = 20 sigma^2 (the motion's own third
    difference, its third derivative times dt^3, is 1e-6 rad for the fast excitation at 1 ms;
    the second difference's 3e-5 rad is not small against an encoder's quantum). Floor: 1e-9
    of the signal's size (a noiseless column would otherwise weigh without bound). ``valid``:
    which third differences to use (rows i..i+3 for the i-th), e.g. not those of a HIL log's
    held or shifted rows."""
    d3 = np.diff(y, n=3, axis=0)
    if valid is not None and np.any(valid[:d3.shape[0]]):
        d3 = d3[valid[:d3.shape[0]]]
    sigma = np.std(d3, axis=0) / np.sqrt(20.0)
    return np.maximum(sigma, 1e-9 * np.maximum(np.max(np.abs(y), axis=0), 1e-30))


class Problem:
    def __init__(self, spec: IdentifySpec):
        self.spec = spec
        self.model = FmuModel.open(spec.fmu)
        var = self.model.variables
        self.base = dict(spec.values)
        for name in self.base:
            if name not in var:
                raise InputError(f"{spec.file}: configuration value {name!r}: the FMU has no "
                                 "such variable")
        self.params = spec.params
        self.targets: list[list[str]] = []
        self.nominal: list[np.ndarray] = []
        for p in self.params:
            where = spec.where.get(f"fit.{p.label}", str(spec.file))
            names = [s for t in p.targets for s in self.model.scalars(t, where)]
            for s in names:
                if var[s].causality != "parameter" or var[s].type != "Real":
                    raise InputError(f"{where}: fit {p.label}: {s} is not a Real parameter of "
                                     "the FMU")
            self.targets.append(names)
            self.nominal.append(np.array([self.model.nominal(s, self.base) for s in names]))
            _default_bounds(p, names, var, self.nominal[-1], where)
        self.signals: list[Signal] = []
        outputs = []
        for m in spec.measured:
            where = spec.where.get(f"measured.{m.output}", str(spec.file))
            names = self.model.scalars(m.output, where)
            outputs += names
            self.signals.append(Signal(m.output, names, m.column, np.empty(0), m.noise is None))
        self.logs = [read_log(p) for p in spec.logs]
        self.replays = [self.replay_of(log, outputs) for log in self.logs]
        self.measured = [self.measured_of(log) for log in self.logs]
        self.masks = [log.time >= log.time[0] + spec.skip for log in self.logs]
        for k, (sig, m) in enumerate(zip(self.signals, spec.measured)):
            cols = slice(*self._span(k))
            if m.noise is not None:
                sig.noise = np.full(len(sig.scalars), m.noise)
            else:
                sig.noise = self._noise(cols)
        self.sigma = np.concatenate([s.noise for s in self.signals])

    def _noise(self, cols: slice) -> np.ndarray:
        """The noise std of measured columns from every fitted log's third differences (on the
        HIL bench only where the link held and shifted nothing: ``Schedule.clean_windows``;
        none across two logs)."""
        valid = []
        for y, rp in zip(self.measured, self.replays):
            n = max(y.shape[0] - 3, 0)
            ok = rp.schedule.clean_windows() if rp.schedule is not None else np.ones(n, bool)
            valid += [ok[:n], np.zeros(min(3, y.shape[0]), dtype=bool)]
        y = np.vstack([y[:, cols] for y in self.measured])
        return noise_estimate(y, np.concatenate(valid)[:max(y.shape[0] - 3, 0)])

    def _span(self, k: int) -> tuple[int, int]:
        start = sum(len(s.scalars) for s in self.signals[:k])
        return start, start + len(self.signals[k].scalars)

    def replay_of(self, log: Log, outputs: list[str] | None = None) -> Replay:
        outputs = outputs or [s for sig in self.signals for s in sig.scalars]
        return Replay(self.model, log, self.spec.inputs, outputs, self.spec.step,
                      self.spec.where)

    def measured_of(self, log: Log) -> np.ndarray:
        return np.hstack([log.column(s.column, len(s.scalars),
                                     self.spec.where.get(f"measured.{s.output}", ""))
                          for s in self.signals])

    # -- parameters
    def start(self) -> np.ndarray:
        x = []
        for p, nom in zip(self.params, self.nominal):
            v = p.start if p.start is not None else (1.0 if p.scale else float(nom[0]))
            x.append(float(np.clip(v, p.low, p.high)))
        return self.snap(np.array(x))

    def snap(self, theta: np.ndarray) -> np.ndarray:
        """Discrete parameters on their grid (low + whole multiples of grid), within bounds."""
        theta = np.array(theta, dtype=float)
        for i, p in enumerate(self.params):
            if p.grid:
                k = np.round((theta[i] - p.low) / p.grid)
                theta[i] = min(p.low + k * p.grid, p.high)
        return theta

    def grid_values(self, i: int) -> np.ndarray:
        p = self.params[i]
        n = int(np.floor((p.high - p.low) / p.grid + 1e-9))
        return p.low + p.grid * np.arange(n + 1)

    def values(self, theta) -> dict[str, object]:
        """The FMU values of a replay: the configuration with the fitted parameters over it."""
        out = dict(self.base)
        for p, names, nom, x in zip(self.params, self.targets, self.nominal, theta):
            for s, v in zip(names, nom):
                out[s] = float(v * x) if p.scale else float(x)
        return out

    def fitted_values(self, theta) -> dict[str, float]:
        """Only the FMU parameters the fit sets (scalar name -> value)."""
        return {s: v for s, v in self.values(theta).items()
                if any(s in names for names in self.targets)}

    # -- residuals
    def predict(self, theta, replay: Replay) -> np.ndarray:
        return replay.run(self.values(self.snap(theta)))

    def residuals(self, theta) -> np.ndarray:
        out = []
        for rp, y, mask in zip(self.replays, self.measured, self.masks):
            try:
                pred = self.predict(theta, rp)
                r = (pred[mask] - y[mask]) / self.sigma
                if not np.all(np.isfinite(r)):
                    raise ReplayError("non-finite output")
            except ReplayError:
                r = np.full((int(mask.sum()), self.sigma.size), FAILED_RESIDUAL)
            out.append(r.ravel())
        return np.concatenate(out)

    def close(self) -> None:
        self.model.close()


def _default_bounds(p: FitParam, names: list[str], var: dict, nominal: np.ndarray,
                    where: str) -> None:
    """Bounds not given: from the modelDescription's min/max of the targets (for a scale, the
    widest factor that keeps every target within its own)."""
    if p.low is not None:
        return
    lows, highs = [], []
    for s, nom in zip(names, nominal):
        lo, hi = var[s].min, var[s].max
        if lo is None or hi is None:
            raise InputError(f"{where}: fit {p.label}: {s} has no min and max in the "
                             "modelDescription: give bounds: [LOW, HIGH]")
        lo, hi = float(lo), float(hi)
        if p.scale:
            if nom == 0:
                raise InputError(f"{where}: fit {p.label}: {s} is 0: a scale cannot move it")
            lo, hi = sorted((lo / nom, hi / nom))
        lows.append(lo)
        highs.append(hi)
    p.low, p.high = max(lows), min(highs)
    if not p.low < p.high:
        raise InputError(f"{where}: fit {p.label}: its targets' min/max leave no range: give "
                         "bounds")


_CACHE: dict[str, Problem] = {}


def cached_problem(spec_file: str) -> Problem:
    """One Problem per identification file in this process (a Dask worker builds its own once)."""
    if spec_file not in _CACHE:
        _CACHE[spec_file] = Problem(load_spec(Path(spec_file)))
    return _CACHE[spec_file]


def residuals_of(spec_file: str, theta: list[float]) -> np.ndarray:
    """Module-level, picklable: the residuals of one theta (a task on a Dask worker)."""
    return cached_problem(spec_file).residuals(np.asarray(theta))
