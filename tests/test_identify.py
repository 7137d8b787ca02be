"""Plant identification (cosim/identify/): the plant's arm_mass_scale and its modelDescription
start values, the copy tool, the open-loop replay (bit for bit), the fit of hidden parameters
from a short excitation log, the report, and the identification file's errors."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from cosim.cli import main
from cosim.errors import UsageError
from cosim.identify.logs import read_log
from cosim.identify.problem import Problem
from cosim.identify.replay import FmuModel, Replay
from cosim.identify.spec import load_spec
from cosim.identify.start_values import write_with_start_values
from cosim.studies.errors import InputError

ROOT = Path(__file__).resolve().parents[1]
EXCITATION = ROOT / "scenarios" / "identification" / "excitation.yaml"
#: the hidden plant of the short test (the full campaign: bench/bench_identify.py)
TRUTH = {"mass": 1.2, "motor_friction": 2.0, "command_delay": 0.003}
INPUTS = """inputs:
  q_ref: exc.q_ref
  qd_ref: exc.qd_ref
  v_current_B: flow.v_current_B
  v_turbulence_B: flow.v_turbulence_B
  turbulence_std: flow.turbulence_std
  turbulence_correlation_time: flow.turbulence_correlation_time
  turbulence_length_scale: flow.turbulence_length_scale
"""


def _scaled(fmu: Path, factors: dict[str, float]) -> dict[str, float]:
    from fmpy import read_model_description

    out = {}
    for v in read_model_description(str(fmu)).modelVariables:
        f = factors.get(v.name.split("[")[0])
        if f is not None:
            out[v.name] = float(v.start) * f
    return out


def _hidden_sets(fmu: Path) -> list[str]:
    values = _scaled(fmu, {"arm_mass_scale": TRUTH["mass"],
                           "motor_friction_coulomb": TRUTH["motor_friction"],
                           "motor_friction_viscous": TRUTH["motor_friction"]})
    values["command_delay"] = TRUTH["command_delay"]
    return [f"--set=plant.{k}={v!r}" for k, v in values.items()]


@pytest.fixture(scope="module")
def logs(built_fmus, tmp_path_factory) -> dict[str, Path]:
    """3 s of the excitation (its fast part: f_base 1 Hz) on the nominal and on the hidden
    plant, as cosim run writes them."""
    out = tmp_path_factory.mktemp("identify")
    plant = built_fmus["plant"]
    common = ["run", str(EXCITATION), "--variant", "fit", "--set=scenario.stop_time=3.0",
              "--set=exc.f_base=1.0", "--set=exc.duration=2.8", "--set=exc.T_ramp=0.3",
              "--set=exc.t_start=0.1"]
    assert main(common + ["--out", str(out / "nominal")]) == 0
    assert main(common + ["--out", str(out / "hidden")] + _hidden_sets(plant)) == 0
    return {"nominal": out / "nominal" / "fit" / "recording.npz",
            "hidden": out / "hidden" / "fit" / "recording.npz", "dir": out}


def _spec(tmp: Path, log: Path, fit: str, extra: str = "") -> Path:
    path = tmp / "plant.identify.yaml"
    path.write_text(f"scenario: {EXCITATION}\ncomponent: plant\nvariant: fit\n{INPUTS}"
                    "measured:\n  q: plant.q\n  q_motor: plant.q_motor\n"
                    "  tau_motor: plant.tau_motor\n"
                    f"fit:\n{fit}logs: [{log}]\nskip: 0.1\n{extra}")
    return path


FIT = ("  mass: {scale: [arm_mass_scale], bounds: [0.5, 2.0]}\n"
       "  motor_friction: {scale: [motor_friction_coulomb, motor_friction_viscous], "
       "bounds: [0.2, 5.0]}\n"
       "  command_delay: {variable: command_delay, bounds: [0.002, 0.004], grid: 0.001}\n")


def test_arm_mass_scale_changes_the_hold_torque(built_fmus, tmp_path):
    """1.2 x every link's mass: the drives' torque that holds the home pose in air grows by
    the links' share of the load (the probe is not scaled)."""
    from fmpy import simulate_fmu

    plant = str(built_fmus["plant"])
    base = {"water_density": 0.0, "pipe_enabled": 0, "physics_dt": 0.001, "n_substeps": 1,
            "preset": 1}
    hold = {}
    for scale in (1.0, 1.2):
        start = dict(base, **{f"arm_mass_scale[{i}]": scale for i in range(1, 7)})
        # the realistic plant's drives start holding the arm at q0 (fmus/plant/README.md)
        r = simulate_fmu(plant, stop_time=0.001, output_interval=0.001, start_values=start,
                         output=["tau_motor[2]"], fmi_call_logger=None)
        hold[scale] = r["tau_motor[2]"][0]
    assert abs(hold[1.2]) > abs(hold[1.0]) * 1.05
    assert abs(hold[1.2]) < abs(hold[1.0]) * 1.2


