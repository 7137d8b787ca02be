"""``cosim validate SCENARIO``: every check short of running."""

from __future__ import annotations

from .common import add_set


def run(args) -> int:
    from ..run_files import resolve_all, variants_to_run
    from ..scenario.graph import feedthrough_order

    variants = variants_to_run(args.scenario, args.variant, args.set)
    for v, resolved in zip(variants, resolve_all(args.scenario, variants, args.set)):
        sc = resolved.scenario
        order = feedthrough_order(resolved) if sc.algorithm == "gauss-seidel" \
            else list(resolved.models)
        label = f" variant {v}" if v else ""
        print(f"{args.scenario}{label}: OK ({len(resolved.models)} components, "
              f"{len(resolved.connections)} scalar connections, order {' -> '.join(order)})")
    return 0


def register(sub) -> None:
    p = sub.add_parser("validate", help="check a scenario against its FMUs without running it")
    p.add_argument("scenario", help="scenario YAML file or SSP 1.0 package (.ssp)")
    p.add_argument("--variant", help="check only this variant (default: the scenario as "
                   "written and every variant)")
    add_set(p)
    p.set_defaults(func=run)
