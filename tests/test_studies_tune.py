"""cosim tune: Optuna on Dask over the PID example (fast), resuming, validation on held-out
values, best gains usable as a parameters_file; and the loop pre-check rejecting unstable
admittance gains of the point inspection without simulating them."""

from __future__ import annotations

import json
import sqlite3
from pathlib import Path

import pytest

from cosim.cli import main

ROOT = Path(__file__).resolve().parents[1]

MSD_STUDY = f"""\
scenario: {ROOT}/scenarios/examples/msd_pid.yaml
parameters:
  ctrl.kp: {{low: 50, high: 2000, log: true}}
  ctrl.kd: {{low: 5, high: 200, log: true}}
cases:
  soft: [plant.k=5.0]
  stiff: [plant.k=100.0]
seeds: {{plant.c: [2.0]}}
validation_seeds: {{plant.c: [1.5, 2.5]}}
objective: tracking_rms_error_m * 100 + settle_time_2mm_s
aggregate: worst
constraints: [peak_position_m <= 0.105]
missing: {{settle_time_2mm_s: 5.0}}
pass: settle_time_2mm_s <= 1.5 and peak_position_m <= 0.105
trials: 6
seed: 3
"""


def _trials(folder: Path) -> list[tuple]:
    with sqlite3.connect(folder / "optuna.sqlite") as c:
        return c.execute("SELECT number, state FROM trials ORDER BY number").fetchall()


@pytest.mark.slow
def test_tune_resumes_validates_and_writes_usable_gains(built_fmus, tmp_path, capsys):
    built_fmus["msd_plant"], built_fmus["pid"]
    study = tmp_path / "msd.tune.yaml"
    study.write_text(MSD_STUDY)
    out = tmp_path / "out"
    assert main(["tune", str(study), "--out", str(out), "--workers", "2", "--trials", "3",
                 "--no-progress", "--no-validation"]) == 0
    assert len(_trials(out)) == 3
    with sqlite3.connect(out / "runs.sqlite") as c:
        rows_before = c.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
    assert rows_before == 6  # 3 trials x 2 cases x 1 seed
    capsys.readouterr()
    assert main(["tune", str(study), "--out", str(out), "--workers", "2", "--no-progress"]) == 0
    printed = capsys.readouterr().out
    assert len(_trials(out)) == 6  # the file's 6 in all: 3 more, not 6 more
    assert "validation (best)" in printed and "validation (baseline)" in printed
    best = json.loads((out / "best.json").read_text())
    assert set(best["validation"]) == {"best", "baseline"}
    assert best["feasible"] and best["validation"]["best"]["score"] is not None
    md = (out / "tune.md").read_text()
    for part in ("## Best gains", "## Validation on held-out seeds", "tune_history.png",
                 "tune_importances.png", "tune_pareto.png", "tune_heatmap.png"):
        assert part in md
    assert (out / "tune_history.png").exists()
    # the best gains as a parameters file reproduce the tuned runs' metrics
    gains = out / "best_parameters" / "ctrl.yaml"
    text = (ROOT / "scenarios/examples/msd_pid.yaml").read_text().replace(
        "    parameters: {kp: 400.0, ki: 200.0, kd: 40.0, r: 0.0}",
        f"    parameters_file: {gains}\n    parameters: {{ki: 200.0, r: 0.0}}")
    scen = tmp_path / "tuned.yaml"
    scen.write_text(text)
    assert main(["run", str(scen), "--variant", "soft", "--set", "plant.k=5.0", "--out",
                 str(tmp_path / "run"), "--no-progress"]) == 0
    got = json.loads((tmp_path / "run" / "metrics.json").read_text())["soft"]
    with sqlite3.connect(out / "runs.sqlite") as c:
        stored = [json.loads(m) for (m,) in c.execute(
            "SELECT metrics FROM runs WHERE label = ?",
            (f"trial{best['number']:04d}/soft/r0",))]
    assert stored and stored[0]["peak_position_m"] == got["peak_position_m"]


