"""A running study seen from another terminal (cosim watch), and what a sweep says when it
starts: the cluster, its dashboard link, a progress bar with the statuses."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import pytest

from cosim.cli import main

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_watch_follows_a_running_sweep_to_its_end(built_fmus, tmp_path, capsys):
    built_fmus["msd_plant"], built_fmus["pid"]
    text = (ROOT / "scenarios/examples/msd_pid.yaml").read_text()
    slow = tmp_path / "slow.yaml"
    slow.write_text(text.replace("stop_time: 5.0", "stop_time: 300.0"))
    out = tmp_path / "out"
    sweep = subprocess.Popen([sys.executable, "-m", "cosim.cli", "sweep", str(slow), "--grid",
                              "ctrl.kp=" + ",".join(str(100 + 10 * i) for i in range(12)),
                              "--workers", "2", "--out", str(out), "--no-recordings"],
                             cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                             text=True)
    seen = []
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and sweep.poll() is None:
        if (out / "runs.sqlite").exists() and (out / "plan.json").exists():
            capsys.readouterr()
            assert main(["status", str(out)]) == 0
            seen.append(capsys.readouterr().out.strip())
        time.sleep(0.2)
    err = sweep.communicate(timeout=120)[1]
    assert sweep.returncode == 0, err
    running = [line for line in seen if f"running (pid {sweep.pid})" in line]
    assert running and all(" of 12 " in line for line in running), seen
    capsys.readouterr()
    assert main(["status", str(out)]) == 0
    last = capsys.readouterr().out
    assert "runs stored 12 of 12 (ok 12)" in last and "no process on it" in last
    # what the sweep said on stderr: the cluster and its dashboard, the statuses on the bar
    assert "12 runs to go (0 already stored)" in err
    assert "cluster: 2 local worker processes; dashboard: http://127.0.0.1:" in err
    assert "ok 12" in err


def test_watch_names_a_folder_without_a_study(tmp_path, capsys):
    assert main(["status", str(tmp_path)]) == 2
    assert "no runs.sqlite" in capsys.readouterr().err
