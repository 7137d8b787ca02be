"""Which parameter values a sweep runs: grids, random and Latin-hypercube samples, and
Monte-Carlo draws over distributions, all seeded (the same seed gives the same points).

Command-line forms (each a ``--set``-style ``component.variable=...``):

- ``--grid ctrl.kp=100,200,400`` (or a YAML list, ``"pos.T1=[[2,2,2,1,1,1],[6,6,6,3,3,3]]"``):
  the grid is the Cartesian product of every ``--grid``.
- ``--vary ctrl.kp=uniform(100,400)``, ``normal(mean,std)``, ``lognormal(mu,sigma)`` (of the
  underlying normal, as numpy), ``loguniform(lo,hi)``, ``choice(1,2,3)``; with
  ``--samples N --sampler random|lhs``. ``random`` draws each point independently
  (Monte-Carlo); ``lhs`` stratifies every parameter into N equal-probability bins (one point
  per bin, bins paired at random) and maps them through the inverse CDF, so N points cover
  each marginal evenly.
- ``--vary`` and ``--grid`` together: every sample is run at every grid point.

A repeated key is an error; a value that is not a number where a number is needed is an
error; both are reported before any run, in one line.
"""

from __future__ import annotations

import itertools
import math
import re
from dataclasses import dataclass
from statistics import NormalDist

import numpy as np
import yaml

from .errors import InputError

DISTRIBUTIONS = ("uniform", "loguniform", "normal", "lognormal", "choice")
_CALL = re.compile(r"^\s*([a-z]+)\s*\((.*)\)\s*$", re.S)


@dataclass(frozen=True)
class Distribution:
    kind: str
    args: tuple

    def ppf(self, u: np.ndarray) -> list:
        """Values at the probabilities u in (0, 1) (the inverse CDF)."""
        k, a = self.kind, self.args
        if k == "uniform":
            return [float(a[0] + (a[1] - a[0]) * x) for x in u]
        if k == "loguniform":
            lo, hi = math.log(a[0]), math.log(a[1])
            return [float(math.exp(lo + (hi - lo) * x)) for x in u]
        if k == "normal":
            nd = NormalDist(a[0], a[1])
            return [float(nd.inv_cdf(x)) for x in u]
        if k == "lognormal":
            nd = NormalDist(a[0], a[1])
            return [float(math.exp(nd.inv_cdf(x))) for x in u]
        n = len(a)  # choice: equal probabilities
        return [a[min(n - 1, int(x * n))] for x in u]


def _key(item: str, flag: str) -> tuple[str, str]:
    if "=" not in item or "." not in item.split("=", 1)[0]:
        raise InputError(f"{flag} {item}: expected component.variable=...")
    key, rest = item.split("=", 1)
    return key.strip(), rest


def _no_repeats(keys: list[str], flag: str) -> None:
    seen = set()
    for k in keys:
        if k in seen:
            raise InputError(f"{flag} {k}: given twice (give each parameter once)")
        seen.add(k)


def parse_grid(items: list[str]) -> list[tuple[str, list]]:
    """``comp.var=1,2,3`` -> ('comp.var', [1, 2, 3]); values read as YAML scalars."""
    out = []
    for item in items:
        key, values = _key(item, "--grid")
        try:
            if values.lstrip().startswith("["):  # a YAML list: its items may be lists too
                parsed = yaml.safe_load(values)
                if not isinstance(parsed, list):
                    raise yaml.YAMLError
            else:
                parsed = [yaml.safe_load(v) for v in values.split(",") if v.strip()]
        except yaml.YAMLError:
            raise InputError(f"--grid {item}: cannot read the values (v1,v2,... or a YAML "
                             "list such as [[1, 2], [3, 4]])") from None
        if not parsed:
            raise InputError(f"--grid {item}: no values")
        for v in parsed:
            if not _plain_value(v):
                raise InputError(f"--grid {item}: {v!r} is not a number, a boolean or a list "
                                 "of numbers")
        out.append((key, parsed))
    _no_repeats([k for k, _ in out], "--grid")
    return out


def _plain_value(v) -> bool:
    if isinstance(v, list):
        return all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)
    return isinstance(v, (int, float, bool, str))


def parse_distribution(text: str, where: str) -> Distribution:
    m = _CALL.match(str(text))
    if not m or m.group(1) not in DISTRIBUTIONS:
        raise InputError(f"{where}: expected one of {', '.join(d + '(...)' for d in DISTRIBUTIONS)}"
                         f", got {text!r}")
    kind, body = m.group(1), m.group(2)
    try:
        args = yaml.safe_load(f"[{body}]")
    except yaml.YAMLError:
        raise InputError(f"{where}: cannot read the arguments of {kind}(...)") from None
    if kind == "choice":
        if not args:
            raise InputError(f"{where}: choice(...) needs at least one value")
        return Distribution(kind, tuple(args))
    if len(args) != 2 or not all(isinstance(x, (int, float)) and not isinstance(x, bool)
                                 for x in args):
        raise InputError(f"{where}: {kind}(a, b) takes two numbers")
    a, b = float(args[0]), float(args[1])
    if kind in ("uniform", "loguniform") and not a < b:
        raise InputError(f"{where}: {kind}(low, high) needs low < high")
    if kind == "loguniform" and a <= 0:
        raise InputError(f"{where}: loguniform(low, high) needs low > 0")
    if kind in ("normal", "lognormal") and b <= 0:
        raise InputError(f"{where}: {kind}(mean, std) needs std > 0")
    return Distribution(kind, (a, b))


def parse_vary(items: list[str]) -> list[tuple[str, Distribution]]:
    out = []
    for item in items:
        key, body = _key(item, "--vary")
        out.append((key, parse_distribution(body, f"--vary {item}")))
    _no_repeats([k for k, _ in out], "--vary")
    return out


def unit_samples(n: int, d: int, method: str, seed: int) -> np.ndarray:
    """n points in (0, 1)^d: independent uniforms, or a Latin hypercube."""
    rng = np.random.default_rng(seed)
    if method == "random":
        return rng.random((n, d))
    if method == "lhs":
        # bin i of n holds one point, placed uniformly inside it; each column shuffled alone
        u = (np.arange(n)[:, None] + rng.random((n, d))) / n
        for j in range(d):
            u[:, j] = u[rng.permutation(n), j]
        return u
    raise InputError(f"--sampler {method}: expected random or lhs")


def points(grid: list[tuple[str, list]], vary: list[tuple[str, Distribution]],
           samples: int | None, method: str = "random", seed: int = 0) -> list[dict]:
    """Every point of the study, in a fixed order: {key: value}."""
    keys = [k for k, _ in grid]
    overlap = set(keys) & {k for k, _ in vary}
    if overlap:
        raise InputError(f"{sorted(overlap)[0]}: given both as --grid and as --vary")
    grid_points = [dict(zip(keys, p)) for p in itertools.product(*[v for _, v in grid])]
    if not vary:
        return grid_points
    if not samples or samples < 1:
        raise InputError("--vary needs --samples N (N >= 1)")
    u = unit_samples(samples, len(vary), method, seed)
    drawn = [dist.ppf(u[:, j]) for j, (_, dist) in enumerate(vary)]
    sample_points = [{k: drawn[j][i] for j, (k, _) in enumerate(vary)} for i in range(samples)]
    return [{**g, **s} for g in grid_points for s in sample_points]
