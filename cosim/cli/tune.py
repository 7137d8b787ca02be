"""``cosim tune STUDY``: gain tuning with Optuna on Dask, validation, tune.md."""

from __future__ import annotations

import sys
from pathlib import Path

from .common import add_cluster_arguments, add_study_folder, fmt


def run(args) -> int:
    from ..studies import spec as study_spec
    from ..studies.errors import InputError
    from ..studies.tune import default_folder, tune

    if args.workers is not None and args.workers < 1:
        raise InputError(f"--workers {args.workers}: expected a whole number >= 1")
    if args.trials is not None and args.trials < 1:
        raise InputError(f"--trials {args.trials}: expected a whole number >= 1")
    sp = study_spec.load_tune(args.study)
    out = Path(args.out) if args.out else default_folder(sp)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out}: is a file; expected a folder")
    try:
        res = tune(sp, out, trials=args.trials, workers=args.workers, scheduler=args.scheduler,
                   sampler=args.sampler, progress=not args.no_progress,
                   validate=not args.no_validation, force=args.force)
    except KeyboardInterrupt:
        print(f"interrupted: the study and the finished runs are kept in {out}; run the same "
              "command to go on", file=sys.stderr)
        raise
    print(f"{res.n_trials} trials: {res.n_complete} complete, {res.n_failed} failed, "
          f"{res.n_rejected} rejected by the loop pre-check before simulating"
          + (f" ({res.n_interrupted} interrupted ones asked again, not counted)"
             if res.n_interrupted else ""))
    if res.best:
        b = res.best
        print(f"best: trial {b['number']}, training score {fmt(b['score'])}"
              + ("" if b["feasible"] else " (violates a constraint: no trial met all)"))
        for k, v in b["values"].items():
            print(f"  {k} = {fmt(v)}")
    for name, v in res.validation.items():
        pr = v["pass_rate"]
        print(f"validation ({name}): score {fmt(v['score'])}"
              + ("" if pr is None else f", pass rate {100 * pr:.0f} %")
              + (f", failed: {v['failed']}" if v["failed"] else ""))
    print(f"report: {res.report}" + (f"; best gains: {', '.join(str(f) for f in res.files)}"
                                     if res.files else ""))
    return 0 if res.best else 1


def register(sub) -> None:
    p = sub.add_parser("tune", help="tune gains with Optuna (TPE or CMA-ES) on Dask: loop "
                       "pre-check, objective over cases and seeds, validation, tune.md")
    p.add_argument("study", help="study file (YAML: scenario, parameters, cases, seeds, "
                   "objective, constraints; see cosim/studies/spec.py)")
    p.add_argument("--trials", type=int, help="total trials of the study (default: the file's)")
    p.add_argument("--sampler", choices=["tpe", "cmaes"], help="override the file's sampler")
    add_cluster_arguments(p)
    add_study_folder(p, "results/<file>-tune-<hash>; the same folder resumes")
    p.add_argument("--no-validation", action="store_true",
                   help="skip the held-out validation runs")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)
