"""Speed of the paper's point inspection: its stepping loop, and the whole CLI call.

Runs ``cosim run scenarios/paper/point_inspection.yaml --variant proposed_flow0.5`` (every block
at a 1 ms communication step, the flow at 10 ms) as a subprocess, ``--repeats`` times per
checkout, and reports medians of: the loop's wall time and real-time factor from ``run.json``
(the loop alone: loading, instantiating and initialising the FMUs are ``setup_time_s`` and
``init_time_s``), the time per step charged to each component and the master's own overhead
(which add up to the loop's wall time), and the CLI call's wall time around it.

``--root A B``: checkouts of this project (each with its own code and build/) measured in turn,
A B A B ..., so that a before/after comparison sees the same load on this shared machine.
``--set plant.preset=realistic``: the realistic plant.

Run:  python bench/bench_point_inspection.py [--repeats 7] [--root . /tmp/before]
                                             [--variant proposed_flow0.5] [--set K=V ...]
                                             [--cpu 1]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run_once(root: Path, scenario: str, variant: str, sets: list[str], out: Path,
             cpu: int | None = None) -> dict:
    cmd = [sys.executable, "-m", "cosim.cli", "run", scenario, "--variant", variant,
           "--out", str(out), "--no-progress"]
    for s in sets:
        cmd += ["--set", s]
    t0 = time.perf_counter()
    pin = (lambda: os.sched_setaffinity(0, {cpu})) if cpu is not None else None
    subprocess.run(cmd, check=True, capture_output=True, cwd=root,
                   env={**os.environ, "PYTHONPATH": str(root)}, preexec_fn=pin)
    wall = time.perf_counter() - t0
    run = json.loads((out / variant / "run.json").read_text())
    steps = run["steps"]
    per = {k: v / steps * 1e6 for k, v in run["component_time_s"].items()}
    per["(master)"] = run["master_overhead_s"] / steps * 1e6
    parts = sum(run["component_time_s"].values()) + run["master_overhead_s"]
    return {"cli": wall, "loop": run["wall_time_s"], "rtf": run["real_time_factor"],
            "setup": run["setup_time_s"] + run["init_time_s"], "per": per,
            "sum_error": abs(parts - run["wall_time_s"]) / run["wall_time_s"]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--variant", default="proposed_flow0.5")
    ap.add_argument("--scenario", default="scenarios/paper/point_inspection.yaml",
                    help="scenario file, relative to each root")
    ap.add_argument("--root", nargs="+", type=Path, default=[ROOT])
    ap.add_argument("--set", dest="sets", action="append", default=[])
    ap.add_argument("--cpu", type=int, default=None,
                    help="run every simulation on this one core (default: where the OS puts it)")
    args = ap.parse_args()
    roots = [r.resolve() for r in args.root]
    runs: dict[Path, list[dict]] = {r: [] for r in roots}
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.repeats + 1):  # the first round may build FMUs: not counted
            for j, root in enumerate(roots):
                r = run_once(root, args.scenario, args.variant, args.sets,
                             Path(tmp) / f"r{i}_{j}", args.cpu)
                if i:
                    runs[root].append(r)
    med = statistics.median
    print(f"{Path(args.scenario).name} --variant {args.variant} {' '.join(args.sets)}: "
          f"median of {args.repeats}, checkouts interleaved "
          f"(load average {os.getloadavg()[0]:.2f})")
    for root, rs in runs.items():
        print(f"{root}:")
        print(f"  stepping loop  : {med(r['loop'] for r in rs):6.3f} s  "
              f"({med(r['rtf'] for r in rs):.1f}x real time; min..max "
              f"{min(r['rtf'] for r in rs):.1f}..{max(r['rtf'] for r in rs):.1f}x)")
        print(f"  set-up + init  : {med(r['setup'] for r in rs):6.3f} s")
        print(f"  CLI call       : {med(r['cli'] for r in rs):6.3f} s")
        print(f"  components + master overhead = loop time within "
              f"{100 * max(r['sum_error'] for r in rs):.3f} %")
        print("  us per 1 ms step:")
        for name in rs[0]["per"]:
            print(f"    {name:9s} {med(r['per'][name] for r in rs):6.2f}")
        print(f"    {'total':9s} {med(sum(r['per'].values()) for r in rs):6.2f}")


if __name__ == "__main__":
    main()
