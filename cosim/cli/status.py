"""``cosim status FOLDER``: a running or finished sweep or tuning."""

from __future__ import annotations

from pathlib import Path

from ..errors import UsageError


def run(args) -> int:
    from ..studies.status import watch

    if args.every <= 0:
        raise UsageError(f"--every {args.every}: expected seconds > 0")
    return watch(Path(args.folder), every=args.every, once=not args.follow,
                 out=lambda line: print(line, flush=True))


def register(sub) -> None:
    p = sub.add_parser("status", help="a running or finished sweep or tuning, from another "
                        "terminal: runs and trials done of the planned, by status, rate, time "
                        "to go")
    p.add_argument("folder", help="the study's folder (its --out)")
    p.add_argument("--follow", action="store_true", help="a line every --every s until no "
                    "process works on the study")
    p.add_argument("--every", type=float, default=2.0, help="seconds between lines (--follow)")
    p.set_defaults(func=run)
