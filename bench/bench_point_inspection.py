"""Speed of the paper's point inspection: the whole CLI call and its stepping loop.

Runs ``cosim run scenarios/paper/point_inspection.yaml --variant proposed_flow0.5`` (every block
at a 1 ms communication step, the flow at 10 ms) as a subprocess, ``--repeats`` times, and
reports medians of: the CLI call's wall time, the loop's wall time and real-time factor from
``run.json``, and the start-up around the loop (CLI wall minus loop wall). Also prints the time
per step charged to each component.

Run:  python bench/bench_point_inspection.py [--repeats 5] [--variant proposed_flow0.5]
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--variant", default="proposed_flow0.5")
    ap.add_argument("--scenario", default=str(ROOT / "scenarios/paper/point_inspection.yaml"))
    args = ap.parse_args()
    cli, loop, rtf, per_comp = [], [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.repeats + 1):  # the first run may build FMUs: not counted
            out = Path(tmp) / f"r{i}"
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "cosim.cli", "run", args.scenario,
                            "--variant", args.variant, "--out", str(out), "--no-progress"],
                           check=True, capture_output=True, cwd=ROOT)
            wall = time.perf_counter() - t0
            run = json.loads((out / args.variant / "run.json").read_text())
            if i == 0:
                continue
            cli.append(wall)
            loop.append(run["wall_time_s"])
            rtf.append(run["real_time_factor"])
            per_comp.append({k: v / run["steps"] * 1e6 for k, v in run["component_time_s"].items()})
    med = statistics.median
    print(f"{Path(args.scenario).name} --variant {args.variant}, median of {args.repeats}")
    print(f"  CLI call       : {med(cli):6.2f} s")
    print(f"  stepping loop  : {med(loop):6.2f} s  ({med(rtf):.1f}x real time)")
    print(f"  start-up + I/O : {med(cli) - med(loop):6.2f} s")
    print("  per component, us per 1 ms step:")
    for name in per_comp[0]:
        print(f"    {name:8s} {med([p[name] for p in per_comp]):6.2f}")


if __name__ == "__main__":
    main()