def test_a_copy_with_other_start_values_is_valid_and_behaves_as_it_says(built_fmus, tmp_path):
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    from fmpy.validation import validate_fmu

    copy = write_with_start_values(built_fmus["plant"], tmp_path / "hidden.fmu",
                                   {"arm_mass_scale[2]": 1.3, "command_delay": 0.004,
                                    "preset": 1, "realism_friction": False})
    assert validate_fmu(str(copy)) == []
    md = read_model_description(str(copy))
    assert md.guid == read_model_description(str(built_fmus["plant"])).guid
    v = {x.name: x.valueReference for x in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(copy), unzipdir=str(tmp_path / "x")),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName="copy")
    fmu.instantiate()
    try:
        assert fmu.getReal([v["arm_mass_scale[2]"], v["command_delay"],
                            v["arm_mass_scale[1]"]]) == [1.3, 0.004, 1.0]
        assert fmu.getInteger([v["preset"]]) == [1]
        assert fmu.getBoolean([v["realism_friction"]]) == [False]
    finally:
        fmu.freeInstance()
    with pytest.raises(UsageError, match="outside its min"):
        write_with_start_values(built_fmus["plant"], tmp_path / "bad.fmu",
                                {"arm_mass_scale[1]": 0.01})
    with pytest.raises(UsageError, match="not a parameter"):
        write_with_start_values(built_fmus["plant"], tmp_path / "bad.fmu", {"q[1]": 0.0})


def test_replay_reproduces_a_recording_bit_for_bit(logs):
    from cosim.scenario import load_scenario, resolve

    sc = load_scenario(EXCITATION, variant="fit")
    values = dict(resolve(sc).values["plant"])
    model = FmuModel.open(str(sc.components["plant"].fmu_path))
    try:
        log = read_log(logs["nominal"])
        outputs = model.scalars("q") + model.scalars("tau_motor")
        rp = Replay(model, log, load_spec(_spec(logs["dir"], logs["nominal"], FIT)).inputs,
                    outputs, 0.001, {})
        y = rp.run(values)
    finally:
        model.close()
    measured = np.hstack([log.column("plant.q", 6, ""), log.column("plant.tau_motor", 6, "")])
    assert np.array_equal(y, measured)
    assert np.ptp(measured[:, 1]) > 0.05  # the arm moved


def test_identify_recovers_the_hidden_parameters(logs, tmp_path):
    spec = _spec(tmp_path, logs["hidden"], FIT, f"validate: [{logs['nominal']}]\n")
    out = tmp_path / "out"
    assert main(["identify", str(spec), "--out", str(out), "--workers", "1"]) == 0
    res = json.loads((out / "identified.json").read_text())
    p = res["parameters"]
    for label, truth in TRUTH.items():
        assert p[label]["value"] == pytest.approx(truth, rel=0.05), label
        assert p[label]["low95"] <= p[label]["value"] <= p[label]["high95"]
    assert p["command_delay"]["value"] == pytest.approx(0.003, abs=1e-12)
    assert res["cost"] < 1e-3 * res["cost_start"]
    corr = np.array([row[:2] for row in res["correlation"]["matrix"][:2]], dtype=float)
    assert np.allclose(corr, corr.T) and np.allclose(np.diag(corr), 1.0)
    assert len(res["values"]) == 6 + 12 + 1
    assert res["sets"][0].startswith("plant.arm_mass_scale[1]=")
    # the identified plant predicts the fitted log far better than the nominal one does
    fit_check = res["checks"][0]
    assert fit_check["identified"]["tau_motor"]["worst"] < \
        0.2 * fit_check["nominal"]["tau_motor"]["worst"]
    report = (out / "report.md").read_text()
    assert "| mass |" in report and "held out" in report
    assert (out / "parameters.png").stat().st_size > 1000
    # every continuous parameter's cost was sliced, and its interval holds the slice's region
    for label in ("mass", "motor_friction"):  # the delay is a grid: profiled, not sliced
        sl = res["slices"][label]
        assert len(sl["rise"]) == len(sl["sd"]) == 6 and sl["threshold"] > 0
        assert p[label]["high95"] - p[label]["low95"] >= 2 * 1.95 * p[label]["std"]


