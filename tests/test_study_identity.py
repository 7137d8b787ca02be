"""A study folder belongs to one problem: resuming a tuning or a sweep whose scenario, FMUs or
study file changed is refused in one line (exit 2) naming what changed; --force moves the old
study aside and starts afresh; extending a grid keeps every stored point's label and
recording."""

from __future__ import annotations

import csv
import json
import sqlite3
from pathlib import Path

import pytest

from cosim.cli import main

ROOT = Path(__file__).resolve().parents[1]

STUDY = """\
scenario: {scenario}
parameters:
  ctrl.kp: {{low: 50, high: 2000, log: true}}
cases:
  base: []
objective: tracking_rms_error_m * 100 + settle_time_2mm_s
missing: {{settle_time_2mm_s: 5.0}}
trials: {trials}
seed: 3
"""


def msd_copy(folder: Path, mass: float = 1.0) -> Path:
    """The PID example with the plant's mass set (the problem a study is about)."""
    text = (ROOT / "scenarios/examples/msd_pid.yaml").read_text()
    assert "parameters: {m: 1.0," in text
    path = folder / "msd.yaml"
    path.write_text(text.replace("parameters: {m: 1.0,", f"parameters: {{m: {mass},"))
    return path


def trial_count(out: Path) -> int:
    with sqlite3.connect(out / "optuna.sqlite") as c:
        return c.execute("SELECT COUNT(*) FROM trials").fetchone()[0]


def tune(study: Path, out: Path, *extra: str) -> int:
    return main(["tune", str(study), "--out", str(out), "--workers", "1", "--no-progress",
                 "--no-validation", *extra])


@pytest.mark.slow
def test_a_tuning_of_another_problem_is_refused_and_force_starts_afresh(built_fmus, tmp_path,
                                                                         capsys):
    built_fmus["msd_plant"], built_fmus["pid"]
    scenario = msd_copy(tmp_path)
    study = tmp_path / "msd.tune.yaml"
    study.write_text(STUDY.format(scenario=scenario, trials=2))
    out = tmp_path / "out"
    assert tune(study, out) == 0 and trial_count(out) == 2
    ident = json.loads((out / "study.json").read_text())
    assert ident["parts"]["kind"] == "tune" and set(ident["parts"]["FMUs"]) == {"plant", "ctrl"}

    # a larger budget is the same problem: it resumes
    study.write_text(STUDY.format(scenario=scenario, trials=3))
    assert tune(study, out) == 0 and trial_count(out) == 3

    # the plant's mass changed: refused before any trial, naming the component
    msd_copy(tmp_path, mass=20.0)
    capsys.readouterr()
    assert tune(study, out) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "another problem" in err[0], err
    assert "component values of plant" in err[0] and "--force" in err[0]
    assert trial_count(out) == 3

    # a new range is another problem too
    msd_copy(tmp_path, mass=1.0)
    study.write_text(STUDY.format(scenario=scenario, trials=3).replace("high: 2000", "high: 900"))
    assert tune(study, out) == 2
    assert "study file (ranges, objective, cases, seeds)" in capsys.readouterr().err

    # --force: the old study moves aside, whole, and a new one starts from trial 0
    assert tune(study, out, "--force") == 0
    aside = [p for p in out.iterdir() if p.name.startswith("superseded-")]
    assert len(aside) == 1 and (aside[0] / "optuna.sqlite").is_file()
    assert (aside[0] / "study.json").is_file()
    assert trial_count(aside[0]) == 3 and trial_count(out) == 3
    with sqlite3.connect(out / "optuna.sqlite") as c:
        highs = [json.loads(d)["attributes"]["high"] for (d,) in c.execute(
            "SELECT distribution_json FROM trial_params")]
    assert highs and all(h == 900 for h in highs)


def sweep(scenario: Path, out: Path, *grid: str, force: bool = False) -> int:
    argv = ["sweep", str(scenario), "--workers", "1", "--out", str(out), "--no-progress"]
    for g in grid:
        argv += ["--grid", g]
    return main(argv + (["--force"] if force else []))


