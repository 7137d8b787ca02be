"""Throughput of a sweep of tiny runs: many runs of the PID example (`scenarios/examples/
msd_pid.yaml`, 5 s simulated, a few ms each) on the embedded 2-worker cluster, as `cosim sweep
--no-recordings` runs them (store rows written, no plots), with the runs chunked (several per
Dask task, the default) and one per task (``CHUNK_MAX = 1``, as before chunking), interleaved
in one process so that both see the same machine.

    python bench/bench_small_runs.py [--runs 2000] [--repeats 3] [--workers 2]

Prints per series the wall time, runs per second and the per-run overhead ((wall time - the
cluster's start and stop, timed apart) x workers / runs, minus the median stepping loop),
medians over the repeats, and the ratio of the wall times.
"""

from __future__ import annotations

import argparse
import shutil
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from cosim.studies import executor  # noqa: E402
from cosim.studies.sweep import sweep  # noqa: E402

SCENARIO = ROOT / "scenarios/examples/msd_pid.yaml"


def one_series(n: int, workers: int, chunk_max: int, offset: float) -> tuple[float, float]:
    """(wall time s, median loop time s) of one sweep of n new points."""
    executor.CHUNK_MAX = chunk_max
    points = [{"ctrl.kp": 100.0 + offset + 1e-3 * i} for i in range(n)]
    out = Path(tempfile.mkdtemp(prefix="bench_small_"))
    try:
        t0 = time.perf_counter()
        res = sweep(SCENARIO, points, out, workers=workers, progress=False,
                    keep_recordings=False, plot=False)
        wall = time.perf_counter() - t0
        loops = [r.loop_time_s for _, _, r in res.rows if r and r.loop_time_s]
        assert len(loops) == n and all(r.status == "ok" for _, _, r in res.rows)
        return wall, statistics.median(loops)
    finally:
        shutil.rmtree(out, ignore_errors=True)


def cluster_start_stop(workers: int) -> float:
    t0 = time.perf_counter()
    with executor.Executor(workers=workers):
        pass
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--runs", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    default_max = executor.CHUNK_MAX
    series = {"one run per task": 1, "chunked": default_max}
    got: dict[str, list[tuple[float, float]]] = {k: [] for k in series}
    startup = []
    for rep in range(args.repeats):
        startup.append(cluster_start_stop(args.workers))
        for name, cmax in series.items():
            got[name].append(one_series(args.runs, args.workers, cmax, 1000.0 * rep +
                                        (0.5 if cmax == 1 else 0.0)))
    start = statistics.median(startup)
    print(f"{args.runs} runs of {SCENARIO.name}, {args.workers} workers, medians of "
          f"{args.repeats}; the cluster's start and stop, {start:.1f} s, are in the wall times")
    med = {}
    for name, rows in got.items():
        wall = statistics.median(w for w, _ in rows)
        loop = statistics.median(lp for _, lp in rows)
        overhead = (wall - start) * args.workers / args.runs - loop
        med[name] = wall
        print(f"  {name:<17} {wall:7.1f} s  {args.runs / wall:7.1f} runs/s  loop {1e3 * loop:.2f} ms"
              f"  overhead {1e3 * overhead:.2f} ms per run")
    print(f"  ratio: chunked {med['one run per task'] / med['chunked']:.2f}x faster")


if __name__ == "__main__":
    main()
