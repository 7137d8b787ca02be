"""Loop analysis (cosim/apps/analysis/): it reads the scenario's numbers, and it predicts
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

from cosim.apps import analysis as an
from cosim.apps.analysis import blocks, loops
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
    p3 = _params(["plant.pipe_material=3", "plant.ft_cutoff=50.0", "adm.Kv=7.0",
                  "plant.pipe_wall_thickness=0.0"])
    p4 = _params(["plant.pipe_material=4", "plant.pipe_wall_thickness=0.0"])
    ideal = _params(["plant.preset=ideal", "plant.pipe_material=4"])
    from fmus.plant import contact_model as cm
    from fmus.plant import model as pm
    from fmus.plant import realism_values as rl

    mats = pm.pipe_materials()
    # the realistic contact: wall (thin shell), Hertz tip and probe holder in series
    for p, k in ((p3, 3), (p4, 4)):
        loss = pm._numeric(pm.load_model(), f"pipe_physics:{k}")[2]
        want = cm.realistic_contact(mats[k].youngs_modulus, mats[k].poisson, mats[k].thickness,
                                    loss, rl.PROBE_HOLDER_STIFFNESS,
                                    rl.PROBE_HOLDER_LOSS_FACTOR, pm.M_REF)[0]
        assert p["k_contact"] == pytest.approx(want, rel=1e-9)
        assert p["k_contact"] == pytest.approx(cm.series(p["k_wall"], p["k_hertz"],
                                                         p["k_holder"]), rel=1e-9)
    assert ideal["k_contact"] == mats[4].stiffness and not ideal["elastic"]
    assert ideal["torque_delay_s"] == 0.0 and ideal["joint_sample_delay_s"] == 0.0
    # the realistic drive and sensing terms, as the plant's defaults give them: the catalogue
    # gear's slope at the torque that holds the arm on the pipe (the shoulder past T1: K2)
    import numpy as np

    q = an.contact_pose(-0.3 + pm.PIPE_RADIUS)[2]
    hold = np.abs(pm.static_hold_torque(q, (0.0, 0.0, 0.0)))
    slope = [rl.GEAR_K1[j] if hold[j] <= rl.GEAR_T1[j] else rl.GEAR_K2[j] if hold[j] <= rl.GEAR_T2[j]
             else rl.GEAR_K3[j] for j in range(6)]
    assert p3["elastic"] and p3["joint_stiffness"] == pytest.approx(slope)
    assert p3["joint_stiffness"][1] == rl.GEAR_K2[1]
    assert p3["drive"]["kv"] == pytest.approx(list(rl.DRIVE_VELOCITY_GAIN))
    assert p3["drive"]["ki"] == pytest.approx([k / t for k, t in zip(
        rl.DRIVE_VELOCITY_GAIN, rl.DRIVE_VELOCITY_INTEGRAL_TIME)])
    legacy = _params(["plant.preset=torque_source"])
    assert legacy["drive"] is None
    assert legacy["joint_stiffness"] == pytest.approx(list(rl.JOINT_STIFFNESS))
    assert p3["torque_delay_s"] == rl.COMMAND_DELAY and p3["ft_order"] == 2
    assert p3["joint_sample_delay_s"] == rl.JOINT_SAMPLE_PERIOD
    assert 0.0 < p3["k_drive"] < p3["k_contact"]  # the drives' springs are the softer part
    assert p3["ft_cutoff_hz"] == 50.0 and p4["ft_cutoff_hz"] == 200.0
    assert p3["Kv"] == 7.0 and p3["Md"] == 13400.0 and p3["pos_mode"] == 3
    assert abs(sum(p3["weights"]) - 1.0) < 1e-9  # the joints' shares of the tip's z motion
    assert 3.0 < p3["m_tip"] < 10.0


def test_pd_inner_loop_poles_are_the_sampled_double_pole(built_fmus):
    """CTC-USDE PD (Kp 64, Kd 16, no mass error): a continuous double pole at -8 rad/s."""
    import numpy as np
    import control as ct

    p = _params(["plant.preset=ideal", "pos.control_law=ctc_usde", "pos.mass_error_pct=0.0"])
    jl = an.joint_loop(p, 1)
    poles = ct.poles(ct.feedback(jl.loop, 1.0))
    rates = np.sort(-np.log(np.abs(poles)) / p["T_s"])
    # the semi-implicit step splits the double pole slightly; their mean decay rate stays Kd/2
    assert jl.stable and abs(rates.mean() - 8.0) < 0.2 and np.all(np.abs(rates - 8.0) < 1.0)
    assert 60 < jl.pm_deg < 90


@pytest.mark.slow
def test_predicted_and_simulated_kd_limits_agree(built_fmus, tmp_path):
    """On the ideal plant (no dry friction, the loop model is then the plant's)."""
    from cosim.studies.sweep import sweep

    base = ["plant.preset=ideal", "pos.control_law=ctc_usde", "pos.Kp_joint=64.0"]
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


@pytest.mark.slow
def test_realistic_kd_limit_is_predicted_on_the_safe_side(built_fmus, tmp_path):
    """On the realistic plant the linear model (drive springs, delays, joint sampling, torque
    loop; no dry friction) predicts the Kv_joint limit from the slowest joint's two-mass
    mode. The simulated arm is stable a little above it: dry friction (Stribeck breakaway)
    holds an oscillation that is still small, so a linear prediction errs on the safe side.
    Measured: predicted 43 (joint 1), simulated boundary between 64 and 68. (The plant of
    then: preset torque_source.)"""
    from cosim.studies.sweep import sweep

    base = ["plant.preset=torque_source", "pos.control_law=ctc_usde", "pos.Kp_joint=64.0",
            "pos.k=0.1"]
    p = _params(base)

    def limit(j):
        lo, hi = 1.0, 1e4
        for _ in range(40):
            mid = (lo * hi) ** 0.5
            lo, hi = (mid, hi) if an.joint_loop(dict(p, Kv_joint=[mid] * 6), j).stable \
                else (lo, mid)
        return hi

    predicted = min(limit(j) for j in range(6))
    assert 30.0 < predicted < 60.0, predicted
    kds = [0.9 * predicted, 2.0 * predicted]
    res = sweep(POINT, [{"pos.Kv_joint": float(k)} for k in kds], tmp_path, "proposed_flow0.0",
                base, workers=2, progress=False, keep_recordings=False, plot=False,
                stop="time < 1.0 and (" + " or ".join(f"abs(pos.e[{j}]) > 0.01"
                                                    for j in range(1, 7)) + ")")
    assert [r.status for _, _, r in res.rows] == ["ok", "stopped"], (kds, res.rows)


@pytest.mark.slow
def test_cli_analyze_prints_margins_and_writes_plots(built_fmus, tmp_path, capsys):
    assert main(["analyze", str(POINT), "--variant", "proposed_flow0.0", "--out",
                 str(tmp_path), "--set", "plant.preset=ideal"]) == 0
    out = capsys.readouterr().out
    assert "force loop" in out and "phase margin" in out and "pre-check" in out
    doc = json.loads((tmp_path / "analysis.json").read_text())
    assert doc["force_loop"]["stable"] is True and len(doc["joints"]) == 6
    assert (tmp_path / "bode.png").stat().st_size > 10_000
    assert (tmp_path / "step.png").stat().st_size > 10_000
    # the paper's SI admittance (Md = 10 kg) is unstable against this pipe, as the docs say,
    # on both plants
    for preset in ("ideal", "realistic"):
        assert main(["analyze", str(POINT), "--variant", "paper_gains_proposed_flow0.0",
                     "--set", f"plant.preset={preset}"]) == 0
        assert "REJECT" in capsys.readouterr().out


# ---- the servo on the motor-side encoders (collocated) ---------------------------------------
COLLOCATED = ROOT / "scenarios/paper/collocated/point_inspection.yaml"
#: the plant and gains these findings were made with (docs/paper/contact.md, "Collocated servo":
#: the torque-source drives, the per-millimetre admittance and T1 = 40 / 3 N.m, printed law)
THEN = ["plant.preset=torque_source", "pos.control_law=ctc_usde_st", "pos.k=0.1",
        "pos.T1=[40.0, 40.0, 40.0, 3.0, 3.0, 3.0]", "pos.T2=[48.0, 48.0, 48.0, 6.0, 6.0, 6.0]",
        "adm.Md=[10000.0, 10000.0, 10000.0, 1.0, 1.0, 1.0]",
        "adm.Bd=[400000.0, 400000.0, 400000.0, 40.0, 40.0, 40.0]", "adm.Kp=120.0",
        "adm.Kv=10.0", "adm.beta=40000.0"]


def test_servo_sensing_follows_the_scenario_s_wiring(built_fmus, tmp_path):
    link = an.scenario_parameters(resolve(load_scenario(POINT, "proposed_flow0.0")))
    motor = an.scenario_parameters(resolve(load_scenario(COLLOCATED, "proposed_flow0.0")))
    assert link["servo_sensing"] == "link" and motor["servo_sensing"] == "motor"
    # q from the rotors and qd from the links: no one loop model; one line says so
    mixed = tmp_path / "mixed.yaml"
    mixed.write_text(COLLOCATED.read_text()
                     .replace("plant.qd_motor -> pos.qd", "plant.qd -> pos.qd")
                     .replace("../calibration/", str(ROOT / "scenarios/paper/calibration") + "/"))
    with pytest.raises(an.AnalysisError, match="q_motor, qd_motor"):
        an.scenario_parameters(resolve(load_scenario(mixed, "proposed_flow0.0")))


def test_collocated_joint_answers_with_the_rotor_above_the_antiresonance(built_fmus):
    """Joint 2 under computed torque (torque M_jj a on the rotor), against the rigid joint: the
    rotor's encoder sees the whole joint at low frequency and, above the link's antiresonance
    sqrt(K / J_link) (13 Hz), the rotor alone (gain M_jj / J_m = 7.2); the link's encoder sees
    the spring's low-pass. Expected from the continuous two-mass transfer functions."""
    import math

    import control as ct

    motor = an.scenario_parameters(resolve(load_scenario(COLLOCATED, "proposed_flow0.0",
                                                         sets=THEN)))
    link = an.scenario_parameters(resolve(load_scenario(POINT, "proposed_flow0.0", sets=THEN)))
    rigid = dict(link, elastic=False)
    j = 1
    jm, jl, k, d, m, dl = (motor[n][j] for n in ("motor_inertia", "link_inertias",
                                                  "joint_stiffness", "transmission_damping",
                                                  "inertias", "link_damping"))
    assert m / jm > 5.0

    def response(p, w):
        return ct.frequency_response(blocks.joint_plant(p, j)[0, 0], [w]).frdata[0, 0, 0]

    for f_hz, rel in ((1.0, 1e-3), (100.0, 0.08)):
        w = 2 * math.pi * f_hz
        s = 1j * w
        den = (jm * s**2 + d * s + k) * (jl * s**2 + (d + dl) * s + k) - (d * s + k) ** 2
        rotor, tip = m * (jl * s**2 + (d + dl) * s + k) / den, m * (d * s + k) / den
        ratio_motor = abs(response(motor, w) / response(rigid, w))
        ratio_link = abs(response(link, w) / response(rigid, w))
        assert ratio_motor == pytest.approx(abs(rotor * s**2), rel=rel)
        assert ratio_link == pytest.approx(abs(tip * s**2), rel=rel)
    assert ratio_motor > 0.7 * m / jm and ratio_link < 0.25  # at 100 Hz


def test_collocated_chatter_is_faster_in_prediction_and_in_simulation(built_fmus):
    """The scenario's super-twisting gains (T1 = 40 N.m on the proximal joints) chatter on either
    servo: predicted, the describing-function limit cycle of joint 2 (the tip's z motion) at
    its amplitude; simulated, the dominant frequency of pos.tau[2] while the arm waits in free
    space (2-4.8 s). Closed on the rotors (a 7x lighter inertia than the controller's model)
    the cycle is faster than on the links; measured 49 / 30 Hz predicted, 62 / 23 Hz simulated:
    the analysis places it within a factor 1.4."""
    import math

    import control as ct
    import numpy as np

    from cosim.master import Master

    found = {}
    for side, path in (("motor", COLLOCATED), ("link", POINT)):
        sc = load_scenario(path, "proposed_flow0.0", sets=THEN)
        p = an.scenario_parameters(resolve(sc))
        a_star = loops._smallest_stable_amplitude(p, 1)
        jl = an.joint_loop(p, 1, 0.98 * a_star)
        z = max(ct.poles(ct.feedback(jl.loop, 1.0)), key=abs)
        predicted = abs(np.angle(z)) / (2 * math.pi * p["T_s"])
        sc.stop_time = 4.8
        sc.record_interval = None
        sc.record_variables = [("pos.tau", None)]
        rec, stats = Master(resolve(sc)).run()
        assert stats.error is None
        t, tau = rec.time, rec["pos.tau[2]"]
        x = tau[t >= 2.0] - tau[t >= 2.0].mean()
        freq = np.fft.rfftfreq(len(x), 0.001)
        simulated = freq[np.argmax(np.abs(np.fft.rfft(x * np.hanning(len(x)))) * (freq > 5.0))]
        found[side] = (predicted, simulated)
        assert 1 / 1.4 < predicted / simulated < 1.4, (side, predicted, simulated)
    assert found["motor"][0] > 1.3 * found["link"][0]
    assert found["motor"][1] > 1.3 * found["link"][1]


#: the gains the chatter below was measured with (the point scenario's: point_gains.tune.yaml,
#: trial 127), pinned: T1 = 50.7 N.m on the arm drives the torque-source plant's modes, where
#: gains with a lower T1 (point_gains_robust's trial 133, T1 = 12.6 N.m) hardly do (2.0 N.m of
#: pos.tau[2] against 1.9 N.m on the servo drives), so the comparison of the drives keeps these
TRIAL_127_GAINS = ["adm.Md=[10000.0, 10000.0, 9540.0, 1.0, 1.0, 1.0]",
                "adm.Bd=[400000.0, 400000.0, 281000.0, 40.0, 40.0, 40.0]",
                "adm.Kp=60.9", "adm.Kv=12.3", "adm.beta=37300.0", "pos.k=1.17",
                "pos.T1=[50.7, 50.7, 50.7, 0.773, 0.773, 0.773]",
                "pos.T2=[44.4, 44.4, 44.4, 1.49, 1.49, 1.49]"]


def test_the_servo_drives_shrink_the_chatter_in_prediction_and_in_simulation(built_fmus):
    """The printed super-twisting with TRIAL_127_GAINS (the shipped ones), on the realistic plant's servo drives
    (velocity loops on the rotors) and on the torque-source drives of before: the describing-
    function analysis puts the smallest stable amplitude of S of joint 2 (the tip's z) several
    times lower with the drives (and finds none at all for the catalogue gears in torque mode,
    whose modes nothing damps); simulated, the arm's free-space vibration before the touch
    (joint 2's command pos.tau, 2-4.8 s) is several times smaller too."""
    import numpy as np

    from cosim.master import Master

    found = {}
    for name, sets in (("servo", TRIAL_127_GAINS),
                       ("torque_source", TRIAL_127_GAINS + ["plant.preset=torque_source"])):
        sc = load_scenario(POINT, "proposed_explicit_flow0.0", sets=sets)
        p = an.scenario_parameters(resolve(sc))
        amplitude = loops._smallest_stable_amplitude(p, 1)
        sc.stop_time = 4.8
        sc.record_interval = None
        sc.record_variables = [("pos.tau", None)]
        rec, stats = Master(resolve(sc)).run()
        assert stats.error is None
        tau = rec["pos.tau[2]"][rec.time >= 2.0]
        found[name] = (amplitude, float(np.std(tau - np.polyval(np.polyfit(
            np.arange(len(tau)), tau, 1), np.arange(len(tau))))))
    assert found["servo"][0] < found["torque_source"][0] / 3.0, found
    assert found["servo"][1] < found["torque_source"][1] / 3.0, found
    cst = an.scenario_parameters(resolve(load_scenario(
        POINT, "proposed_explicit_flow0.0", sets=TRIAL_127_GAINS + ["plant.drive_mode=torque"])))
    assert loops._smallest_stable_amplitude(cst, 1) is None
