"""The speed benchmark of the report: one paper run (``SPEED_RUN``) repeated alone, as a fresh
``cosim run`` process, after the pool has finished; and its check against ``SPEED_TARGET_X``.

The pool's runs share the cores with each other, so their real-time factors understate the
speed; the solo run also bounds the CLI's start-up around the stepping loop.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

from .checks import Check, verdict
from .formatting import fmt
from .reference import SPEED_RUN, SPEED_TARGET_X
from .experiments import ScenarioResult


def run_speed_benchmark(results: dict[str, ScenarioResult], out_dir: Path,
                        sets: list[str] | None = None) -> dict | None:
    """Run ``cosim run FILE --variant V`` into OUT/speed/ and return what it measured (None if
    the benchmark's scenario did not run)."""
    sr = results.get(SPEED_RUN[0])
    if sr is None or not sr.ran or SPEED_RUN[1] not in sr.variant_names:
        return None
    folder = out_dir / "speed"
    if folder.exists():
        shutil.rmtree(folder)
    cmd = [sys.executable, "-m", "cosim.cli", "run", str(sr.file), "--variant", SPEED_RUN[1],
           "--out", str(folder), "--no-progress"]
    for item in sets or []:
        cmd += ["--set", item]
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True)
    cli_wall = time.perf_counter() - t0
    run_json = folder / SPEED_RUN[1] / "run.json"
    run = json.loads(run_json.read_text()) if run_json.exists() else {}
    (folder / SPEED_RUN[1] / "recording.csv").unlink(missing_ok=True)
    error = None
    if proc.returncode != 0:
        lines = (proc.stderr or proc.stdout).strip().splitlines()
        error = f"exit {proc.returncode}: {lines[-1] if lines else ''}"
    return {"dir": folder / SPEED_RUN[1], "error": error, "run": run, "load_before": load,
            "cli_wall_s": cli_wall, "command": "cosim " + " ".join(cmd[3:]),
            "real_time_factor": run.get("real_time_factor")}


def speed_check(results: dict[str, ScenarioResult], speed: dict | None = None) -> Check:
    """The solo run against the target; the pool's run of it when there was no solo run."""
    req = (f"Speed: `{SPEED_RUN[0]}` `{SPEED_RUN[1]}` at least {SPEED_TARGET_X:g}x real time "
           "(run alone)")
    if speed is not None and speed.get("real_time_factor") is not None:
        return Check(req, verdict(speed["real_time_factor"] >= SPEED_TARGET_X),
                     f"{fmt(speed['real_time_factor'], 1)}x")
    sr = results.get(SPEED_RUN[0])
    vr = sr.variants.get(SPEED_RUN[1]) if sr else None
    if vr is None or vr.real_time_factor is None:
        return Check(req, "NOT RUN", "not run")
    rt = vr.real_time_factor
    return Check(req, verdict(rt >= SPEED_TARGET_X), f"{fmt(rt, 1)}x (in the pool: no solo run)")
