"""Commands that fail early and lose nothing: each bad command line gives one line,
its exit code, no traceback, and keeps the files there are; a failed or interrupted run keeps
what it recorded; run.json says how the run was made. ``python3 -m cosim`` in a subprocess,
as a user runs it."""

from __future__ import annotations

import hashlib
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from cosim.recording import Recording

from cosim_helpers import write_scenario

EXAMPLE = Path(__file__).resolve().parents[1] / "scenarios" / "examples" / "msd_pid.yaml"
UNWRITABLE = Path("/sys")  # a folder no process may write into, root included

SHORT = """\
name: short
stop_time: 0.05
step: 0.001
components:
  plant: {fmu: msd_plant, parameters: {F: 1.0}}
record: {variables: [plant.pos]}
metrics:
  final: {type: final, signal: plant.pos}
  late_mean: {type: mean, signal: plant.pos, from: 0.02}
variants:
  diverge: {plant.m: 1.0e-300}
  heavy: {plant.m: 4.0}
"""


def cosim(*args, **kw):
    return subprocess.run([sys.executable, "-m", "cosim", *map(str, args)], capture_output=True,
                          text=True, **kw)


def one_error_line(proc, code: int, expect: str) -> str:
    assert proc.returncode == code, (proc.returncode, proc.stderr)
    assert "Traceback" not in proc.stderr and "RuntimeWarning" not in proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.startswith("error: ")]
    hit = [ln for ln in lines if expect in ln]
    assert hit, proc.stderr
    return hit[0]


# ------------------------------------------------------------------ --out checked first


@pytest.fixture
def afile(tmp_path):
    f = tmp_path / "notes.txt"
    f.write_text("keep me\n")
    return f


def bad_outs(afile):
    return [(afile, "is a file; expected a folder"),
            (afile / "sub", "is a file, so no folder can be made under it"),
            (UNWRITABLE, "cannot write in this folder"),
            (UNWRITABLE / "results", f"cannot write in this folder ({UNWRITABLE})")]


def test_run_refuses_a_bad_out_before_any_simulation(built_fmus, tmp_path, afile):
    path = write_scenario(tmp_path, SHORT)
    for out, expect in bad_outs(afile):
        proc = cosim("run", path, "--out", out, "--no-progress")
        line = one_error_line(proc, 2, expect)
        assert line.startswith(f"error: --out {out}: ")
        assert proc.stdout == ""  # no summary: nothing ran
    assert afile.read_text() == "keep me\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["notes.txt", "scenario.yaml"]


def test_report_refuses_a_bad_out_at_once(tmp_path, afile):
    for out, expect in bad_outs(afile):
        t0 = time.perf_counter()
        proc = cosim("report", "paper", "--out", out, "--no-progress")
        one_error_line(proc, 2, expect)
        assert time.perf_counter() - t0 < 30  # refused before the 32 runs
    assert afile.read_text() == "keep me\n"


def test_calibrate_refuses_a_bad_out_at_once(tmp_path, afile):
    cases = [(tmp_path, "is a folder; expected a file name"),
             (afile / "gamma.yaml", "is a file, so no folder can be made under it"),
             (UNWRITABLE / "gamma.yaml", "cannot write in this folder")]
    for out, expect in cases:
        one_error_line(cosim("calibrate", "--out", out), 2, expect)
    assert afile.read_text() == "keep me\n"


# ------------------------------------------------------------------ every variant runs


def test_a_failed_variant_does_not_stop_the_others(built_fmus, tmp_path):
    path = write_scenario(tmp_path, SHORT)
    out = tmp_path / "out"
    proc = cosim("run", path, "--out", out, "--no-progress")
    line = one_error_line(proc, 1, "diverge: component 'plant': fmi2DoStep returned fmi2Error")
    assert f"written to {out / 'diverge'}" in line
    mets = json.loads((out / "metrics.json").read_text())
    assert list(mets) == ["base", "diverge", "heavy"]  # every one ran, in order
    assert mets["diverge"] == {"final": None, "late_mean": None}  # null, never 0.0
    assert all(isinstance(v, float) for v in (*mets["base"].values(), *mets["heavy"].values()))
    for v in ("base", "diverge", "heavy"):
        assert (out / v / "recording.npz").exists() and (out / v / "run.json").exists()
    assert json.loads((out / "diverge" / "run.json").read_text())["error"].startswith(
        "component 'plant'")
    assert "heavy" in proc.stdout and "null" in proc.stdout
    # the failure is the only line on stderr: not also the FMU's log message or the master's
    assert proc.stderr.strip().splitlines() == [line], proc.stderr


@pytest.mark.slow
def test_a_failed_sweep_point_is_one_line(built_fmus, tmp_path):
    path = write_scenario(tmp_path, SHORT)
    proc = cosim("sweep", path, "--grid", "plant.m=1e-300,4.0", "--workers", "1", "--out",
                 tmp_path / "out", "--no-progress")
    assert proc.returncode == 1
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: point0000: component 'plant'"), lines


def test_a_scenario_error_in_one_variant_stops_everything_before_it_runs(built_fmus, tmp_path):
    path = write_scenario(tmp_path, SHORT.replace("heavy: {plant.m: 4.0}",
                                                  "heavy: {plant.mass: 4.0}"))
    proc = cosim("run", path, "--out", tmp_path / "out", "--no-progress")
    line = one_error_line(proc, 2, "plant has no variable 'mass'")
    assert line.startswith(f"error: {path}:12:")
    assert not (tmp_path / "out").exists()


def test_base_is_a_reserved_variant_name(tmp_path):
    path = write_scenario(tmp_path, SHORT.replace("heavy:", "base:"))
    line = one_error_line(cosim("validate", path), 2, "'base' names the scenario without")
    assert line.startswith(f"error: {path}:12:3: variants.base:")