def test_cmaes_sampler_tunes_too(built_fmus, tmp_path, capsys):
    built_fmus["msd_plant"], built_fmus["pid"]
    study = tmp_path / "msd.tune.yaml"
    study.write_text(MSD_STUDY)
    out = tmp_path / "out"
    assert main(["tune", str(study), "--out", str(out), "--workers", "2", "--trials", "4",
                 "--sampler", "cmaes", "--no-progress", "--no-validation"]) == 0
    assert "4 trials: 4 complete" in capsys.readouterr().out
    assert [s for _, s in _trials(out)] == ["COMPLETE"] * 4


def test_a_study_can_start_from_the_scenario_s_own_gains(built_fmus, tmp_path, capsys):
    """start_from_scenario: the first trial runs the gains the scenario ships (kp 400, kd 40
    in msd_pid.yaml), the sampler's draws follow."""
    import optuna

    built_fmus["msd_plant"], built_fmus["pid"]
    study = tmp_path / "msd.tune.yaml"
    study.write_text(MSD_STUDY.replace("trials: 6", "trials: 2\nstart_from_scenario: true"))
    out = tmp_path / "out"
    assert main(["tune", str(study), "--out", str(out), "--workers", "2", "--no-progress",
                 "--no-validation"]) == 0
    trials = optuna.load_study(study_name="tune", storage=f"sqlite:///{out / 'optuna.sqlite'}").trials
    assert trials[0].params == {"ctrl.kp": 400.0, "ctrl.kd": 40.0}
    assert trials[0].user_attrs["from"] == "scenario"
    assert trials[1].params != trials[0].params and "from" not in trials[1].user_attrs


@pytest.mark.slow
def test_a_killed_tuning_asks_its_running_trials_again(built_fmus, tmp_path):
    import optuna

    built_fmus["msd_plant"], built_fmus["pid"]
    study = tmp_path / "msd.tune.yaml"
    study.write_text(MSD_STUDY.replace("trials: 6", "trials: 3"))
    out = tmp_path / "out"
    argv = ["tune", str(study), "--out", str(out), "--workers", "1", "--no-progress",
            "--no-validation"]
    assert main(argv + ["--trials", "1"]) == 0
    s = optuna.load_study(study_name="tune", storage=f"sqlite:///{out / 'optuna.sqlite'}")
    t = s.ask({"ctrl.kp": optuna.distributions.FloatDistribution(50, 2000, log=True),
               "ctrl.kd": optuna.distributions.FloatDistribution(5, 200, log=True)})
    kp = t.params["ctrl.kp"]  # left RUNNING, as a killed session leaves it
    assert main(argv) == 0
    trials = optuna.load_study(study_name="tune", storage=f"sqlite:///{out / 'optuna.sqlite'}"
                               ).get_trials()
    assert trials[1].state == optuna.trial.TrialState.FAIL
    assert trials[2].params["ctrl.kp"] == kp and trials[2].user_attrs["requeued_from"] == 1
    assert trials[2].state == optuna.trial.TrialState.COMPLETE


@pytest.mark.slow
def test_the_loop_precheck_rejects_unstable_gains_without_simulating(built_fmus, tmp_path,
                                                                     capsys):
    for n in ("task", "admittance", "ik", "position_controller", "ft_estimator", "plant",
              "flow", "gauge"):
        built_fmus[n]
    study = tmp_path / "adm.tune.yaml"
    # Md_z of 5-20 kg with Bd_z 400 N.s/m: the paper's numbers read as SI, unstable here
    study.write_text(f"""\
scenario: {ROOT}/scenarios/paper/point_inspection.yaml
variant: proposed_flow0.0
sets: ["adm.Bd=[400, 400, 400, 40, 40, 40]", adm.beta=40.0]
parameters:
  Md_z: {{low: 5, high: 20, log: true, targets: ["adm.Md[3]"]}}
objective: settle_time_sensor200Hz_s
trials: 4
""")
    out = tmp_path / "out"
    assert main(["tune", str(study), "--out", str(out), "--workers", "1", "--no-progress"]) == 1
    printed = capsys.readouterr().out
    assert "4 trials: 0 complete, 0 failed, 4 rejected by the loop pre-check" in printed
    assert not (out / "runs.sqlite").exists() or sqlite3.connect(
        out / "runs.sqlite").execute("SELECT COUNT(*) FROM runs").fetchone()[0] == 0
    assert "4 rejected by the loop pre-check" in (out / "tune.md").read_text()


