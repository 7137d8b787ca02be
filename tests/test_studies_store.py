"""The results store: a row per finished run, written at once; the same command resumes;
kill -9 loses at most the runs in flight; bad sweep input is one line, exit 2, before any run."""

from __future__ import annotations

import csv
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

from cosim.cli import main

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = str(ROOT / "scenarios/examples/msd_pid.yaml")


def slow_msd(tmp_path: Path, stop_time: float) -> Path:
    """The PID example, long enough that a sweep of it can be killed mid-way."""
    text = (ROOT / "scenarios/examples/msd_pid.yaml").read_text()
    text = text.replace("stop_time: 5.0", f"stop_time: {stop_time}").replace(
        "interval: 0.01", "interval: 0.1")
    path = tmp_path / "msd_long.yaml"
    path.write_text(text)
    return path


def rows_in(db: Path) -> int:
    if not db.exists():
        return 0
    try:
        with sqlite3.connect(db, timeout=5) as c:
            return c.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
    except sqlite3.OperationalError:  # the table is not created yet
        return 0


@pytest.mark.slow
def test_rerunning_the_same_sweep_runs_nothing_again(built_fmus, tmp_path, capsys):
    built_fmus["msd_plant"], built_fmus["pid"]
    args = ["sweep", EXAMPLE, "--grid", "ctrl.kd=10,40", "--grid", "ctrl.kp=100,400",
            "--workers", "2", "--out", str(tmp_path), "--no-progress", "--no-recordings"]
    assert main(args) == 0
    first = list(csv.DictReader(open(tmp_path / "sweep.csv")))
    assert main(args + ["--grid", "ctrl.ki=200"]) == 0  # a new key: new runs
    assert "found in the store" not in capsys.readouterr().out
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "4 found in the store, not run again" in out
    again = list(csv.DictReader(open(tmp_path / "sweep.csv")))
    assert again == first
    with sqlite3.connect(tmp_path / "runs.sqlite") as c:
        n, versions, workers = c.execute(
            "SELECT COUNT(*), COUNT(DISTINCT version), COUNT(worker) FROM runs").fetchone()
    assert n == 8 and versions == 1 and workers == 8
    assert not (tmp_path / "point0000").exists()  # --no-recordings