def test_a_sweep_of_another_scenario_into_the_same_folder_is_refused(built_fmus, tmp_path,
                                                                      capsys):
    built_fmus["msd_plant"], built_fmus["pid"]
    a = tmp_path / "a"
    a.mkdir()
    out = tmp_path / "out"
    assert sweep(msd_copy(a), out, "ctrl.kp=100,400") == 0
    b = tmp_path / "b"
    b.mkdir()
    capsys.readouterr()
    assert sweep(msd_copy(b, mass=3.0), out, "ctrl.kp=100,400") == 2
    err = capsys.readouterr().err
    assert "holds a sweep of another problem" in err and "scenario file" in err
    with sqlite3.connect(out / "runs.sqlite") as c:
        assert c.execute("SELECT COUNT(*) FROM runs").fetchone()[0] == 2


def test_a_folder_from_before_identities_is_not_resumed_silently(built_fmus, tmp_path, capsys):
    built_fmus["msd_plant"], built_fmus["pid"]
    out = tmp_path / "out"
    out.mkdir()
    (out / "runs.sqlite").write_bytes(b"")
    assert sweep(msd_copy(tmp_path), out, "ctrl.kp=100") == 2
    assert "without a study.json" in capsys.readouterr().err
    assert sweep(msd_copy(tmp_path), out, "ctrl.kp=100", force=True) == 0


@pytest.mark.slow
def test_extending_a_grid_keeps_every_stored_label_and_recording(built_fmus, tmp_path):
    built_fmus["msd_plant"], built_fmus["pid"]
    scenario, out = msd_copy(tmp_path), tmp_path / "out"
    assert sweep(scenario, out, "ctrl.kp=100,400") == 0
    first = {r["point"]: r["ctrl.kp"] for r in csv.DictReader(open(out / "sweep.csv"))}
    assert first == {"point0000": "100", "point0001": "400"}
    # 50 comes first in the grid now: by position it would take point0000's label
    assert sweep(scenario, out, "ctrl.kp=50,100,400") == 0
    rows = {r["point"]: r["ctrl.kp"] for r in csv.DictReader(open(out / "sweep.csv"))}
    assert rows == {"point0000": "100", "point0001": "400", "point0002": "50"}
    with sqlite3.connect(out / "runs.sqlite") as c:
        labels = [lbl for (lbl,) in c.execute("SELECT label FROM runs")]
    assert sorted(labels) == ["point0000", "point0001", "point0002"]
    for label, kp in rows.items():  # each recording is its own point's
        run = json.loads((out / label / "run.json").read_text())
        assert f"ctrl.kp={kp}" in json.dumps(run), (label, kp)


def test_a_second_process_on_a_running_study_is_refused_in_one_line(built_fmus, tmp_path,
                                                                    capsys):
    import os
    import signal
    import subprocess
    import sys
    import time

    built_fmus["msd_plant"], built_fmus["pid"]
    text = (ROOT / "scenarios/examples/msd_pid.yaml").read_text()
    slow = tmp_path / "slow.yaml"
    slow.write_text(text.replace("stop_time: 5.0", "stop_time: 400.0"))
    out = tmp_path / "out"
    first = subprocess.Popen([sys.executable, "-m", "cosim.cli", "sweep", str(slow), "--grid",
                              "ctrl.kp=100,200", "--workers", "1", "--out", str(out),
                              "--no-progress"], cwd=ROOT, start_new_session=True,
                             stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not (out / "study.json").exists():
            time.sleep(0.05)
        assert (out / "study.json").exists(), "the first sweep never started"
        capsys.readouterr()
        assert sweep(slow, out, "ctrl.kp=100,200") == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and f"another cosim process (pid {first.pid})" in err[0], err
    finally:
        os.killpg(first.pid, signal.SIGKILL)
        first.wait(timeout=30)
    # the kernel drops a killed process's lock: the study can be taken again at once
    from cosim.studies.identity import lock, unlock

    lock(out)
    unlock(out)
