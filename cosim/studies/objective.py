"""A tuning objective and its constraints, written over a run's metrics, and their values
over the several runs (cases x seeds) of one candidate.

- ``objective: settle_time_sensor200Hz_s + 0.05 * peak_force_true_N`` is evaluated on each run's metrics;
  ``name[i]`` is the i-th window (from 1) of a metric given ``windows`` (a path's segments);
  ``aggregate: mean`` averages it over the runs, ``worst`` takes the largest (minimised).
- ``constraints: [contact_losses == 0, peak_force_true_N <= 13]`` must hold on every run; their
  violation (0 when met, see :meth:`.Expression.violation`) is the largest over the runs.
- A run that failed, was stopped by the stop condition, or has a metric the expressions need
  as null makes the candidate fail (it cannot be scored, and such gains are not wanted),
  unless ``missing`` gives that metric a value for null (a settle time that never came:
  the run's length).
- ``pass`` (optional): an expression that says whether one run is good enough, for pass
  rates (validation, Monte-Carlo).
- A tuning whose cases score differently (a case of another scenario, with its own metrics)
  has one :class:`Objective` per case in :class:`CaseObjectives`: each run is valued by its
  case's objective, ``aggregate`` then goes over all runs as above, and each distinct
  constraint (in order of first appearance) is violated by its worst run among the cases that
  have it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from .errors import InputError
from .expressions import Expression

AGGREGATES = ("mean", "worst")


def metric_element(name: str) -> tuple[str, int | None]:
    """``force_rms_error_N[2]`` -> ("force_rms_error_N", 2): the second window of a metric
    given ``windows`` (e.g. a path's second segment); a plain name -> (name, None)."""
    if name.endswith("]") and "[" in name:
        base, _, idx = name[:-1].rpartition("[")
        if idx.isdigit():
            return base, int(idx)
    return name, None


@dataclass
class Score:
    value: float | None  # None: the candidate failed
    violations: list[float] = field(default_factory=list)
    failed: str | None = None  # why it could not be scored
    per_run: list[float | None] = field(default_factory=list)

    @property
    def feasible(self) -> bool:
        return self.failed is None and all(v <= 0 for v in self.violations)


class Objective:
    def __init__(self, objective: str, constraints: list[str] | None = None,
                 aggregate: str = "mean", passes: str | None = None,
                 missing: dict[str, float] | None = None):
        if aggregate not in AGGREGATES:
            raise InputError(f"aggregate {aggregate!r}: expected mean or worst")
        self.expr = Expression(objective, "objective")
        self.constraints = [Expression(c, "constraint") for c in (constraints or [])]
        self.aggregate = aggregate
        self.passes = Expression(passes, "pass") if passes else None
        self.missing = dict(missing or {})  # metric -> value when null (never settled: T)

    @property
    def metric_names(self) -> set[str]:
        names = set(self.expr.names)
        for c in self.constraints + ([self.passes] if self.passes else []):
            names |= set(c.names)
        return names

    def check_metrics(self, available: set[str]) -> None:
        missing = sorted(n for n in self.metric_names if metric_element(n)[0] not in available)
        if missing:
            raise InputError(f"objective/constraints name {', '.join(missing)}: not a metric of "
                             f"the scenario (metrics: {', '.join(sorted(available))})")

    def _env(self, metrics: dict | None):
        if not metrics:
            return None
        env = {}
        for n in self.metric_names:
            base, index = metric_element(n)
            v = metrics.get(base)
            if index is not None:  # one window of a per-window metric, counted from 1
                v = v[index - 1] if isinstance(v, list) and 1 <= index <= len(v) else None
            if v is None and n in self.missing:
                v = self.missing[n]
            if v is None or isinstance(v, list) or not math.isfinite(float(v)):
                return None
            env[n] = float(v)
        return env

    def run_value(self, result: dict) -> float | None:
        env = self._env(result.get("metrics")) if result.get("status") == "ok" else None
        return None if env is None else float(self.expr.evaluate(env))

    def run_passes(self, result: dict) -> bool:
        if self.passes is None or result.get("status") != "ok":
            return False
        env = self._env(result.get("metrics"))
        return env is not None and bool(self.passes.evaluate(env))

    def score(self, results: list[dict]) -> Score:
        return CaseObjectives({"": self}, self.aggregate).score(results)


def case_of(label: str) -> str:
    """The case of a tuning run from its label ``<trial>/<case>/r<i>``."""
    parts = label.split("/")
    return parts[-2] if len(parts) >= 3 else ""


class CaseObjectives:
    """The scoring of a tuning whose cases may each have their own :class:`Objective`; with
    one shared by every case it scores exactly as that Objective does."""

    def __init__(self, by_case: dict[str, Objective], aggregate: str = "mean"):
        if aggregate not in AGGREGATES:
            raise InputError(f"aggregate {aggregate!r}: expected mean or worst")
        self.by_case = dict(by_case)
        self.aggregate = aggregate
        self.constraint_texts: list[str] = []
        for o in self.by_case.values():
            for c in o.constraints:
                if c.text not in self.constraint_texts:
                    self.constraint_texts.append(c.text)
        first = next(iter(self.by_case.values()))
        self.expr = first.expr  # the first case's objective (the report's default axes)
        self.passes = next((o.passes for o in self.by_case.values() if o.passes), None)

    @property
    def metric_names(self) -> set[str]:
        return set().union(*(o.metric_names for o in self.by_case.values()))

    @property
    def uniform(self) -> bool:
        """Every case scored by the same texts (a study without per-case scoring)."""
        keys = {(o.expr.text, tuple(c.text for c in o.constraints),
                 o.passes.text if o.passes else None, tuple(sorted(o.missing.items())))
                for o in self.by_case.values()}
        return len(keys) == 1

    def _of(self, result: dict) -> Objective:
        return self.by_case.get(case_of(result.get("label", "")),
                                next(iter(self.by_case.values())))

    def run_value(self, result: dict) -> float | None:
        return self._of(result).run_value(result)

    def run_passes(self, result: dict) -> bool:
        return self._of(result).run_passes(result)

    def score(self, results: list[dict]) -> Score:
        per_run = [self.run_value(r) for r in results]
        bad = [r for r, v in zip(results, per_run) if v is None]
        if bad:
            r = bad[0]
            why = r.get("ended_by") or r.get("error") or "a metric it needs is null"
            return Score(None, failed=f"{r['label']}: {r['status']}: {why}", per_run=per_run)
        value = max(per_run) if self.aggregate == "worst" else sum(per_run) / len(per_run)
        viol = []
        for text in self.constraint_texts:
            worst = 0.0
            for r in results:
                o = self._of(r)
                for c in o.constraints:
                    if c.text == text:
                        worst = max(worst, c.violation(o._env(r["metrics"])))
            viol.append(worst)
        return Score(value, viol, per_run=per_run)
