"""Sweep throughput on Dask: 2 workers against 1, the per-run overhead against the stepping
loop, and Dask's own overhead per run against a plain loop.

    python bench/bench_sweep.py [--runs 12] [--repeats 3]

Each run is the point inspection (``proposed_flow0.5``, 14 s simulated) with a different
``adm.Kv``, so that no two runs share a store key; nothing is written but the numbers.

- plain loop: :func:`cosim.studies.worker_run.execute` called in this process, one run after the
  other (the same function the workers run, with the same FMU reuse); runs return metrics only
  (``--no-recordings``), except one Dask series that also returns each recording's npz;
- Dask, 1 and 2 workers: the embedded LocalCluster of ``cosim sweep`` (its start-up is timed
  apart; throughput counts from the first submission to the last result);
- per-run overhead: a run's whole time on its worker minus its stepping loop (``loop_time_s``):
  scenario copy and --set values, resolution, instantiation and initialisation of the 8 FMUs,
  metrics, the recording's npz bytes; compared with the loop time.
Medians over ``--repeats``.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from cosim.studies.executor import Executor  # noqa: E402
from cosim.studies.prepare import prepare  # noqa: E402
from cosim.studies.worker_run import execute  # noqa: E402

SCENARIO = ROOT / "scenarios/paper/point_inspection.yaml"
VARIANT = "proposed_flow0.5"


def specs(prep, n: int, offset: int, keep_files: bool = True):
    return [prep.spec(f"run{i}", {"adm.Kv": 10.0 + 0.01 * (offset + i)}, keep_files=keep_files)
            for i in range(n)]


def plain(prep, n: int, offset: int) -> dict:
    ss = specs(prep, n, offset, keep_files=False)
    files = {sha: str(p) for sha, p in prep.fmu_files.items()}
    execute(ss[0], fmu_paths=files)  # warm: imports, the FMU pool, the C loop
    t0 = time.perf_counter()
    res = [execute(s, fmu_paths=files) for s in ss]
    wall = time.perf_counter() - t0
    return {"wall": wall, "results": res}


def on_dask(prep, n: int, workers: int, offset: int, keep_files: bool = True) -> dict:
    t0 = time.perf_counter()
    with Executor(workers=workers) as ex:
        t_start = time.perf_counter() - t0
        ex.warm(specs(prep, 1, offset - 1000)[0], prep.fmu_files)
        res = []
        t1 = time.perf_counter()
        ex.run(specs(prep, n, offset, keep_files), prep.fmu_files, res.append)
        wall = time.perf_counter() - t1
    return {"wall": wall, "startup": t_start, "results": res}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=12)
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()
    prep = prepare(SCENARIO, VARIANT)
    rows = {"plain": [], "dask1": [], "dask2": [], "startup": [], "overhead": [], "loop": [],
            "dask1_files": [], "worker_wall_plain": [], "worker_wall_dask": []}
    for rep in range(a.repeats):
        off = 100 * rep
        p = plain(prep, a.runs, off)
        d1 = on_dask(prep, a.runs, 1, off + 10_000, keep_files=False)
        d2 = on_dask(prep, a.runs, 2, off + 20_000, keep_files=False)
        d1f = on_dask(prep, a.runs, 1, off + 30_000, keep_files=True)
        rows["dask1_files"].append(d1f["wall"] / a.runs)
        rows["worker_wall_plain"] += [r["wall_time_s"] for r in p["results"]]
        rows["worker_wall_dask"] += [r["wall_time_s"] for r in d1["results"]]
        rows["plain"].append(p["wall"] / a.runs)
        rows["dask1"].append(d1["wall"] / a.runs)
        rows["dask2"].append(d2["wall"] / a.runs)
        rows["startup"].append(d2["startup"])
        for r in p["results"]:
            rows["overhead"].append(r["wall_time_s"] - r["loop_time_s"])
            rows["loop"].append(r["loop_time_s"])
        print(f"repeat {rep + 1}: per run plain {p['wall'] / a.runs:.3f} s, Dask 1 worker "
              f"{d1['wall'] / a.runs:.3f} s, 2 workers {d2['wall'] / a.runs:.3f} s "
              f"(cluster start-up {d2['startup']:.2f} s)", flush=True)
    med = {k: statistics.median(v) for k, v in rows.items()}
    import os

    print(f"\nload average during the bench: {os.getloadavg()[0]:.2f} (2 cores; other jobs "
          "compete for them)")
    print(f"\nmedians over {a.repeats} repeats of {a.runs} runs ({VARIANT}, 14 s simulated):")
    print(f"  throughput: 1 worker {1 / med['dask1']:.2f} runs/s, 2 workers "
          f"{1 / med['dask2']:.2f} runs/s: {med['dask1'] / med['dask2']:.2f}x")
    print(f"  per-run overhead (all but the stepping loop, on the worker): "
          f"{1e3 * med['overhead']:.1f} ms = {100 * med['overhead'] / med['loop']:.1f} % of the "
          f"loop ({1e3 * med['loop']:.0f} ms)")
    print(f"  Dask per run against a plain loop: {1e3 * (med['dask1'] - med['plain']):.1f} ms "
          f"({1e3 * med['dask1']:.0f} ms vs {1e3 * med['plain']:.0f} ms; returning each "
          f"recording too: {1e3 * (med['dask1_files'] - med['plain']):.1f} ms); the run itself "
          f"on the worker {1e3 * med['worker_wall_dask']:.0f} ms vs {1e3 * med['worker_wall_plain']:.0f}"
          f" ms in the plain loop; embedded cluster start-up {med['startup']:.2f} s")


if __name__ == "__main__":
    main()
