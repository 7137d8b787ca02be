"""An identification from its file to its results: fit the file's parameters to its logs,
predict its logs (fitted and held out) with the nominal and the identified plant, and write
identified.json and report.md. ``cosim identify`` and scripts call :func:`identify`."""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

from ..studies.errors import InputError
from .fit import fit
from .logs import read_log
from .problem import Problem
from .report import result_dict, write_report
from .spec import load_spec
from .validation import nominal_theta, per_signal, predict


@dataclass
class Identification:
    """What :func:`identify` found: the fit, its parameters, the NRMSE of every log."""

    result: object        # the fit's result: theta, 95 % intervals, correlations, warnings
    params: list          # the fitted parameters (Problem.params), in theta's order
    checks: list[dict]    # per log: its kind ("fit" / "held out") and NRMSE per signal
    report: Path          # report.md


def identify(spec_path: Path, out: Path | None = None, workers: int | None = None,
             trials: int | None = None) -> Identification:
    """Run the identification file at ``spec_path``; results into ``out`` (default
    results/identify-<file name>). ``workers`` > 1 runs the global start on that many Dask
    workers; ``trials`` overrides the file's CMA-ES trials (0: no global start)."""
    spec = load_spec(spec_path)
    if trials is not None:
        if trials < 0:
            raise InputError(f"--trials {trials}: expected a whole number >= 0")
        spec.trials = trials
    workers = workers or spec.workers or (os.cpu_count() or 1)
    if workers < 1:
        raise InputError(f"--workers {workers}: expected a whole number >= 1")
    out = out or Path("results") / f"identify-{Path(spec_path).stem}"
    problem = Problem(spec)
    try:
        if workers > 1:
            from ..studies.executor import Executor

            with Executor(workers=workers) as ex:
                res = fit(problem, ex)
        else:
            res = fit(problem)
        nominal = nominal_theta(problem)
        runs, checks = [], []
        for kind, paths in (("fit", spec.logs), ("held out", spec.validate)):
            for path in paths:
                log = read_log(path)
                preds = [predict(problem, log, nominal, "nominal"),
                         predict(problem, log, res.theta, "identified")]
                runs.append((f"{kind}: {path.parent.name}/{path.name}", preds))
                checks.append({"log": str(path), "kind": kind, "replay": preds[0].replay,
                               **{p.label: per_signal(problem, p) for p in preds}})
        summary = result_dict(problem, res, checks, spec.component)
        report = write_report(out, problem, res, runs, summary)
    finally:
        problem.close()
    return Identification(res, list(problem.params), checks, report)
