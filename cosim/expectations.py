"""What a scenario's variants should give (its ``expect:`` section) and whether a run did.

    expect:
      - {variants: "proposed_*", check: "settle_time_sensor200Hz_s <= 4.0",
         paper: "within 4 s", known: "at 0.5 and 1 m/s the probe's vortex shedding ..."}

Each item applies to the variants its glob patterns match (``*`` by default; ``base`` is the
scenario as written). ``check`` is an expression over the run's scalar metrics
(:mod:`cosim.studies.expressions`); ``paper`` is the paper's number it stands for, ``known``
why this model does not meet it, where that is a measured finding. ``cosim run`` prints one
verdict line per variant from these.
"""

from __future__ import annotations

import fnmatch
import math
from dataclasses import dataclass

from .studies.expressions import Expression


@dataclass
class Verdict:
    check: str
    passed: bool | None  # None: a metric it needs is null (the run did not reach it)
    values: dict[str, float | None]
    paper: str | None
    known: str | None


def applies(item: dict, variant: str | None) -> bool:
    name = variant or "base"
    return any(fnmatch.fnmatchcase(name, pat) for pat in item["variants"])


def problems(scenario) -> list[tuple[object, str]]:
    """(place, what) of each item that names no metric of the scenario or matches no run."""
    scalar = {n for n, b in scenario.metrics.items() if "windows" not in b}
    runs = list(scenario.variants) or ["base"]
    out = []
    for i, item in enumerate(scenario.expect):
        where = f"expect[{i + 1}]"
        try:
            names = Expression(item["check"], f"{where}.check").names
        except Exception as e:  # InputError: a malformed expression, said in its own words
            out.append((item["pos"], str(e)))
            continue
        for n in names:
            if n not in scalar:
                out.append((item["pos"], f"{where}.check: {n!r} is not a scalar metric of the "
                                         f"scenario (its metrics: {', '.join(sorted(scalar))})"))
        if not any(applies(item, v) for v in runs + ["base"]):
            out.append((item["pos"], f"{where}.variants {item['variants']} match no variant "
                                     f"(variants: {', '.join(runs)})"))
    return out


def judge(scenario, variant: str | None, metrics: dict) -> list[Verdict]:
    """The verdict of every item that applies to ``variant``, on its metrics."""
    out = []
    for item in scenario.expect:
        if not applies(item, variant):
            continue
        expr = Expression(item["check"], "check")
        env = {n: metrics.get(n) for n in expr.names}
        ok = None
        if all(isinstance(v, (int, float)) and math.isfinite(v) for v in env.values()):
            ok = bool(expr.evaluate(env))
        out.append(Verdict(item["check"], ok, env, item["paper"], item["known"]))
    return out


def line(verdicts: list[Verdict]) -> str:
    """'meets all 5 targets' or 'FAIL: check (value; paper: ...; known: ...)' for the failures."""
    if not verdicts:
        return ""
    bad = [v for v in verdicts if v.passed is not True]
    if not bad:
        return "meets its target" if len(verdicts) == 1 else f"meets all {len(verdicts)} targets"
    parts = []
    for v in bad:
        got = ", ".join(f"{k} = {_num(x)}" for k, x in v.values.items())
        extra = "; ".join(x for x in (f"paper: {v.paper}" if v.paper else "",
                                      f"known: {v.known}" if v.known else "") if x)
        parts.append(f"{v.check} fails ({got}" + (f"; {extra})" if extra else ")"))
    return f"FAIL {len(bad)} of {len(verdicts)}: " + " | ".join(parts)


def _num(x) -> str:
    if x is None:
        return "none"
    return f"{x:.3g}" if isinstance(x, float) else str(x)
