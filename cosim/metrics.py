"""Scalar metrics of a recorded run, declared in a scenario's ``metrics:`` section.

Each metric is ``name: {type: TYPE, signal: component.variable, ...}``; the optional
``from``/``to`` (s) restrict it to a time window. Signals are added to the recording
automatically. A metric that cannot be computed (e.g. the signal never settles) is ``null``.
"""

from __future__ import annotations

import math

import numpy as np


def _window(rec, body):
    t = rec.time
    lo = float(body.get("from", -math.inf))
    hi = float(body.get("to", math.inf))
    return (t >= lo - 1e-12) & (t <= hi + 1e-12)


def _sig(rec, body, key="signal"):
    return rec[body[key]]


def _final(rec, body):
    return float(_sig(rec, body)[_window(rec, body)][-1])


def _max(rec, body):
    return float(np.max(_sig(rec, body)[_window(rec, body)]))


def _min(rec, body):
    return float(np.min(_sig(rec, body)[_window(rec, body)]))


def _max_abs(rec, body):
    return float(np.max(np.abs(_sig(rec, body)[_window(rec, body)])))


def _mean(rec, body):
    return float(np.mean(_sig(rec, body)[_window(rec, body)]))


def _rms(rec, body):
    x = _sig(rec, body)[_window(rec, body)]
    return float(np.sqrt(np.mean(x**2)))


def _reference(rec, body):
    ref = body.get("reference", 0.0)
    return rec[ref] if isinstance(ref, str) else float(ref)


def _rms_error(rec, body):
    w = _window(rec, body)
    ref = _reference(rec, body)
    err = _sig(rec, body)[w] - (ref[w] if isinstance(ref, np.ndarray) else ref)
    return float(np.sqrt(np.mean(err**2)))


def _settle_time(rec, body):
    """First time after which |signal - target| stays within band until the end."""
    w = _window(rec, body)
    t = rec.time[w]
    x = _sig(rec, body)[w]
    outside = np.abs(x - float(body["target"])) > float(body["band"])
    if outside[-1]:
        return None
    idx = np.nonzero(outside)[0]
    return float(t[0] if idx.size == 0 else t[min(idx[-1] + 1, t.size - 1)])


#: type -> (function, required keys)
METRICS = {
    "final": (_final, ("signal",)),
    "max": (_max, ("signal",)),
    "min": (_min, ("signal",)),
    "max_abs": (_max_abs, ("signal",)),
    "mean": (_mean, ("signal",)),
    "rms": (_rms, ("signal",)),
    "rms_error": (_rms_error, ("signal",)),
    "settle_time": (_settle_time, ("signal", "target", "band")),
}
OPTIONAL = ("from", "to", "reference", "type")


def signals_of(body: dict) -> list[str]:
    out = [body[k] for k in ("signal",) if isinstance(body.get(k), str)]
    if isinstance(body.get("reference"), str):
        out.append(body["reference"])
    return out


def check_metric(body: dict, models: dict) -> list[str]:
    """Problems with a metric declaration (unknown keys, signals that do not exist)."""
    fn, required = METRICS[body["type"]]
    problems = []
    for k in required:
        if k not in body:
            problems.append(f"missing {k!r}")
    for k in body:
        if k not in required and k not in OPTIONAL:
            problems.append(f"unknown key {k!r}")
    for s in signals_of(body):
        comp, _, var = s.partition(".")
        if comp not in models or var not in models[comp].variables:
            problems.append(f"signal {s!r} is not a scalar variable of a component")
    return problems


def compute(metrics: dict[str, dict], rec) -> dict[str, float | None]:
    out = {}
    for name, body in metrics.items():
        fn, _ = METRICS[body["type"]]
        try:
            value = fn(rec, body)
        except (ValueError, IndexError):  # empty window, NaN
            value = None
        out[name] = None if value is None or not math.isfinite(value) else value
    return out
