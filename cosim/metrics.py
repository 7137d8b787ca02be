"""Scalar metrics of a recorded run, declared in a scenario's ``metrics:`` section.

Each metric is ``name: {type: TYPE, signal: component.variable, ...}``; the optional
``from``/``to`` (s) or ``last`` (the final seconds of the run) restrict it to a time window,
and ``scale`` multiplies the result (e.g. 1000 for m -> mm). Signals are added to the
recording automatically. A metric that cannot be computed (e.g. the signal never settles) is
``null``.

Types: final, max, min, max_abs, mean, half_range (half peak-to-peak), rms, rms_error (signal - reference), rmse_vector
(Euclidean norm of signals - references, RMS over time), settle_time (time after which
|signal - target| <= band for good), contact_settle_time (the same, counted from the first
sample where ``contact`` > 0.5), falls (times ``signal`` drops from > 0.5 to <= 0.5 after it
first rose), sampled (``stat`` = min/max/mean/count of ``signal`` at the samples where
``when`` > 0.5), rmse_axes (like rmse_vector, one RMS per axis: a list).
Any metric given ``windows: [[t0, t1], ...]`` instead of from/to is a list, one value per
window (e.g. per path segment).
"""

from __future__ import annotations

import math

import numpy as np


def _window(rec, body):
    t = rec.time
    lo = float(body.get("from", -math.inf))
    hi = float(body.get("to", math.inf))
    if "last" in body and t.size:
        lo = max(lo, t[-1] - float(body["last"]))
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


def _half_range(rec, body):
    """Half the peak-to-peak spread (the '+-' of a fluctuating signal)."""
    x = _sig(rec, body)[_window(rec, body)]
    return float(0.5 * (np.max(x) - np.min(x)))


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


def _rmse_vector(rec, body):
    w = _window(rec, body)
    sq = 0.0
    for sig, ref in zip(body["signals"], body["references"]):
        r = rec[ref][w] if isinstance(ref, str) else float(ref)
        sq = sq + (rec[sig][w] - r) ** 2
    return float(np.sqrt(np.mean(sq)))


def _rmse_axes(rec, body):
    w = _window(rec, body)
    out = []
    for sig, ref in zip(body["signals"], body["references"]):
        r = rec[ref][w] if isinstance(ref, str) else float(ref)
        out.append(float(np.sqrt(np.mean((rec[sig][w] - r) ** 2))))
    return out


def _contact_settle_time(rec, body):
    """Seconds from the first contact until |signal - target| stays within band."""
    w = _window(rec, body)
    t, x, c = rec.time[w], _sig(rec, body)[w], rec[body["contact"]][w]
    touched = np.nonzero(c > 0.5)[0]
    if touched.size == 0:
        return None
    first = touched[0]
    outside = np.abs(x[first:] - float(body["target"])) > float(body["band"])
    if outside[-1]:
        return None
    idx = np.nonzero(outside)[0]
    settled = first if idx.size == 0 else first + min(idx[-1] + 1, outside.size - 1)
    return float(t[settled] - t[first])


def _falls(rec, body):
    x = _sig(rec, body)[_window(rec, body)] > 0.5
    rises = np.nonzero(x)[0]
    if rises.size == 0:
        return 0.0
    x = x[rises[0]:]
    return float(np.count_nonzero(x[:-1] & ~x[1:]))


def _sampled(rec, body):
    w = _window(rec, body)
    x = _sig(rec, body)[w][rec[body["when"]][w] > 0.5]
    stat = body.get("stat", "mean")
    if stat == "count":
        return float(x.size)
    if x.size == 0:
        return None
    return float({"min": np.min, "max": np.max, "mean": np.mean, "std": np.std}[stat](x))


#: type -> (function, required keys)
METRICS = {
    "final": (_final, ("signal",)),
    "max": (_max, ("signal",)),
    "min": (_min, ("signal",)),
    "max_abs": (_max_abs, ("signal",)),
    "mean": (_mean, ("signal",)),
    "half_range": (_half_range, ("signal",)),
    "rms": (_rms, ("signal",)),
    "rms_error": (_rms_error, ("signal",)),
    "settle_time": (_settle_time, ("signal", "target", "band")),
    "contact_settle_time": (_contact_settle_time, ("signal", "contact", "target", "band")),
    "rmse_vector": (_rmse_vector, ("signals", "references")),
    "rmse_axes": (_rmse_axes, ("signals", "references")),
    "falls": (_falls, ("signal",)),
    "sampled": (_sampled, ("signal", "when")),
}
OPTIONAL = ("from", "to", "last", "reference", "type", "scale", "stat", "windows")


def signals_of(body: dict) -> list[str]:
    out = [body[k] for k in ("signal", "reference", "contact", "when")
           if isinstance(body.get(k), str)]
    for k in ("signals", "references"):
        out += [s for s in body.get(k, []) if isinstance(s, str)]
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
    windows = body.get("windows")
    if windows is not None and (not isinstance(windows, list) or not all(
            isinstance(w, list) and len(w) == 2 for w in windows)):
        problems.append("windows must be a list of [from, to] pairs (s)")
    if body["type"] in ("rmse_vector", "rmse_axes") and not problems:
        if not isinstance(body["signals"], list) or not isinstance(body["references"], list) \
                or len(body["signals"]) != len(body["references"]):
            problems.append("signals and references must be lists of the same length")
    if body.get("stat", "mean") not in ("min", "max", "mean", "std", "count"):
        problems.append(f"stat {body['stat']!r} is not one of min, max, mean, std, count")
    for s in signals_of(body):
        comp, _, var = s.partition(".")
        if comp not in models or var not in models[comp].variables:
            problems.append(f"signal {s!r} is not a scalar variable of a component")
    return problems


def _one(fn, rec, body):
    """The metric's value(s), scaled; None where it cannot be computed."""
    try:
        value = fn(rec, body)
    except (ValueError, IndexError):  # empty window
        return None
    scale = float(body.get("scale", 1.0))
    if isinstance(value, list):
        return [None if v is None or not math.isfinite(v) else v * scale for v in value]
    return None if value is None or not math.isfinite(value) else value * scale


def compute(metrics: dict[str, dict], rec) -> dict[str, float | list | None]:
    out = {}
    for name, body in metrics.items():
        fn, _ = METRICS[body["type"]]
        if "windows" in body:
            out[name] = [_one(fn, rec, {**body, "from": t0, "to": t1})
                         for t0, t1 in body["windows"]]
        else:
            out[name] = _one(fn, rec, body)
    return out
