"""How well a plant predicts a log: the replay's outputs against the measured ones, per signal
element, as the normalised RMS error NRMSE = RMS(predicted - measured) / (max - min of the
measured element over the compared samples), and per signal the worst element's."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .logs import Log
from .problem import Problem
from .replay import ReplayError


@dataclass
class Prediction:
    log: Log
    label: str                  # e.g. "nominal", "identified"
    time: np.ndarray
    measured: np.ndarray        # samples x scalars (after skip)
    predicted: np.ndarray | None  # None: the replay failed
    error: str | None = None
    replay: str = ""            # how the log was replayed (the applied inputs, or as sent)

    def nrmse(self) -> np.ndarray:
        if self.predicted is None:
            return np.full(self.measured.shape[1], np.nan)
        span = np.ptp(self.measured, axis=0)
        rms = np.sqrt(np.mean((self.predicted - self.measured) ** 2, axis=0))
        return rms / np.where(span > 0, span, np.nan)


def nominal_theta(problem: Problem) -> np.ndarray:
    """Every scale 1, every variable at its configured (or modelDescription) value."""
    return problem.snap(np.array([1.0 if p.scale else float(nom[0])
                                  for p, nom in zip(problem.params, problem.nominal)]))


def predict(problem: Problem, log: Log, theta, label: str) -> Prediction:
    rp = problem.replay_of(log)
    mask = log.time >= log.time[0] + problem.spec.skip
    y = problem.measured_of(log)[mask]
    try:
        pred = problem.predict(np.asarray(theta), rp)[mask]
        err = None
    except ReplayError as e:
        pred, err = None, str(e)
    return Prediction(log, label, log.time[mask], y, pred, err, rp.note)


def per_signal(problem: Problem, pred: Prediction) -> dict[str, dict]:
    """signal -> {"nrmse": [per element], "worst": max}"""
    out, col = {}, 0
    e = pred.nrmse()
    for sig in problem.signals:
        n = len(sig.scalars)
        vals = e[col:col + n]
        out[sig.output] = {"nrmse": [float(v) for v in vals],
                           "worst": float(np.nanmax(vals)) if np.any(np.isfinite(vals))
                           else float("nan")}
        col += n
    return out