@pytest.mark.parametrize("body, message", [
    ("parameters: {}\nobjective: x", "give at least one parameter"),
    ("parameters: {ctrl.kp: {low: 5, high: 1}}\nobjective: x", "expected low < high"),
    ("parameters: {ctrl.kp: {low: 5, high: 10}}\nobjective: nosuch_metric", "nosuch_metric"),
    ("parameters: {ctrl.kpp: {low: 5, high: 10}}\nobjective: peak_position_m", "kpp"),
    ("parameters: {ctrl.kp: {low: 5, high: 10}}\nobjective: peak_position_m\nfoo: 1",
     "s.yaml:4:1: unknown key 'foo'"),
    # found before the first run, at their place in the file (line 1 is the scenario)
    ("parameters: {ctrl.kp: {low: 5, hihg: 10}}\nobjective: peak_position_m",
     "s.yaml:2:32: unknown key 'parameters.ctrl.kp.hihg' (did you mean 'high'?)"),
    ("parameters: {ctrl.kp: {low: 5, high: 10}}\nobjective: peak_position_m\n"
     "cases: {a: [plant.kk=5.0]}", "s.yaml:4:13: cases.a: plant has no variable 'kk' (did you mean 'k'?)"),
    ("parameters: {ctrl.kp: {low: 5, high: 10}}\nobjective: peak_position_m\n"
     "pareto: [peak_position_m, settle_time]", "s.yaml:4:1: pareto: 'settle_time' is not a metric"),
    ("parameters: {ctrl.kp: {low: 5, high: 10}}\nobjective: peak_position_m\n"
     "missing: {settle_tim_2mm_s: 5}", "did you mean 'settle_time_2mm_s'?"),
    ("parameters: {ctrl.kp: {low: 5, high: 10}}\nobjective: peak_position_m\n"
     "seeds: {plant.cc: [1.0]}", "s.yaml:4:20: seeds.plant.cc: plant has no variable 'cc'"),
    ("parameters: {ctrl.kp: {low: 5, high: 10}}\nobjective: peak_position_m\n"
     "start_from_scenario: true", "ctrl.kp = 400 in the scenario is outside parameter "
     "ctrl.kp's range [5, 10]"),
    ("parameters: {ctrl.kp: {low: 5, high: 10}}\nobjective: peak_position_m\n"
     "start_from_scenario: 1", "s.yaml:4:1: start_from_scenario: expected true or false"),
])
def test_bad_study_files_are_one_line_exit_2(built_fmus, tmp_path, capsys, body, message):
    built_fmus["msd_plant"], built_fmus["pid"]
    study = tmp_path / "s.yaml"
    study.write_text(f"scenario: {ROOT}/scenarios/examples/msd_pid.yaml\n{body}\n")
    assert main(["tune", str(study), "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0] and "Traceback" not in err[0], err


def _second_scenario(tmp_path: Path) -> Path:
    """The PID example as another task: the same components, a metric of its own."""
    text = (ROOT / "scenarios/examples/msd_pid.yaml").read_text().replace(
        "metrics:  # named", "metrics:\n  overshoot_m: {type: max, signal: plant.pos}\n"
        "  final_error_m: {type: rms_error, signal: plant.pos, reference: 0.1, last: 0.5}\n"
        "unused_metrics:  # named").replace("name: msd_pid", "name: msd_pid_other")
    # keep one metrics section: the example's own are left out of this scenario
    head, _, rest = text.partition("unused_metrics:")
    tail = rest.split("\nvariants:", 1)[1]
    path = tmp_path / "other.yaml"
    path.write_text(head + "variants:" + tail)
    return path


def test_a_case_of_another_scenario_is_scored_by_its_own_metrics(built_fmus, tmp_path):
    """A tuning over two tasks (point and path inspection, here two PID scenarios): the case
    of the second scenario runs that scenario and is valued and constrained by its own
    metrics, which the first scenario does not have."""
    built_fmus["msd_plant"], built_fmus["pid"]
    other = _second_scenario(tmp_path)
    study = tmp_path / "two.tune.yaml"
    study.write_text(MSD_STUDY.replace(
        "  stiff: [plant.k=100.0]\n",
        f"  other:\n    scenario: {other}\n    sets: [plant.k=20.0]\n"
        "    objective: final_error_m * 1000\n"
        "    constraints: [overshoot_m <= 0.2]\n"
        "    pass: final_error_m <= 0.01\n").replace("trials: 6", "trials: 3"))
    out = tmp_path / "out"
    assert main(["tune", str(study), "--out", str(out), "--workers", "1",
                 "--no-progress"]) == 0
    with sqlite3.connect(out / "runs.sqlite") as c:
        rows = dict(c.execute("SELECT label, metrics FROM runs"))
    soft = json.loads(rows["trial0000/soft/r0"])
    mine = json.loads(rows["trial0000/other/r0"])
    assert "overshoot_m" in mine and "tracking_rms_error_m" not in mine
    assert "tracking_rms_error_m" in soft and "overshoot_m" not in soft
    import optuna

    study_ = optuna.load_study(study_name="tune", storage=f"sqlite:///{out / 'optuna.sqlite'}")
    t0 = study_.trials[0]
    value_other = json.loads(rows["trial0000/other/r0"])["final_error_m"] * 1000
    value_soft = soft["tracking_rms_error_m"] * 100 + (soft["settle_time_2mm_s"] or 5.0)
    assert t0.user_attrs["objective"] == pytest.approx(max(value_other, value_soft))
    # one violation per distinct constraint: the study's (soft) and the case's (other)
    assert len(t0.user_attrs["constraints"]) == 2
    assert t0.user_attrs["metrics_mean_by_case"]["other"]["overshoot_m"] == mine["overshoot_m"]
    best = json.loads((out / "best.json").read_text())
    labels = [r["label"] for r in best["validation"]["best"]["runs"]]
    assert "validation/best/other/r1" in labels
    md = (out / "tune.md").read_text()
    assert "`other`: scenario `other.yaml`" in md


@pytest.mark.parametrize("case, message", [
    ("  other:\n    scenario: {other}\n    objective: tracking_rms_error_m\n",
     "two.tune.yaml:9:5: cases.other.objective: 'tracking_rms_error_m' is not a metric of "
     "the case's scenario (did you mean 'final_error_m'?)"),
    ("  other:\n    scenario: {other}\n    objective: final_error_m\n",
     "two.tune.yaml:16:1: pass (case other): 'settle_time_2mm_s' is not a metric of the case's "
     "scenario"),
    ("  other:\n    scenario: {other}\n    objctive: final_error_m\n",
     "unknown key 'cases.other.objctive' (did you mean 'objective'?)"),
    ("  other:\n    scenario: nowhere.yaml\n", "nowhere.yaml not found"),
])
def test_a_case_of_another_scenario_is_checked_before_any_run(built_fmus, tmp_path, capsys,
                                                              case, message):
    built_fmus["msd_plant"], built_fmus["pid"]
    other = _second_scenario(tmp_path)
    study = tmp_path / "two.tune.yaml"
    study.write_text(MSD_STUDY.replace("  stiff: [plant.k=100.0]\n",
                                       case.format(other=other)))
    assert main(["tune", str(study), "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0] and "Traceback" not in err[0], err
    assert not (tmp_path / "o" / "runs.sqlite").exists()
