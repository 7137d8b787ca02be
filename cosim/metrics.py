"""Scalar metrics of a recorded run, declared in a scenario's ``metrics:`` section.

Each metric is ``name: {type: TYPE, signal: component.variable, ...}``; the optional
``from``/``to`` (s) or ``last`` (the final seconds of the run) restrict it to a time window,
and ``scale`` multiplies the result (e.g. 1000 for m -> mm). Signals are added to the
recording automatically. A metric that cannot be computed (e.g. the signal never settles) is
``null``.

Types: final, max, min, max_abs, mean, half_range (half peak-to-peak), rms, rms_error (signal - reference), rmse_vector
(Euclidean norm of signals - references, RMS over time), settle_time (time after which
|signal - target| <= band for good), contact_settle_time (the same, counted from the first
sample where ``contact`` > 0.5), falls (times ``signal`` drops from > ``threshold`` to
<= ``threshold`` after it first rose above it; ``threshold`` 0.5 unless given, for a 0/1
flag), sampled (``stat`` = min/max/mean/count of ``signal`` at the samples where ``when`` > 0.5), rmse_axes (like rmse_vector, one RMS per axis: a list).
Any metric given ``windows: [[t0, t1], ...]`` instead of from/to is a list, one value per
window (e.g. per path segment). ``description`` (optional) says in words what it is and its
target; ``cosim run`` prints it under its table.

``sensor_rate_hz: R`` (optional ``sensor_cutoff_hz: C``, default R/4) computes the metric on
what a sensor sampling at R Hz would report of ``signal`` (or ``signals``), not on the signal
itself: a second-order Butterworth anti-aliasing low-pass at C Hz (bilinear transform with
pre-warping at the recording's step, starting at rest at the first value), sampled every 1/R s
and held between samples. ``contact``, ``when`` and references are used as recorded. The
recording must resolve the sensor (its interval at most half the sensor period), else the
metric is null. Name such a metric after the signal it uses (``peak_force_sensor200Hz_N``).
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
    x = _sig(rec, body)[_window(rec, body)] > float(body.get("threshold", 0.5))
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


# ----------------------------------------------------------------- what a sensor would give


def butterworth_lowpass(x: np.ndarray, dt: float, cutoff_hz: float) -> np.ndarray:
    """Second-order Butterworth low-pass of ``x`` sampled every ``dt`` s, cutoff ``cutoff_hz``
    (bilinear transform, pre-warped so that the -3 dB point is at the cutoff), starting in
    steady state at x[0]."""
    k = np.tan(np.pi * cutoff_hz * dt)  # pre-warped analogue cutoff times dt / 2
    norm = 1.0 + np.sqrt(2.0) * k + k * k
    b0 = k * k / norm
    b1, b2 = 2.0 * b0, b0
    a1 = 2.0 * (k * k - 1.0) / norm
    a2 = (1.0 - np.sqrt(2.0) * k + k * k) / norm
    y = np.empty_like(x, dtype=float)
    x1 = x2 = y1 = y2 = float(x[0]) if x.size else 0.0
    for i, xi in enumerate(x.tolist()):  # direct form I; a Python loop: 60 000 samples ~ 30 ms
        yi = b0 * xi + b1 * x1 + b2 * x2 - a1 * y1 - a2 * y2
        x2, x1, y2, y1 = x1, xi, y1, yi
        y[i] = yi
    return y


def sensed(t: np.ndarray, x: np.ndarray, rate_hz: float, cutoff_hz: float) -> np.ndarray:
    """What a sensor sampling ``x`` at ``rate_hz`` behind an anti-aliasing low-pass at
    ``cutoff_hz`` reports at the recording times ``t``: its latest sample (zero-order hold).
    Raises ValueError when the recording does not resolve the sensor period."""
    if t.size < 2:
        raise ValueError("too few samples")
    dt = float(np.median(np.diff(t)))
    if dt > 0.5 / rate_hz * (1 + 1e-9):
        raise ValueError(f"a recording every {dt:g} s cannot show a {rate_hz:g} Hz sensor")
    y = butterworth_lowpass(np.asarray(x, dtype=float), dt, cutoff_hz)
    # sample j is taken at the first recording time >= j / rate
    tick = np.floor((t - t[0]) * rate_hz + 1e-6)
    new = np.concatenate(([True], np.diff(tick) > 0))
    return y[np.maximum.accumulate(np.where(new, np.arange(t.size), 0))]


class _SensedRecording:
    """A recording whose ``names`` read as a sensor at ``rate_hz`` would report them.
    ``cache`` shares each sensed signal between the metrics of one recording (filtering is
    most of a sensor metric's cost)."""

    def __init__(self, rec, names, rate_hz: float, cutoff_hz: float, cache: dict):
        self._rec, self.time = rec, rec.time
        self._sensed = {}
        for n in names:
            key = (n, rate_hz, cutoff_hz)
            if key not in cache:
                cache[key] = sensed(rec.time, rec[n], rate_hz, cutoff_hz)
            self._sensed[n] = cache[key]

    def __getitem__(self, name):
        return self._sensed[name] if name in self._sensed else self._rec[name]


def _sensor_view(rec, body, cache: dict):
    """``rec`` as the metric's sensor sees it (or ``rec`` itself without a sensor)."""
    if "sensor_rate_hz" not in body:
        return rec
    rate = float(body["sensor_rate_hz"])
    cutoff = float(body.get("sensor_cutoff_hz", rate / 4.0))
    names = [body["signal"]] if isinstance(body.get("signal"), str) else []
    names += [s for s in body.get("signals", []) if isinstance(s, str)]
    return _SensedRecording(rec, names, rate, cutoff, cache)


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
OPTIONAL = ("from", "to", "last", "reference", "type", "scale", "stat", "windows",
            "sensor_rate_hz", "sensor_cutoff_hz", "threshold", "description")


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
    problems += _sensor_problems(body)
    if "threshold" in body and body["type"] != "falls":
        problems.append("threshold is an option of falls only")
    elif "threshold" in body and not _finite(body["threshold"]):
        problems.append(f"threshold {body['threshold']!r} must be a number")
    if body.get("stat", "mean") not in ("min", "max", "mean", "std", "count"):
        problems.append(f"stat {body['stat']!r} is not one of min, max, mean, std, count")
    for s in signals_of(body):
        comp, _, var = s.partition(".")
        if comp not in models or var not in models[comp].variables:
            problems.append(f"signal {s!r} is not a scalar variable of a component")
    return problems


def _finite(value) -> bool:
    try:
        return math.isfinite(float(value))
    except (TypeError, ValueError):
        return False


def _positive(value) -> float | None:
    try:
        x = float(value)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) and x > 0 else None