def test_a_cost_slice_reaches_as_far_as_the_data_do_not_exclude():
    from cosim.identify.fit import _slice_end

    steps = np.array([2.0, 4.0, 8.0])
    # rises through the threshold between 2 and 4: linearly to where it crosses
    assert _slice_end(steps, np.array([1.0, 5.0, 9.0]), 3.0) == pytest.approx(3.0)
    # a rough cost above the threshold at 2, back within it at 4: the region reaches past 4
    assert _slice_end(steps, np.array([4.0, 2.0, 10.0]), 3.0) == pytest.approx(4.5)
    # never above it: as far as the slice went
    assert _slice_end(steps, np.array([0.5, 1.0, 2.0]), 3.0) == 8.0
    # above it at once: between 0 and the first point
    assert _slice_end(steps, np.array([6.0, 7.0, 8.0]), 3.0) == pytest.approx(1.0)


def test_noise_default_and_parameter_bounds_from_the_model_description(logs, tmp_path):
    spec = _spec(tmp_path, logs["hidden"], "  mass: {scale: [arm_mass_scale]}\n"
                 "  delay: {variable: command_delay, bounds: [0.0, 0.005], grid: 0.001}\n")
    problem = Problem(load_spec(spec))
    try:
        mass = problem.params[0]
        # arm_mass_scale has min 0.1 and max 10 at a nominal of 1
        assert (mass.low, mass.high) == (0.1, 10.0)
        q_noise = problem.signals[0].noise
        # the output encoders' quantum is 2 pi / 2^19 = 1.2e-5 rad: its noise std is q / sqrt 12
        assert np.all((q_noise > 1e-6) & (q_noise < 1e-5))
        assert list(problem.grid_values(1)) == pytest.approx([0, 0.001, 0.002, 0.003, 0.004,
                                                               0.005])
    finally:
        problem.close()


