"""Batches of independent runs given as files: a :class:`Job` is one scenario run (file,
variant, ``--set`` overrides, output folder); :func:`run_jobs` runs a list of them on the Dask
executor and returns one summary dict per job, in the order given (keys ``label``,
``metrics``, ``error``, ``real_time_factor``; plus ``status``, ``wall_time_s``, ``worker``).
Each job's folder gets ``run.json`` and ``recording.npz`` (and ``recording.csv`` when
``Job.csv``). The paper report runs through here.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from ..errors import CosimError
from .executor import Executor
from .prepare import Prepared, prepare
from .worker_run import write_files


@dataclass
class Job:
    scenario: str
    variant: str | None
    sets: list[str]
    out_dir: str
    label: str
    csv: bool = False  # also write recording.csv (the report does not need it)


class BatchInterrupted(KeyboardInterrupt):
    """Ctrl-C during :func:`run_jobs`: queued runs were cancelled; ``results`` holds one summary
    per job in order, the unfinished ones with status ``interrupted``. A KeyboardInterrupt, so
    a caller that does not look at the results still stops."""

    def __init__(self, results: list[dict]):
        super().__init__("interrupted")
        self.results = results


def _summary(job: Job, result: dict) -> dict:
    return {"label": job.label, "metrics": result.get("metrics") or {},
            "error": result.get("error"), "real_time_factor": result.get("real_time_factor"),
            "status": result.get("status"), "wall_time_s": result.get("wall_time_s"),
            "worker": result.get("worker")}


def run_jobs(jobs: list[Job], workers: int | None = None, progress: bool = True,
             scheduler: str | None = None) -> list[dict]:
    """Run jobs on Dask (an embedded cluster of ``workers`` processes, or ``scheduler``);
    results in the order of ``jobs``. A job whose scenario cannot be loaded gets its error."""
    results: dict[str, dict] = {}
    specs, by_key = [], {}
    fmu_files: dict = {}
    prepared: dict[tuple, Prepared] = {}
    for j in jobs:
        try:
            group = (str(Path(j.scenario).resolve()), tuple(j.sets))
            prep = prepared.get(group)
            prep = prepare(j.scenario, j.variant, j.sets) if prep is None \
                else prep.for_variant(j.variant)
            prepared[group] = prep
        except CosimError as e:
            msg = "; ".join(getattr(e, "problems", None) or [str(e)])
            results[j.label] = {"label": j.label, "metrics": {}, "error": msg,
                                "real_time_factor": None, "status": "failed"}
            continue
        spec = prep.spec(j.label, {})
        spec.write_csv = j.csv
        specs.append(spec)
        by_key[spec.label] = j
        fmu_files.update(prep.fmu_files)

    def done(result: dict) -> None:
        job = by_key[result["label"]]
        write_files(Path(job.out_dir), result.get("files") or {})
        results[job.label] = _summary(job, result)

    if specs:
        n = max(1, min(workers or os.cpu_count() or 1, len(specs)))
        try:
            with Executor(scheduler, n) as ex:
                ex.run(specs, fmu_files, done, progress=progress)
        except KeyboardInterrupt:  # the executor cancelled the queue; finished runs are written
            raise BatchInterrupted([results.get(j.label) or {
                "label": j.label, "metrics": {}, "error": "not run: interrupted (Ctrl-C)",
                "real_time_factor": None, "status": "interrupted"} for j in jobs]) from None
    return [results[j.label] for j in jobs]
