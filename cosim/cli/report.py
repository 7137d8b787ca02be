"""``cosim report paper``: the paper's experiments and their report (cosim/apps/paper/)."""

from __future__ import annotations

import sys
from pathlib import Path


def run(args) -> int:
    from ..apps.paper.report import report_paper
    from ..outputs import check_out_dir

    check_out_dir(args.out)
    rep = report_paper(Path(args.out), workers=args.workers, progress=not args.no_progress)
    for c in rep.checks + ([rep.speed] if rep.speed else []):
        print(f"{c.verdict:8s} {c.requirement}: {c.detail}")
    for e in rep.errors:
        print(f"error: {e}", file=sys.stderr)
    if rep.interrupted:
        print(f"interrupted: partial report of the runs that finished: {rep.paper_md}",
              file=sys.stderr)
    print(f"report: {rep.paper_md} ({rep.wall_time_s:.1f} s)")
    return rep.exit_code


def register(sub) -> None:
    p = sub.add_parser("report", help="run the paper's experiments and write a report with "
                        "tables, shape checks and figures")
    p.add_argument("which", choices=["paper"], help="which report (only: paper)")
    p.add_argument("--out", default="reports/paper", help="output folder (default: %(default)s)")
    p.add_argument("--workers", type=int, default=2, help="processes (default: %(default)s)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)