@pytest.mark.slow
def test_kill_9_loses_at_most_the_runs_in_flight(built_fmus, tmp_path):
    built_fmus["msd_plant"], built_fmus["pid"]
    scenario = slow_msd(tmp_path, 400.0)
    out = tmp_path / "study"
    n_points = 16
    args = ["sweep", str(scenario), "--grid",
            "ctrl.kp=" + ",".join(str(100 + 10 * i) for i in range(n_points)),
            "--workers", "1", "--out", str(out), "--no-progress", "--no-recordings"]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen([sys.executable, "-m", "cosim", *args], cwd=ROOT, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        while rows_in(out / "runs.sqlite") < 3 and time.monotonic() < deadline:
            assert proc.poll() is None, proc.stderr.read().decode()
            time.sleep(0.05)
    finally:  # kill -9 the sweep and its cluster (its own process group)
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    kept = rows_in(out / "runs.sqlite")
    assert 3 <= kept < n_points
    with sqlite3.connect(out / "runs.sqlite") as c:
        assert c.execute("SELECT COUNT(*) FROM runs WHERE status = 'ok' AND metrics IS NOT "
                         "NULL").fetchone()[0] == kept
    t0 = time.monotonic()
    assert main(args) == 0
    rows = list(csv.DictReader(open(out / "sweep.csv")))
    assert len(rows) == n_points and all(r["status"] == "ok" for r in rows)
    with sqlite3.connect(out / "runs.sqlite") as c:
        assert c.execute("SELECT COUNT(*) FROM runs").fetchone()[0] == n_points
    assert time.monotonic() - t0 < 120


@pytest.mark.parametrize("argv, message", [
    (["--grid", "ctrl.kp=1,2", "--grid", "ctrl.kp=3"], "--grid ctrl.kp: given twice"),
    (["--grid", "ctrl.kpp=1,2"], "kpp"),
    (["--grid", "ctrl.kp=1,2", "--workers", "0"], "--workers 0: expected a whole number >= 1"),
    (["--vary", "ctrl.kp=uniform(1,2)"], "--vary needs --samples"),
    (["--grid", "ctrl.kp=1,abc"], "abc"),
])
def test_bad_sweep_input_is_one_line_exit_2_before_any_run(built_fmus, tmp_path, capsys, argv,
                                                           message):
    built_fmus["msd_plant"], built_fmus["pid"]
    out = tmp_path / "o"
    assert main(["sweep", EXAMPLE, *argv, "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and message in err[0], err
    assert "Traceback" not in err[0]
    assert not (out / "runs.sqlite").exists()  # nothing ran


@pytest.mark.slow
def test_ctrl_c_cancels_the_queue_keeps_the_finished_runs_and_exits_130(built_fmus, tmp_path):
    built_fmus["msd_plant"], built_fmus["pid"]
    # runs 5x longer than before, so that the interrupt lands mid-sweep on a loaded host:
    # at 400 s the remaining chunks could finish between the poll and the signal (CI saw exit 0)
    scenario = slow_msd(tmp_path, 2000.0)
    out = tmp_path / "study"
    args = ["sweep", str(scenario), "--grid",
            "ctrl.kp=" + ",".join(str(100 + 10 * i) for i in range(20)),
            "--workers", "2", "--out", str(out), "--no-progress", "--no-recordings"]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    # SIGINT as a terminal's process has it: a shell starts background jobs (a CI runner's
    # pytest among them) with SIGINT ignored, and a child would inherit that
    proc = subprocess.Popen([sys.executable, "-m", "cosim", *args], cwd=ROOT, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            start_new_session=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        deadline = time.monotonic() + 120
        while rows_in(out / "runs.sqlite") < 2 and time.monotonic() < deadline:
            assert proc.poll() is None, proc.stderr.read().decode()
            time.sleep(0.05)
        os.killpg(proc.pid, signal.SIGINT)  # what a terminal's Ctrl-C does
        rc = proc.wait(timeout=60)
        err = proc.stderr.read().decode()
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)  # the whole group, should anything be left
        except ProcessLookupError:
            pass
    if rc == 0:
        assert rows_in(out / "runs.sqlite") < 20, "the sweep ended before the interrupt"
    assert rc == 130, err
    assert "Traceback" not in err and "interrupted" in err
    rows = list(csv.DictReader(open(out / "sweep.csv")))
    done = [r for r in rows if r["status"] == "ok"]
    assert len(rows) == 20 and 2 <= len(done) < 20
    assert {r["status"] for r in rows} <= {"ok", "not run"}
    assert rows_in(out / "runs.sqlite") == len(done)


def test_a_campaign_runs_every_sample_once_per_group_with_pass_rates(built_fmus, tmp_path,
                                                                     capsys):
    built_fmus["msd_plant"], built_fmus["pid"]
    gains = tmp_path / "gains.yaml"
    gains.write_text("kp: 250.0\nkd: 130.0\n")
    study = tmp_path / "mc.yaml"
    study.write_text(f"""\
scenario: {EXAMPLE}
variant: soft
vary: {{plant.c: "uniform(1.0, 3.0)", ctrl.ki: "choice(100.0, 200.0)"}}
samples: 5
sampler: lhs
seed: 1
groups:
  paper: {{}}
  tuned: {{parameters_files: {{ctrl: gains.yaml}}}}
pass: settle_time_2mm_s <= 1.5 and peak_position_m <= 0.105
""")
    out = tmp_path / "out"
    assert main(["sweep", "--study", str(study), "--out", str(out), "--workers", "2",
                 "--no-progress"]) == 0
    printed = capsys.readouterr().out
    assert "paper: 5 runs, 5 ok" in printed and "tuned: 5 runs, 5 ok" in printed
    rows = list(csv.DictReader(open(out / "sweep.csv")))
    assert [r["group"] for r in rows] == ["paper"] * 5 + ["tuned"] * 5
    # the same samples in both groups
    assert [r["plant.c"] for r in rows[:5]] == [r["plant.c"] for r in rows[5:]]
    md = (out / "campaign.md").read_text()
    # 5 of 5: the 95 % Wilson interval is 56.6-100 % (five runs say little)
    assert "| tuned | 5 | 5 | 0 | 0 | 5 | 100.0 % (56.6-100.0 %) |" in md
    assert (out / "campaign_histograms.png").exists()


@pytest.mark.parametrize("groups, pass_, message", [
    ("  a: {set: [ctrl.kp=100]}", "settle_time_2mm_s <= 1.5",
     "mc.yaml:5:7: unknown key 'set' (did you mean 'sets'?)"),
    ("  a: {sets: [ctrl.kpp=100]}", "settle_time_2mm_s <= 1.5",
     "mc.yaml:5:14: groups.a.sets: ctrl has no variable 'kpp' (did you mean 'kp'?)"),
    ("  a: {}", "settle_time_2mm <= 1.5",
     "mc.yaml:6:1: pass: 'settle_time_2mm' is not a metric of the scenario"),
])
def test_a_bad_campaign_file_is_one_line_at_its_place_before_any_run(built_fmus, tmp_path,
                                                                      capsys, groups, pass_,
                                                                      message):
    built_fmus["msd_plant"], built_fmus["pid"]
    study = tmp_path / "mc.yaml"
    study.write_text(f"scenario: {EXAMPLE}\nvary: {{plant.c: \"uniform(1.0, 3.0)\"}}\n"
                     f"samples: 2\ngroups:\n{groups}\npass: {pass_}\n")
    out = tmp_path / "out"
    assert main(["sweep", "--study", str(study), "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and message in err[0], err
    assert not (out / "runs.sqlite").exists()
