"""Batches of independent runs: a :class:`Job` is one scenario run (file, variant, ``--set``
overrides, output folder); :func:`run_jobs` runs a list of them and returns one picklable
summary per job, in the order given. The sweep and the paper report both run through here, so
that another executor (a cluster) is one change in one place.
"""

from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path

from .errors import CosimError


@dataclass
class Job:
    scenario: str
    variant: str | None
    sets: list[str]
    out_dir: str
    label: str


def run_job(job: Job) -> dict:
    """One run; returns a picklable summary (errors included, never raised)."""
    from .runner import run_one

    try:
        o = run_one(job.scenario, job.variant, job.sets, Path(job.out_dir))
        return {"label": job.label, "metrics": o.metrics, "error": o.stats.error,
                "real_time_factor": o.stats.as_dict()["real_time_factor"]}
    except CosimError as e:
        return {"label": job.label, "metrics": {}, "error": str(e), "real_time_factor": None}


def run_jobs(jobs: list[Job], workers: int | None = None, progress: bool = True) -> list[dict]:
    """Run jobs on a process pool (in this process when one worker); results in the order
    of ``jobs``."""
    workers = max(1, min(workers or os.cpu_count() or 1, len(jobs)))
    results: dict[str, dict] = {}
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(jobs), unit="run", desc="runs")
    if workers == 1:
        for j in jobs:
            results[j.label] = run_job(j)
            if bar is not None:
                bar.update(1)
    else:
        with ProcessPoolExecutor(max_workers=workers) as pool:
            futures = {pool.submit(run_job, j): j for j in jobs}
            for f in as_completed(futures):
                results[futures[f].label] = f.result()
                if bar is not None:
                    bar.update(1)
    if bar is not None:
        bar.close()
    return [results[j.label] for j in jobs]
