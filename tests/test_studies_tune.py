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
])
def test_bad_study_files_are_one_line_exit_2(built_fmus, tmp_path, capsys, body, message):
    built_fmus["msd_plant"], built_fmus["pid"]
    study = tmp_path / "s.yaml"
    study.write_text(f"scenario: {ROOT}/scenarios/examples/msd_pid.yaml\n{body}\n")
    assert main(["tune", str(study), "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0] and "Traceback" not in err[0], err
