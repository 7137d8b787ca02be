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
