"""Parameter sweeps: grids of ``--set`` overrides run as a batch (cosim/batch.py).

``cosim sweep SCENARIO --grid ctrl.kp=100,200,400 --grid ctrl.kd=10,20 [--variant V]`` runs the
Cartesian product of the values (each point a ``--set`` override; vector values as
``--grid "pos.T1=[[2,2,2,1,1,1],[6,6,6,3,3,3]]"``) on ``--workers`` processes and writes ``sweep.csv`` (one row per point: the values, the metrics, the real-time factor and
any error) next to one result folder per point.
"""

from __future__ import annotations

import csv
import itertools
from pathlib import Path

import yaml

from .batch import Job, run_jobs
from .errors import CosimError


def parse_grid(items: list[str]) -> list[tuple[str, list]]:
    """``comp.var=1,2,3`` -> ('comp.var', [1, 2, 3]); values read as YAML scalars."""
    out = []
    for item in items:
        if "=" not in item or "." not in item.split("=", 1)[0]:
            raise CosimError(f"--grid {item}: expected component.variable=v1,v2,...")
        key, values = item.split("=", 1)
        try:
            if values.lstrip().startswith("["):  # a YAML list: its items may be lists too
                parsed = yaml.safe_load(values)
                if not isinstance(parsed, list):
                    raise yaml.YAMLError
            else:
                parsed = [yaml.safe_load(v) for v in values.split(",") if v.strip()]
        except yaml.YAMLError:
            raise CosimError(f"--grid {item}: cannot read the values (v1,v2,... or a YAML "
                             "list such as [[1, 2], [3, 4]])") from None
        if not parsed:
            raise CosimError(f"--grid {item}: no values")
        out.append((key.strip(), parsed))
    return out


def sweep(scenario: str, grid: list[tuple[str, list]], out_dir: Path, variant: str | None = None,
          sets: list[str] | None = None, workers: int | None = None,
          progress: bool = True) -> list[dict]:
    from .scenario import load_scenario, resolve

    resolve(load_scenario(scenario, variant=variant, sets=sets))  # fail early, in this process
    keys = [k for k, _ in grid]
    points = list(itertools.product(*[v for _, v in grid]))
    jobs = []
    for i, point in enumerate(points):
        point_sets = list(sets or []) + [f"{k}={v}" for k, v in zip(keys, point)]
        jobs.append(Job(str(scenario), variant, point_sets, str(out_dir / f"point{i:04d}"),
                        f"point{i:04d}"))
    results = run_jobs(jobs, workers, progress)
    out_dir.mkdir(parents=True, exist_ok=True)
    metric_names = sorted({m for r in results for m in r["metrics"]})
    with open(out_dir / "sweep.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["point", *keys, *metric_names, "real_time_factor", "error"])
        for r, point in zip(results, points):
            w.writerow([r["label"], *point, *[r["metrics"].get(m) for m in metric_names],
                        r["real_time_factor"], r["error"] or ""])
    for r, point in zip(results, points):
        r["point"] = dict(zip(keys, point))
    return results
