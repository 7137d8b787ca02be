"""Metric functions on hand-made recordings with known answers."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.metrics import compute
from cosim.recording import Recording


def make(**cols):
    names = [n for n in cols if n != "time"]
    rec = Recording(names, len(cols["time"]))
    rec.data[:, 0] = cols["time"]
    for i, n in enumerate(names):
        rec.data[:, i + 1] = cols[n]
    rec.rows = len(cols["time"])
    return rec


def test_window_scale_and_basic_statistics():
    t = np.arange(11) * 0.1
    rec = make(time=t, **{"a.x": t * 2})
    m = compute({"f": {"type": "final", "signal": "a.x"},
                 "mx": {"type": "max", "signal": "a.x", "to": 0.5},
                 "rms": {"type": "rms", "signal": "a.x", "last": 0.2, "scale": 1000},
                 "err": {"type": "rms_error", "signal": "a.x", "reference": 1.0, "from": 0.5,
                         "to": 0.5}}, rec)
    assert m["f"] == pytest.approx(2.0) and m["mx"] == pytest.approx(1.0)
    assert m["rms"] == pytest.approx(1000 * np.sqrt(np.mean([1.6**2, 1.8**2, 2.0**2])))
    assert m["err"] == pytest.approx(0.0)
    assert compute({"h": {"type": "half_range", "signal": "a.x", "from": 0.2}},
                   rec)["h"] == pytest.approx(0.5 * (2.0 - 0.4))


def test_contact_metrics():
    t = np.arange(10) * 1.0
    contact = np.array([0, 0, 1, 1, 0, 1, 1, 1, 1, 1], float)
    force = np.array([0, 0, 20, 13, 0, 12, 10.5, 9.8, 10.2, 10.0])
    rec = make(time=t, **{"p.c": contact, "p.f": force})
    m = compute({"settle": {"type": "contact_settle_time", "signal": "p.f", "contact": "p.c",
                            "target": 10.0, "band": 1.0},
                 "losses": {"type": "falls", "signal": "p.c"},
                 "never": {"type": "settle_time", "signal": "p.f", "target": 50, "band": 1}}, rec)
    assert m["settle"] == pytest.approx(4.0)  # first contact at 2 s, within band from 6 s
    assert m["losses"] == 1.0 and m["never"] is None


def test_falls_below_a_force_threshold_as_a_sensor_sees_them():
    """threshold: a contact loss read off a force (drops from above to at or below it); with
    a sensor view a one-sample dip is smoothed away while a sustained one still counts."""
    t = np.arange(0.0, 1.0, 0.001)
    force = np.full(t.size, 10.0)
    force[300] = 0.0                     # one 1 ms dip: a real 200 Hz sensor cannot see it
    force[600:640] = 0.0                 # 40 ms off the pipe: it can
    rec = make(time=t, **{"p.f": force})
    body = {"type": "falls", "signal": "p.f", "threshold": 1.0}
    m = compute({"true": body, "sensed": {**body, "sensor_rate_hz": 200.0},
                 "never_above": {**body, "threshold": 20.0}}, rec)
    assert m["true"] == 2.0 and m["sensed"] == 1.0 and m["never_above"] == 0.0


def test_threshold_is_checked():
    from cosim.metrics import check_metric

    models = {"p": type("M", (), {"variables": {"f": None}})()}
    bad = check_metric({"type": "falls", "signal": "p.f", "threshold": "high"}, models)
    assert any("threshold 'high' must be a number" in p for p in bad)
    assert any("falls only" in p
               for p in check_metric({"type": "max", "signal": "p.f", "threshold": 1}, models))
    assert check_metric({"type": "falls", "signal": "p.f", "threshold": 1.0}, models) == []


def test_vector_rmse_and_sampled_statistics():
    t = np.arange(4) * 1.0
    rec = make(time=t, **{"a.x": [0, 0, 0, 0], "a.y": [3, 3, 3, 3], "b.x": [4, 4, 4, 4],
                          "b.y": [0, 0, 0, 0], "g.v": [0, 1, 0, 1], "g.d": [5, 1.8, 7, 1.9]})
    m = compute({"r": {"type": "rmse_vector", "signals": ["a.x", "a.y"],
                       "references": ["b.x", "b.y"]},
                 "lo": {"type": "sampled", "signal": "g.d", "when": "g.v", "stat": "min"},
                 "n": {"type": "sampled", "signal": "g.d", "when": "g.v", "stat": "count"}}, rec)
    assert m["r"] == pytest.approx(5.0) and m["lo"] == pytest.approx(1.8) and m["n"] == 2.0


def test_windows_and_per_axis_metrics_are_lists():
    t = np.arange(6) * 1.0
    rec = make(time=t, **{"a.x": [0, 0, 2, 2, 4, 4], "a.y": [1, 1, 1, 1, 1, 1],
                          "r.x": [0, 0, 0, 0, 0, 0], "r.y": [0, 0, 0, 0, 0, 0]})
    m = compute({"seg": {"type": "mean", "signal": "a.x", "windows": [[0, 1], [2, 3], [4, 5]]},
                 "axes": {"type": "rmse_axes", "signals": ["a.x", "a.y"],
                          "references": ["r.x", "r.y"], "scale": 10.0}}, rec)
    assert m["seg"] == [0.0, 2.0, 4.0]
    assert m["axes"] == pytest.approx([10 * np.sqrt(np.mean(np.array([0, 0, 4, 4, 16, 16]))),
                                       10.0])


def test_sensor_option_filters_and_samples_like_a_sensor():
    """sensor_rate_hz: the metric sees a 200 Hz sensor behind a 50 Hz anti-aliasing low-pass:
    a 1 ms spike is mostly gone, a slow signal passes, values change only every 5 ms."""
    t = np.arange(0, 2.0, 0.001)
    spike = np.where(np.abs(t - 1.0) < 0.0005, 10.0, 0.0)  # one sample of 10 N
    slow = 5.0 + np.sin(2 * np.pi * 1.0 * t)                # 1 Hz, far below the cutoff
    rec = make(time=t, **{"p.spike": spike, "p.slow": slow})
    sensor = {"sensor_rate_hz": 200.0}
    m = compute({"spike_true": {"type": "max_abs", "signal": "p.spike"},
                 "spike_sensed": {"type": "max_abs", "signal": "p.spike", **sensor},
                 "slow_sensed": {"type": "max", "signal": "p.slow", "from": 0.5, **sensor},
                 "first": {"type": "final", "signal": "p.slow", "to": 0.0, **sensor}}, rec)
    assert m["spike_true"] == pytest.approx(10.0)
    assert 0.0 < m["spike_sensed"] < 2.0  # 10 N x 1 ms through a 50 Hz filter
    assert m["slow_sensed"] == pytest.approx(6.0, abs=0.02)
    assert m["first"] == pytest.approx(5.0)  # starts at rest at the first value
    from cosim.metrics import butterworth_lowpass, sensed

    # the anti-aliasing filter: Butterworth of order 2, |H| = 1 / sqrt(1 + (f / fc)^4)
    tf = np.arange(0, 1.0, 1e-4)
    for f, gain in ((10.0, 1 / np.sqrt(1 + 0.2**4)), (50.0, 1 / np.sqrt(2)),
                    (250.0, 1 / np.sqrt(1 + 5.0**4))):
        y = butterworth_lowpass(np.sin(2 * np.pi * f * tf), 1e-4, 50.0)
        assert np.max(np.abs(y[tf > 0.5])) == pytest.approx(gain, rel=0.02), f

    held = sensed(t, slow, 200.0, 50.0)
    changes = t[1:][np.diff(held) != 0]
    assert np.allclose(np.diff(changes), 0.005)  # a new sample every 5 ms, held between


def test_sensor_metrics_need_a_recording_that_resolves_the_sensor():
    t = np.arange(0, 1.0, 0.005)
    rec = make(time=t, **{"p.f": np.ones_like(t)})
    m = compute({"coarse": {"type": "max", "signal": "p.f", "sensor_rate_hz": 500.0},
                 "seg": {"type": "max", "signal": "p.f", "sensor_rate_hz": 500.0,
                         "windows": [[0, 0.5], [0.5, 1.0]]},
                 "ok": {"type": "max", "signal": "p.f", "sensor_rate_hz": 100.0}}, rec)
    assert m["coarse"] is None and m["seg"] == [None, None]
    assert m["ok"] == pytest.approx(1.0)


def test_bad_sensor_options_are_named():
    from cosim.metrics import check_metric

    def problems(**extra):
        return check_metric({"type": "max", "signal": "p.f", **extra}, {})

    assert any("sensor_rate_hz -5 must be a positive number" in p
               for p in problems(sensor_rate_hz=-5))
    assert any("below half the sensor rate (100 Hz)" in p
               for p in problems(sensor_rate_hz=200, sensor_cutoff_hz=150))
    assert any("sensor_cutoff_hz needs sensor_rate_hz" in p for p in problems(sensor_cutoff_hz=50))
    assert not any("sensor" in p for p in problems(sensor_rate_hz=200, sensor_cutoff_hz=50))