def _sensor_problems(body: dict) -> list[str]:
    if "sensor_rate_hz" not in body:
        return (["sensor_cutoff_hz needs sensor_rate_hz (the sensor's sampling rate, Hz)"]
                if "sensor_cutoff_hz" in body else [])
    rate = _positive(body["sensor_rate_hz"])
    if rate is None:
        return [f"sensor_rate_hz {body['sensor_rate_hz']!r} must be a positive number (Hz)"]
    if "sensor_cutoff_hz" in body:
        cutoff = _positive(body["sensor_cutoff_hz"])
        if cutoff is None or cutoff >= rate / 2:
            return [f"sensor_cutoff_hz {body['sensor_cutoff_hz']!r} must be a positive number "
                    f"(Hz) below half the sensor rate ({rate / 2:g} Hz)"]
    return []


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
    out, sensed_signals = {}, {}
    for name, body in metrics.items():
        fn, _ = METRICS[body["type"]]
        try:
            view = _sensor_view(rec, body, sensed_signals)
        except ValueError:  # the recording does not resolve the sensor
            out[name] = [None] * len(body["windows"]) if "windows" in body else None
            continue
        if "windows" in body:
            out[name] = [_one(fn, view, {**body, "from": t0, "to": t1})
                         for t0, t1 in body["windows"]]
        else:
            out[name] = _one(fn, view, body)
    return out
