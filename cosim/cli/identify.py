"""``cosim identify SPEC``: fit plant parameters to recorded runs, validate on held-out runs,
write identified.json and report.md (docs/identification.md)."""

from __future__ import annotations

import sys
from pathlib import Path


def run(args) -> int:
    from ..identify.workflow import identify

    found = identify(args.spec, out=args.out, workers=args.workers, trials=args.trials)
    res = found.result
    for i, p in enumerate(found.params):
        print(f"{p.label:<16} {res.theta[i]:.6g}  [{res.low95[i]:.6g}, {res.high95[i]:.6g}]"
              f"{' (scale)' if p.scale else ''}")
    for w in res.warnings:
        print(f"warning: {w}", file=sys.stderr)
    for c in found.checks:
        worst = {lab: {k: v["worst"] for k, v in c[lab].items()}
                 for lab in ("nominal", "identified")}
        print(f"{c['kind']} {Path(c['log']).parent.name}: NRMSE identified "
              + ", ".join(f"{k} {100 * v:.3g} %" for k, v in worst["identified"].items())
              + "; nominal "
              + ", ".join(f"{k} {100 * v:.3g} %" for k, v in worst["nominal"].items()))
    print(f"identified in {res.wall_time_s:.1f} s ({res.evaluations} replays); "
          f"report: {found.report}")
    return 0


def register(sub) -> None:
    p = sub.add_parser("identify", help="fit plant parameters to recorded runs (open-loop "
                       "replay into the FMU, least squares from a CMA-ES start, intervals, "
                       "held-out validation)")
    p.add_argument("spec", type=Path, help="identification file (docs/identification.md)")
    p.add_argument("--out", type=Path, default=None,
                   help="results folder (default results/identify-<spec name>)")
    p.add_argument("--workers", type=int, default=None,
                   help="Dask worker processes (default: the file's, else one per core; 1: "
                   "everything in this process)")
    p.add_argument("--trials", type=int, default=None,
                   help="CMA-ES trials of the global start (default: the file's; 0: none)")
    p.set_defaults(func=run)
