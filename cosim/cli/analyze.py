"""``cosim analyze SCENARIO``: the loop analysis (an application: cosim/apps/analysis/)."""

from __future__ import annotations

from pathlib import Path

from ..errors import CosimError
from .common import add_set


def run(args) -> int:
    import json
    import warnings

    from ..apps import analysis

    from ..scenario import load_scenario, resolve

    if args.st_amplitude <= 0:
        from ..studies.errors import InputError

        raise InputError(f"--st-amplitude {args.st_amplitude}: expected a positive number "
                         "(rad/s)")
    with warnings.catch_warnings():  # python-control's numerical notes are not the user's
        warnings.simplefilter("ignore")
        resolved = resolve(load_scenario(args.scenario, variant=args.variant, sets=args.set))
        try:
            res = analysis.analyze_resolved(resolved, st_amplitude=args.st_amplitude)
        except analysis.AnalysisError as e:
            raise CosimError(str(e)) from None
        for line in analysis.summary_lines(res):
            print(line)
        ok, why = res.ok(args.pm_limit)
        print(f"pre-check (phase margin >= {args.pm_limit:g} deg): "
              f"{'PASS' if ok else 'REJECT'}: {why}")
        if args.out:
            out = Path(args.out)
            files = analysis.plots(res, out)
            (out / "analysis.json").write_text(json.dumps(analysis.as_dict(res), indent=2)
                                               + "\n")
            print(f"written: {', '.join(str(f) for f in files)}, {out / 'analysis.json'}")
    return 0


def register(sub) -> None:
    p = sub.add_parser("analyze", help="linearised discrete loops of a scenario: stability, "
                       "gain/phase/delay margins, Bode and step plots")
    p.add_argument("scenario", help="scenario YAML file")
    p.add_argument("--variant", help="analyse this variant")
    add_set(p, "override a value (repeatable)")
    p.add_argument("--st-amplitude", type=float, default=1e-3, metavar="RAD_S",
                   help="amplitude of S at which the super-twisting terms are linearised "
                   "(default 1e-3 rad/s)")
    p.add_argument("--pm-limit", type=float, default=30.0, metavar="DEG",
                   help="phase margin the pre-check asks of the force loop (default 30)")
    p.add_argument("--out", help="folder for bode.png, step.png and analysis.json")
    p.set_defaults(func=run)