def test_variant_base_runs_the_scenario_as_written(built_fmus, tmp_path):
    proc = cosim("run", EXAMPLE, "--variant", "base", "--out", tmp_path, "--no-progress")
    assert proc.returncode == 0, proc.stderr
    assert list(json.loads((tmp_path / "metrics.json").read_text())) == ["base"]
    assert json.loads((tmp_path / "base" / "run.json").read_text())["variant"] == "base"
    proc = cosim("validate", EXAMPLE)
    assert proc.returncode == 0 and "variant base: OK" in proc.stdout


# ------------------------------------------------------------------ run.json


def sha256(path: Path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def test_run_json_records_how_the_run_was_made(built_fmus, tmp_path):
    path = write_scenario(tmp_path, SHORT)
    proc = cosim("run", path, "--variant", "heavy", "--set", "plant.c=3.5", "--out", tmp_path / "o",
                 "--no-progress")
    assert proc.returncode == 0, proc.stderr
    info = json.loads((tmp_path / "o" / "heavy" / "run.json").read_text())
    assert info["variant"] == "heavy" and info["sets"] == ["plant.c=3.5"]
    assert info["scenario_sha256"] == sha256(path)
    assert info["fmus_sha256"] == {"plant": sha256(built_fmus["msd_plant"])}
    assert info["package_version"] == "0.1.0"
    assert len(info["git_revision"]) == 40 and isinstance(info["git_dirty"], bool)
    assert info["interrupted"] is False and info["error"] is None


def test_parameter_files_are_hashed_too(built_fmus, tmp_path):
    (tmp_path / "gains.yaml").write_text("kp: 100.0\n")
    path = write_scenario(tmp_path, """\
stop_time: 0.01
step: 0.001
components:
  plant: {fmu: msd_plant}
  ctrl: {fmu: pid, parameters_file: gains.yaml, parameters: {r: 0.1}}
connections: [plant.pos -> ctrl.y, ctrl.u -> plant.F]
""")
    assert cosim("run", path, "--out", tmp_path / "o", "--no-progress").returncode == 0
    files = json.loads((tmp_path / "o" / "run.json").read_text())["files_sha256"]
    assert files == {str(path.resolve()): sha256(path),
                     str((tmp_path / "gains.yaml").resolve()): sha256(tmp_path / "gains.yaml")}


def test_an_out_with_another_scenarios_results_needs_force(built_fmus, tmp_path):
    out = tmp_path / "o"
    assert cosim("run", EXAMPLE, "--variant", "soft", "--out", out, "--no-progress").returncode == 0
    before = (out / "soft" / "run.json").read_text()
    path = write_scenario(tmp_path, SHORT)
    line = one_error_line(cosim("run", path, "--out", out, "--no-progress"), 2,
                          f"--out {out}: holds the results of scenario 'msd_pid' ({EXAMPLE})")
    assert line.endswith("add --force to write over them")
    assert (out / "soft" / "run.json").read_text() == before  # kept
    # the same scenario again is fine; another one with --force too
    assert cosim("run", EXAMPLE, "--variant", "soft", "--out", out, "--no-progress").returncode == 0
    proc = cosim("run", path, "--variant", "heavy", "--out", out, "--force", "--no-progress")
    assert proc.returncode == 0, proc.stderr
    assert json.loads((out / "heavy" / "run.json").read_text())["scenario"] == "short"


# ------------------------------------------------------------------ Ctrl-C


@pytest.mark.slow
def test_ctrl_c_writes_the_interrupted_run(built_fmus, tmp_path):
    # paced in real time, so that the run is still going when the signal comes
    path = write_scenario(tmp_path, SHORT.replace("stop_time: 0.05", "stop_time: 120.0")
                          .replace("step: 0.001", "step: 0.001\nrealtime: true"))
    out = tmp_path / "o"
    proc = subprocess.Popen([sys.executable, "-m", "cosim", "run", str(path), "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"},
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    # the progress bar appears once the stepping loop has run for 2 s
    seen = ""
    while "step" not in seen:
        seen += proc.stderr.read(1)
        assert proc.poll() is None, seen
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=60)
    stderr = seen + stderr
    assert proc.returncode == 130, stderr
    assert "Traceback" not in stderr
    assert "interrupted at t = " in stderr and f"written to {out / 'base'}" in stderr
    info = json.loads((out / "base" / "run.json").read_text())
    assert info["interrupted"] is True and info["error"] is None
    rec = Recording.read_npz(out / "base" / "recording.npz")
    assert 1.0 < rec.time[-1] < 120.0 and rec.rows == len(rec.time)
    assert rec.time[-1] == pytest.approx(info["sim_time_s"], abs=0.002)
    mets = json.loads((out / "metrics.json").read_text())
    assert mets == {"base": {"final": None, "late_mean": None}}  # the variants never started
    assert not (out / "diverge").exists()


def test_an_empty_metric_window_is_null_without_a_numpy_warning(built_fmus, tmp_path):
    # recorded every 10 ms: the window (11 ms, 15 ms) holds no sample
    path = write_scenario(tmp_path, SHORT.split("variants:")[0]
                          .replace("record: {variables", "record: {interval: 0.01, variables")
                          + "  gap: {type: mean, signal: plant.pos, from: 0.011, to: 0.015}\n")
    proc = cosim("run", path, "--out", tmp_path / "o", "--no-progress")
    assert proc.returncode == 0, proc.stderr
    assert "Warning" not in proc.stderr and proc.stderr == ""
    mets = json.loads((tmp_path / "o" / "metrics.json").read_text())
    assert mets["gap"] is None and isinstance(mets["final"], float)
