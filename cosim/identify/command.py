"""``cosim identify SPEC``: fit the file's parameters to its logs, predict its held-out logs
with the nominal and the identified plant, write identified.json and report.md."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def add_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser(
        "identify", help="fit plant parameters to recorded runs (open-loop replay into the "
        "FMU, least squares from a CMA-ES start, intervals, held-out validation)")
    p.add_argument("spec", type=Path, help="identification file (docs/identification.md)")
    p.add_argument("--out", type=Path, default=None,
                   help="results folder (default results/identify-<spec name>)")
    p.add_argument("--workers", type=int, default=None,
                   help="Dask worker processes (default: the file's, else one per core; 1: "
                   "everything in this process)")
    p.add_argument("--trials", type=int, default=None,
                   help="CMA-ES trials of the global start (default: the file's; 0: none)")
    p.set_defaults(func=run)
    return p


def run(args) -> int:
    import os

    from ..studies.errors import InputError
    from .fit import fit
    from .problem import Problem
    from .report import result_dict, write_report
    from .spec import load_spec
    from .validation import nominal_theta, per_signal, predict

    spec = load_spec(args.spec)
    if args.trials is not None:
        if args.trials < 0:
            raise InputError(f"--trials {args.trials}: expected a whole number >= 0")
        spec.trials = args.trials
    workers = args.workers or spec.workers or (os.cpu_count() or 1)
    if workers < 1:
        raise InputError(f"--workers {workers}: expected a whole number >= 1")
    out = args.out or Path("results") / f"identify-{args.spec.stem}"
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
        from .logs import read_log

        for kind, paths in (("fit", spec.logs), ("held out", spec.validate)):
            for path in paths:
                log = read_log(path)
                preds = [predict(problem, log, nominal, "nominal"),
                         predict(problem, log, res.theta, "identified")]
                title = f"{kind}: {path.parent.name}/{path.name}"
                runs.append((title, preds))
                checks.append({"log": str(path), "kind": kind,
                               **{p.label: per_signal(problem, p) for p in preds}})
        summary = result_dict(problem, res, checks, spec.component)
        report = write_report(out, problem, res, runs, summary)
    finally:
        problem.close()
    for i, p in enumerate(problem.params):
        print(f"{p.label:<16} {res.theta[i]:.6g}  [{res.low95[i]:.6g}, {res.high95[i]:.6g}]"
              f"{' (scale)' if p.scale else ''}")
    for w in res.warnings:
        print(f"warning: {w}", file=sys.stderr)
    for c in checks:
        worst = {lab: {k: v["worst"] for k, v in c[lab].items()} for lab in ("nominal",
                                                                             "identified")}
        print(f"{c['kind']} {Path(c['log']).parent.name}: NRMSE identified " +
              ", ".join(f"{k} {100 * v:.3g} %" for k, v in worst["identified"].items()) +
              "; nominal " + ", ".join(f"{k} {100 * v:.3g} %" for k, v in worst["nominal"].items()))
    print(f"identified in {res.wall_time_s:.1f} s ({res.evaluations} replays); report: {report}")
    return 0