@pytest.mark.parametrize("fit, expected", [
    ("  mass: {scale: [arm_mass_scale], bounds: [2.0, 1.0]}\n",
     r":\d+:\d+: bounds must be \[LOW, HIGH\]"),
    ("  mass: {scale: [no_such_variable], bounds: [0.5, 2.0]}\n",
     r":\d+:\d+: the FMU has no variable 'no_such_variable'"),
    ("  delay: {variable: command_delay}\n",
     r":\d+:\d+: fit delay: command_delay has no min and max in the modelDescription"),
    ("  mass: {scale: [arm_mass_scale], bounds: [0.5, 2.0], step: 1}\n",
     r":\d+:\d+: unknown key 'step' in fit 'mass'"),
])
def test_a_bad_identification_file_is_one_line_that_says_where(logs, tmp_path, capsys, fit,
                                                                expected):
    spec = _spec(tmp_path, logs["hidden"], fit)
    assert main(["identify", str(spec), "--workers", "1", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert err[0].startswith(f"error: {spec}:")
    import re
    assert re.search(expected, err[0]), err[0]


def test_a_missing_log_column_names_the_log(logs, tmp_path):
    spec = _spec(tmp_path, logs["hidden"], FIT)
    spec.write_text(spec.read_text().replace("q_motor: plant.q_motor", "q_motor: plant.q_mot"))
    with pytest.raises(InputError, match=r"has no column 'plant.q_mot\[1\]'"):
        Problem(load_spec(spec))


def test_a_tuning_takes_the_identified_plant(tmp_path):
    """plant_parameters: identified.json puts the identified plant's sets before the file's."""
    from cosim.studies.spec import load_tune

    tune = (ROOT / "scenarios" / "identification" / "point_gains_identified.tune.yaml")
    text = tune.read_text().replace("../paper/point_inspection.yaml",
                                    str(ROOT / "scenarios" / "paper" / "point_inspection.yaml"))
    (tmp_path / "identified.json").write_text(json.dumps(
        {"sets": ["plant.arm_mass_scale[1]=1.2", "plant.command_delay=0.003"]}))
    body = text.replace("../../results/identification/identified/identified.json",
                        "identified.json")
    (tmp_path / "t.tune.yaml").write_text(body + "sets: [plant.seed=3]\n")
    spec = load_tune(tmp_path / "t.tune.yaml")
    assert spec.sets == ["plant.arm_mass_scale[1]=1.2", "plant.command_delay=0.003",
                         "plant.seed=3"]
    (tmp_path / "identified.json").write_text("{}")
    with pytest.raises(InputError, match=r"t\.tune\.yaml:\d+:\d+: plant_parameters: "
                                         r"identified\.json has no 'sets'"):
        load_tune(tmp_path / "t.tune.yaml")


def test_the_hil_excitation_is_the_excitation_with_the_hil_plant():
    """scenarios/identification/hil_excitation.yaml differs from excitation.yaml in its header
    and in the plant's FMU only, so that the bench's logs have the simulation's columns."""
    sim = EXCITATION.read_text()
    hil = (EXCITATION.parent / "hil_excitation.yaml").read_text()
    body = sim[sim.index("\nstop_time"):]
    assert hil[hil.index("\nstop_time"):] == body.replace("    fmu: plant\n",
                                                          "    fmu: hil_plant\n", 1)
    assert "fmu: hil_plant" in hil


def test_a_parameter_the_data_cannot_see_is_warned_about(logs, tmp_path):
    """The probe holder's stiffness does nothing in free space (pipe_enabled 0): J^T J is
    singular, and the report says so instead of giving it an interval that means something."""
    from cosim.identify.fit import fit

    spec = _spec(tmp_path, logs["hidden"],
                 "  mass: {scale: [arm_mass_scale], bounds: [0.5, 2.0]}\n"
                 "  holder: {scale: [probe_holder_stiffness], bounds: [0.5, 2.0]}\n")
    problem = Problem(load_spec(spec))
    try:
        res = fit(problem, log=lambda _: None)
    finally:
        problem.close()
    assert any("near-singular" in w for w in res.warnings), res.warnings
    assert any(w.startswith("holder: the residuals do not depend on it") for w in res.warnings)
    assert (res.low95[1], res.high95[1]) == (0.5, 2.0) and res.std[1] == np.inf
    assert np.isfinite(res.std[0]) and res.low95[0] < res.theta[0] < res.high95[0]


def test_a_robot_csv_with_its_own_column_names_replays_through_a_column_map(logs, tmp_path):
    """A logger's CSV (a time column, its own names, one joint per column): the identification
    file maps elements to columns; the nominal log replayed at the nominal values leaves no
    residual."""
    from cosim.identify.validation import nominal_theta

    log = read_log(logs["nominal"])
    names = {"exc.q_ref": "ref_pos_j", "exc.qd_ref": "ref_vel_j", "plant.q": "pos_j",
             "plant.tau_motor": "current_torque_j"}
    cols = {"time": log.time}
    for src, dst in names.items():
        for i in range(6):
            cols[f"{dst}{i + 1}"] = log.columns[f"{src}[{i + 1}]"]
    csv_path = tmp_path / "robot.csv"
    np.savetxt(csv_path, np.column_stack(list(cols.values())), delimiter=",",
               header=",".join(cols), comments="", fmt="%.17g")
    inputs = "".join(f"  q_ref[{i}]: ref_pos_j{i}\n  qd_ref[{i}]: ref_vel_j{i}\n"
                     for i in range(1, 7))
    measured = "".join(f"  q[{i}]: {{column: pos_j{i}, noise: 3.5e-6}}\n"
                       f"  tau_motor[{i}]: {{column: current_torque_j{i}, noise: 0.05}}\n"
                       for i in range(1, 7))
    spec = tmp_path / "robot.identify.yaml"
    spec.write_text(f"scenario: {EXCITATION}\ncomponent: plant\nvariant: fit\n"
                    f"inputs:\n{inputs}  v_current_B: 0.0\n  v_turbulence_B: 0.0\n"
                    "  turbulence_std: 0.0\n  turbulence_correlation_time: 1.0\n"
                    f"  turbulence_length_scale: 0.0\nmeasured:\n{measured}"
                    "fit:\n  mass: {scale: [arm_mass_scale], bounds: [0.5, 2.0]}\n"
                    f"logs: [{csv_path}]\n")
    problem = Problem(load_spec(spec))
    try:
        r = problem.residuals(nominal_theta(problem))
    finally:
        problem.close()
    assert r.size == (log.time.size) * 12 and not np.any(r)
