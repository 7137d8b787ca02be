"""Loop analysis (controllers/analysis.py): it reads the scenario's numbers, and it predicts
where simulation goes unstable.

The prediction test sweeps the inner loop's derivative gain (CTC-USDE, pos.control_law = ctc_usde, Kv_joint of
every joint) of the point inspection through its sampled-data stability limit, on 1 s runs in
free space: a run is unstable when a joint error exceeds 10 mrad (the stop condition). The
simulated boundary (between the last stable and the first unstable Kd) must lie within 10 %
of the predicted one.
"""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import pytest

from controllers import analysis as an
from cosim.cli import main
from cosim.scenario import load_scenario, resolve

ROOT = Path(__file__).resolve().parents[1]
POINT = ROOT / "scenarios/paper/point_inspection.yaml"
TOLERANCE = 0.10


@pytest.fixture(autouse=True)
def _quiet():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        yield


def _params(sets):
    return an.scenario_parameters(resolve(load_scenario(POINT, "proposed_flow0.0", sets=sets)))


def test_parameters_come_from_the_scenario(built_fmus):
    p3 = _params(["plant.pipe_material=3", "plant.ft_cutoff=50.0", "adm.Kv=7.0"])
    p4 = _params(["plant.pipe_material=4"])
    from fmus.plant import model as pm

    mats = pm.pipe_materials()
    assert p3["k_contact"] == mats[3].stiffness and p4["k_contact"] == mats[4].stiffness
    assert p3["ft_cutoff_hz"] == 50.0 and p4["ft_cutoff_hz"] == 200.0
    assert p3["Kv"] == 7.0 and p3["Md"] == 10000.0 and p3["pos_mode"] == 2
    assert abs(sum(p3["weights"]) - 1.0) < 1e-9  # the joints' shares of the tip's z motion
    assert 3.0 < p3["m_tip"] < 10.0


def test_pd_inner_loop_poles_are_the_sampled_double_pole(built_fmus):
    """CTC-USDE PD (Kp 64, Kd 16, no mass error): a continuous double pole at -8 rad/s."""
    import numpy as np
    import control as ct

    p = _params(["pos.control_law=ctc_usde", "pos.mass_error_pct=0.0"])
    jl = an.joint_loop(p, 1)
    poles = ct.poles(ct.feedback(jl.loop, 1.0))
    rates = np.sort(-np.log(np.abs(poles)) / p["T_s"])
    # the semi-implicit step splits the double pole slightly; their mean decay rate stays Kd/2
    assert jl.stable and abs(rates.mean() - 8.0) < 0.2 and np.all(np.abs(rates - 8.0) < 1.0)
    assert 60 < jl.pm_deg < 90


def test_predicted_and_simulated_kd_limits_agree(built_fmus, tmp_path):
    from cosim.studies.sweep import sweep

    base = ["pos.control_law=ctc_usde", "pos.Kp_joint=64.0"]
    p = _params(base)

    def stable(kd):
        q = dict(p, Kv_joint=[kd] * 6)
        return all(an.joint_loop(q, j).stable for j in range(6))

    lo, hi = 100.0, 10000.0
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if stable(mid) else (lo, mid)
    predicted = hi
    kds = [round(predicted * f) for f in (0.8, 0.9, 0.95, 1.05, 1.1, 1.2)]
    res = sweep(POINT, [{"pos.Kv_joint": float(k)} for k in kds], tmp_path, "proposed_flow0.0", base,
                workers=2, progress=False, keep_recordings=False, plot=False,
                # the first second: the arm holds still before the task moves it
                stop="time < 1.0 and (abs(pos.e[2]) > 0.01 or abs(pos.e[3]) > 0.01 or "
                     "abs(pos.e[5]) > 0.01)")
    unstable = [r.status == "stopped" for _, _, r in res.rows]
    assert all(r.status in ("ok", "stopped") for _, _, r in res.rows)
    assert unstable == sorted(unstable), f"not one boundary: {list(zip(kds, unstable))}"
    assert any(unstable) and not all(unstable), list(zip(kds, unstable))
    first = unstable.index(True)
    simulated = 0.5 * (kds[first - 1] + kds[first])
    assert abs(simulated - predicted) / predicted <= TOLERANCE, (predicted, simulated)


def test_cli_analyze_prints_margins_and_writes_plots(built_fmus, tmp_path, capsys):
    assert main(["analyze", str(POINT), "--variant", "proposed_flow0.0", "--out",
                 str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "force loop" in out and "phase margin" in out and "pre-check" in out
    doc = json.loads((tmp_path / "analysis.json").read_text())
    assert doc["force_loop"]["stable"] is True and len(doc["joints"]) == 6
    assert (tmp_path / "bode.png").stat().st_size > 10_000
    assert (tmp_path / "step.png").stat().st_size > 10_000
    # the paper's SI admittance (Md = 10 kg) is unstable against this pipe, as the docs say
    assert main(["analyze", str(POINT), "--variant", "proposed_flow0.0", "--set",
                 "adm.Md=[10,10,10,1,1,1]", "--set", "adm.Bd=[400,400,400,40,40,40]",
                 "--set", "adm.beta=40.0"]) == 0
    assert "REJECT" in capsys.readouterr().out
