"""The paper's free-space and gauge experiments run as scenario files (issue 5):
force estimation under flow (Sec. V-B), trajectory tracking (Sec. V-C, Table I) and wall
thickness (Table II). A few variants each, through ``cosim.runner.run_one``; the shapes asserted
are those the issue asks of the full runs (docs/paper/free_and_gauge.md)."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.runner import run_one
from fmus.paths import project_root

PAPER = project_root() / "scenarios" / "paper"
FMUS = ("task", "admittance", "ik", "position_controller", "ft_estimator", "plant", "flow", "gauge")

#: full co-simulations of the paper's scenarios: several seconds each on a shared machine
pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def run(built_fmus, tmp_path_factory):
    for name in FMUS:
        built_fmus[name]
    root = tmp_path_factory.mktemp("paper_free")

    def _run(scenario: str, variant: str):
        out = run_one(PAPER / f"{scenario}.yaml", variant, out_dir=root / scenario / variant)
        assert out.stats.error is None, out.stats.error
        return out

    return _run


def test_force_estimation_under_flow_removes_the_bias(run):
    still = run("force_estimation", "minus_z_flow0.0").metrics
    mz = run("force_estimation", "minus_z_flow1.0")
    px = run("force_estimation", "plus_x_flow1.0")
    # still water: the 0 m/s calibration leaves no bias
    assert abs(still["raw_bias_N"]) < 0.3 and abs(still["est_bias_N"]) < 0.3
    # Fig. 8: the 0 m/s parameters leave the probe's drag (1/2 rho Cd A v^2 + b v: 4.34 N along
    # z_S, 3.02 N along x_S at 1 m/s); the offset along x is the smaller one
    assert mz.metrics["raw_bias_N"] == pytest.approx(4.34, abs=0.4)
    assert px.metrics["raw_bias_N"] == pytest.approx(3.02, abs=0.4)
    # Fig. 9: the calibration repeated under the flow removes it to within +-1 N
    for o in (mz, px):
        m = o.metrics
        assert abs(m["est_bias_N"]) < 1.0
        assert (m["est_max_N"] - m["est_min_N"]) / 2 < 1.5  # what is left is the turbulence
        assert m["est_range_N"] < 2.0
    # the report's Figs. 8-9 need the raw wrench and both estimates
    rec = mz.recording
    for name in ("plant.ft_raw_S[3]", "est.F_ext_B[2]", "est0.F_ext_B[2]"):
        assert np.isfinite(rec[name]).all()
    # in this posture the flow (-y_B) is along -z_S: the raw f_z^S carries the drag
    t = rec.time
    late = t >= 3.0
    drop = np.mean(rec["plant.ft_raw_S[3]"][late]) - np.mean(rec["plant.ft_raw_S[3]"][t < 0.5])
    assert drop == pytest.approx(-4.34, abs=0.5)


def test_tracking_keeps_table_i_shape(run):
    m = {v: run("tracking", v).metrics
         for v in ("ctc_flow0.0", "ctc_flow1.0", "ctc_usde_flow1.0", "ctc_usde_st_flow1.0")}
    ctc, usde, st = (m[f"{c}_flow1.0"]["rmse_mm"] for c in ("ctc", "ctc_usde", "ctc_usde_st"))
    assert ctc > usde > st
    assert usde <= 0.5 * ctc  # USDE improves on CTC by at least 50 %
    assert m["ctc_flow1.0"]["rmse_mm"] > m["ctc_flow0.0"]["rmse_mm"]
    # the current along -y_B shows in e_y (Fig. 10)
    assert m["ctc_flow1.0"]["rmse_axis_mm"][1] > 2 * m["ctc_flow0.0"]["rmse_axis_mm"][1]
    for v in m.values():
        axes = np.sqrt(np.sum(np.square(v["rmse_axis_mm"])))
        assert axes == pytest.approx(v["rmse_mm"], rel=1e-9)


@pytest.mark.parametrize("variant", ["ss1.8_point", "pvc9.0_point"])
def test_point_thickness_within_a_tenth_of_a_millimetre(run, variant):
    m = run("thickness", variant).metrics
    assert m["n_valid"] == 10
    assert m["true_mm"] == {"ss1.8_point": 1.81, "pvc9.0_point": 9.12}[variant]
    assert abs(m["min_mm"] - m["true_mm"]) <= 0.1 and abs(m["max_mm"] - m["true_mm"]) <= 0.1
    assert m["min_mm"] <= m["mean_mm"] <= m["max_mm"]


def test_path_thickness_takes_a_reading_every_3_s(run):
    o = run("thickness", "ss2.8_path")
    m = o.metrics
    assert m["n_valid"] == 18
    assert abs(m["mean_mm"] - m["true_mm"]) <= 0.05
    assert max(abs(m["min_mm"] - m["true_mm"]), abs(m["max_mm"] - m["true_mm"])) <= 0.25
    rec = o.recording
    t = rec.time[(rec["gauge.new_reading"] > 0.5) & (rec.time >= 7.5125)]
    # every 3 s, later when the contact is not acceptable at the due time (then the grid shifts)
    gaps = np.diff(t)
    assert np.all(gaps >= 3.0 - 0.006) and np.median(gaps) == pytest.approx(3.0, abs=0.006)
    assert np.all(gaps < 3.5)
    # the readings are taken while the probe moves along the path (task phase 3)
    phase = rec["task.phase"][np.searchsorted(rec.time, t)]
    assert np.all(phase == 3)
