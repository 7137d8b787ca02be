"""``cosim run SCENARIO``: run a scenario, all its variants or one, and print what they gave."""

from __future__ import annotations

import signal
import sys
from pathlib import Path

from ..errors import CosimError
from .common import add_set, print_summary


def run(args) -> int:
    """Exit 0: every run finished; 1: some run failed (the others still ran); 2: a scenario
    or --out problem, before anything ran; 130: Ctrl-C, 143: SIGTERM (the interrupted run is
    written)."""
    from ..run_files import RunInterrupted, run_file

    signum = None
    try:
        outcomes = run_file(args.scenario, variant=args.variant, sets=args.set,
                            out_dir=Path(args.out) if args.out else None,
                            progress=not args.no_progress, force=args.force)
    except RunInterrupted as e:
        outcomes, signum = e.outcomes, e.signum
    from ..run_files import base_twin
    from ..scenario import load_scenario

    try:
        scenario = load_scenario(args.scenario, sets=args.set)
    except CosimError:  # an SSP package read once already: the table alone
        scenario = None
    print_summary(outcomes, scenario)
    twin = None if args.variant or scenario is None else base_twin(args.scenario, args.set)
    if twin:
        print(f"(the scenario as written is variant {twin}: run once, not also as base)")
    out = outcomes[0].out_dir if len(outcomes) == 1 and not outcomes[0].variant \
        else outcomes[0].out_dir.parent
    print(f"results: {out}")
    failed = [o for o in outcomes if o.stats.error]
    for o in failed:
        label = f"{o.variant}: " if o.variant else ""
        print(f"error: {label}{o.stats.error} (results up to t = {o.stats.sim_time_s:g} s "
              f"written to {o.out_dir})", file=sys.stderr)
    if outcomes[-1].interrupted:
        o = outcomes[-1]
        print(f"interrupted at t = {o.stats.sim_time_s:g} s; what was recorded is written to "
              f"{o.out_dir}", file=sys.stderr)
        return 128 + int(signum or signal.SIGINT)
    return 1 if failed else 0


def register(sub) -> None:
    p = sub.add_parser("run", help="run a scenario (as written and all its variants, or one)")
    p.add_argument("scenario", help="scenario YAML file or SSP 1.0 package (.ssp)")
    p.add_argument("--variant", help="run only this variant ('base': the scenario as written)")
    add_set(p)
    p.add_argument("--out", help="output folder (default: results/<name>-<time>)")
    p.add_argument("--force", action="store_true",
                   help="write into an --out that holds another scenario's results")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)
