"""The fit (docs/identification.md, "The fit"):

1. an optional global start: Optuna's CMA-ES over the box of every parameter (a discrete one by
   its grid index), the best of its trials and the start;
2. the discrete parameters (a grid, e.g. a delay in whole physics steps) profiled: the
   continuous ones fitted at every grid point from that start, the best point kept (a
   coordinate search, the grid at fixed continuous values, falls into the wrong end of the
   delay-friction valley: both make the drives lag);
3. a bounded least squares (SciPy's trust-region reflective) of the weighted residuals from
   there, with a central secant Jacobian (FD_STEP; the profile's fits use the forward one,
   half the replays, which finds the valley but stops off its floor by O(FD_STEP)).

Replays run in parallel on the studies' Dask executor (the CMA-ES trials, the Jacobian's
columns, one least squares per grid point) or in this process (no executor).

At the optimum, the covariance of the continuous parameters is tau s^2 (J^T J)^-1 (J: the
Jacobian of the weighted residuals; s^2 the residuals' mean square per degree of freedom, at
least 1: the given noise is a floor, a fit worse than the noise widens the intervals; tau the
residuals' integrated autocorrelation time in samples: what the replay does not explain is
correlated in time, and counting every sample as independent would make the intervals too
narrow by sqrt(tau)); the 95 % interval is theta +- 1.96 sqrt(cov_ii), the correlation
cov_ij / sqrt(cov_ii cov_jj). A discrete parameter's interval is the part of its grid whose
profile cost lies within 3.84 tau s^2 (the chi-square's 95 % quantile of one degree of freedom)
of the best.

The linearised interval trusts the cost to be the quadratic the secant Jacobian describes;
the replayed cost is not (encoder quanta, stick-slip): on the bench its floor is flatter than
J^T J says. So each continuous parameter's cost is also sliced (the others held) at
SLICE_SDS linearised standard deviations either side, and its interval widened to where that
slice rises by the same 3.84 tau s^2 (a likelihood-ratio interval; never narrowed). A slice
point below the optimum says the least squares stopped short on the rough floor: it runs once
more from the lowest such point, and the slices are taken again there (a warning if one is
still lower).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from .problem import Problem, residuals_of

#: |correlation| above which two parameters are reported as not told apart by the data
CORRELATION_WARNING = 0.95
#: condition number of J^T J (scaled to unit diagonal) above which the fit is near-singular
CONDITION_WARNING = 1e8
#: step of the forward-difference Jacobian, of each parameter's range: a secant over a few per
#: cent, not a tangent. The replayed residuals are not smooth at small scale (encoder quanta,
#: the friction's stick, the gear's stiffness segments and hysteresis): with a tangent step
#: (1e-3) the Gauss-Newton steps from 1.28 x the gear stiffness crawled by 0.02 per iteration
#: towards 0.7; with this one they reach it in three (docs/identification.md)
FD_STEP = 3e-2
Z95 = 1.959963984540054
CHI2_95_1DOF = 3.841458820694124


class Evaluator:
    """Residual vectors of many thetas: here, or on Dask workers (one replay per task)."""

    def __init__(self, problem: Problem, executor=None):
        self.problem, self.executor, self.calls = problem, executor, 0

    def map(self, thetas: list[np.ndarray]) -> list[np.ndarray]:
        self.calls += len(thetas)
        if self.executor is None or len(thetas) == 1:
            return [self.problem.residuals(t) for t in thetas]
        spec = str(self.problem.spec.file.resolve())
        futures = [self.executor.client.submit(residuals_of, spec, [float(x) for x in t],
                                               pure=False) for t in thetas]
        return self.executor.client.gather(futures)


@dataclass
class FitResult:
    labels: list[str]
    theta: np.ndarray
    low95: np.ndarray
    high95: np.ndarray
    std: np.ndarray                 # nan for a discrete parameter
    correlation: np.ndarray         # continuous parameters (nan rows/cols for discrete ones)
    cost: float                     # sum of squared weighted residuals at the optimum
    cost_start: float
    n_residuals: int
    s2: float                       # mean square per degree of freedom (>= 1 in the intervals)
    condition: float
    tau: float                      # residuals' autocorrelation time, samples
    warnings: list[str] = field(default_factory=list)
    profiles: dict[str, tuple[list[float], list[float]]] = field(default_factory=dict)
    global_start: dict | None = None
    evaluations: int = 0
    wall_time_s: float = 0.0
    slices: dict = field(default_factory=dict)  # label -> {"sd", "rise", "threshold"}


def _cost(r: np.ndarray) -> float:
    return float(np.dot(r, r))


def global_start(problem: Problem, ev: Evaluator, x0: np.ndarray, trials: int,
                 seed: int) -> tuple[np.ndarray, dict]:
    """CMA-ES (Optuna) over the box of every parameter (a discrete one by its grid index);
    trials in batches of the executor's size. Returns the best theta (x0 if no trial beats
    it) and a summary."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    params = problem.params
    # from the box's centre with Optuna's default step: a global start should not depend on
    # the nominal values
    sampler = optuna.samplers.CmaEsSampler(seed=seed, warn_independent_sampling=False)
    study = optuna.create_study(sampler=sampler)
    batch = max(1, ev.executor.n_workers() if ev.executor is not None else 1)
    done, best = 0, (_cost(ev.map([x0])[0]), x0)
    while done < trials:
        n = min(batch, trials - done)
        asked = [study.ask() for _ in range(n)]
        thetas = []
        for tr in asked:
            x = x0.copy()
            for i, p in enumerate(params):
                if p.grid:
                    k = tr.suggest_int(p.label, 0, len(problem.grid_values(i)) - 1)
                    x[i] = problem.grid_values(i)[k]
                else:
                    x[i] = tr.suggest_float(p.label, p.low, p.high)
            thetas.append(x)
        for tr, x, r in zip(asked, thetas, ev.map(thetas)):
            c = _cost(r)
            study.tell(tr, c)
            if c < best[0]:
                best = (c, x)
        done += n
    return best[1], {"trials": trials, "seed": seed, "best_cost": best[0],
                     "best": {p.label: float(best[1][i]) for i, p in enumerate(params)}}


def _jacobian(ev: Evaluator, x: np.ndarray, r0: np.ndarray, cont: list[int],
              problem: Problem, central: bool = False) -> np.ndarray:
    """The secant Jacobian of the residuals over FD_STEP of each parameter's range: forward
    (one replay per column), or central (two, one-sided at a bound). A forward secant is the
    tangent plus half the step times the residuals' curvature: Gauss-Newton with it stops
    where J_fd^T r = 0, off the minimum by O(step) (on the HIL bench: 4e-4 in the mass scale,
    2e-3 in the stiffness scale, while the cost at the truth was 9 % lower); the central
    secant's error is O(step^2)."""
    pts, spans = [], []
    for i in cont:
        p = problem.params[i]
        h = FD_STEP * (p.high - p.low)
        if central:
            up, down = min(x[i] + h, p.high), max(x[i] - h, p.low)
        else:
            up, down = (x[i] + h, x[i]) if x[i] + h <= p.high else (x[i], x[i] - h)
        for v in (up, down):
            xi = x.copy()
            xi[i] = v
            pts.append(xi)
        spans.append(up - down)
    # x itself is r0: not replayed again
    todo = [k for k, y in enumerate(pts) if not np.array_equal(y, x)]
    cols = dict(zip(todo, ev.map([pts[k] for k in todo])))
    res = [cols.get(k, r0) for k in range(len(pts))]
    return np.stack([(res[2 * a] - res[2 * a + 1]) / spans[a] for a in range(len(cont))],
                    axis=1)


#: least-squares iterations at each point of a discrete parameter's grid (enough to find the
#: valley's floor there; the best point is then polished to POLISH_NFEV)
PROFILE_NFEV = 4
POLISH_NFEV = 20
#: where each continuous parameter's cost is sliced, in linearised standard deviations
SLICE_SDS = (2.0, 4.0, 8.0)


def least_squares_at(problem: Problem, ev: Evaluator, x: np.ndarray,
                     max_nfev: int = POLISH_NFEV, central: bool = False):
    """The continuous parameters fitted from x (the discrete ones held): (theta, residuals,
    the Jacobian at theta if the iterations computed it there, else None). ``central``: the
    central secant (the final polish), else the forward one."""
    from scipy.optimize import least_squares

    cont = [i for i, p in enumerate(problem.params) if not p.grid]
    if not cont:
        return x, ev.map([x])[0], None
    cache: dict[bytes, np.ndarray] = {}
    jacs: dict[bytes, np.ndarray] = {}

    def full(z):
        y = x.copy()
        y[cont] = z
        return y

    def fun(z):
        key = np.asarray(z, float).tobytes()
        if key not in cache:
            cache[key] = ev.map([full(z)])[0]
        return cache[key]

    def jac(z):
        key = np.asarray(z, float).tobytes()
        if key not in jacs:
            jacs[key] = _jacobian(ev, full(z), fun(z), cont, problem, central)
        return jacs[key]

    lo = np.array([problem.params[i].low for i in cont])
    hi = np.array([problem.params[i].high for i in cont])
    res = least_squares(fun, x[cont], jac=jac, bounds=(lo, hi), method="trf",
                        x_scale=hi - lo, xtol=1e-6, ftol=1e-6, gtol=1e-10,
                        max_nfev=max_nfev)
    return full(res.x), res.fun, jacs.get(np.asarray(res.x, float).tobytes())


def fit_at_task(spec_file: str, theta: list[float]) -> tuple[list[float], float]:
    """Module-level, picklable: the least squares from theta on a Dask worker."""
    from .problem import cached_problem

    problem = cached_problem(spec_file)
    x, r, _ = least_squares_at(problem, Evaluator(problem), np.asarray(theta, float),
                               PROFILE_NFEV)
    return [float(v) for v in x], _cost(r)


def _grid_points(problem: Problem, x: np.ndarray, disc: list[int]) -> list[np.ndarray]:
    import itertools

    pts = []
    for combo in itertools.product(*[problem.grid_values(i) for i in disc]):
        y = x.copy()
        y[disc] = combo
        pts.append(y)
    return pts


def fit(problem: Problem, executor=None, log=print) -> FitResult:
    """The identification of problem's logs (see the module docstring for the method)."""
    t0 = time.perf_counter()
    ev = Evaluator(problem, executor)
    params = problem.params
    cont = [i for i, p in enumerate(params) if not p.grid]
    disc = [i for i, p in enumerate(params) if p.grid]
    x = problem.start()
    r = ev.map([x])[0]
    cost_start = _cost(r)
    log(f"identify: start cost {cost_start:.6g} ({r.size} residuals)")
    gs = None
    if problem.spec.trials:
        x, gs = global_start(problem, ev, x, problem.spec.trials, problem.spec.seed)
        log(f"identify: CMA-ES global start, {gs['trials']} trials: cost {gs['best_cost']:.6g} "
            "at " + ", ".join(f"{k} = {v:.6g}" for k, v in gs["best"].items()))
    profiles: dict[str, tuple] = {}
    if disc:
        # the discrete parameters' profile: the continuous ones fitted at every grid point
        pts = _grid_points(problem, x, disc)
        if executor is not None and len(pts) > 1:
            spec = str(problem.spec.file.resolve())
            futs = [executor.client.submit(fit_at_task, spec, [float(v) for v in p], pure=False)
                    for p in pts]
            found = executor.client.gather(futs)
            ev.calls += len(pts) * PROFILE_NFEV * (1 + len(cont))  # at most, on the workers
        else:
            found = [fit_at_task_local(problem, ev, p) for p in pts]
        costs = np.array([c for _, c in found])
        k = int(np.argmin(costs))
        x = np.asarray(found[k][0])
        for i in disc:
            profiles[params[i].label] = (np.array([p[i] for p in pts]), costs)
        log("identify: profile of " + ", ".join(params[i].label for i in disc) + ": " +
            ", ".join(f"{p[disc[0]]:.6g}: {c:.6g}" for p, c in zip(pts, costs)))
    # the residuals and the Jacobian at the optimum, as the least squares left them
    x, r, jac = least_squares_at(problem, ev, x, central=True)
    if cont and jac is None:
        jac = _jacobian(ev, x, r, cont, problem, central=True)
    log(f"identify: optimum cost {_cost(r):.6g} at " +
        ", ".join(f"{p.label} = {x[i]:.6g}" for i, p in enumerate(params)))
    result = _statistics(problem, x, r, jac, cont, disc, profiles)
    lower = _widen_by_slices(problem, ev, result, cont)
    if lower is not None:  # the cost is rough: the least squares again from the lower point
        log(f"identify: a cost slice went below the optimum; the least squares again from "
            f"cost {lower[1]:.6g}")
        x, r, jac = least_squares_at(problem, ev, lower[0], central=True)
        if _cost(r) > lower[1]:  # it may end above the point it started from: keep the point
            x = lower[0]
            r = ev.map([x])[0]
            jac = None
        if cont and jac is None:
            jac = _jacobian(ev, x, r, cont, problem, central=True)
        result = _statistics(problem, x, r, jac, cont, disc, profiles)
        _widen_by_slices(problem, ev, result, cont)
        log(f"identify: optimum cost {_cost(r):.6g} at " +
            ", ".join(f"{p.label} = {x[i]:.6g}" for i, p in enumerate(params)))
    result.cost_start, result.global_start = cost_start, gs
    result.evaluations, result.wall_time_s = ev.calls, time.perf_counter() - t0
    return result


def _slice_end(steps: np.ndarray, rise: np.ndarray, threshold: float) -> float:
    """How far the slice's 95 % region reaches (in steps from 0, where the rise is 0): to the
    last point whose rise is within the threshold, and on linearly towards the next one to
    where the threshold is crossed (a rough cost can rise above it and come back: the data do
    not exclude what lies between); its last step if no point exceeds it after that."""
    a = np.concatenate([[0.0], steps])
    c = np.concatenate([[0.0], rise])
    inside = np.nonzero(c <= threshold)[0]
    k = int(inside[-1])
    if k == a.size - 1:
        return float(a[-1])
    return float(a[k] + (a[k + 1] - a[k]) * (threshold - c[k]) / (c[k + 1] - c[k]))


def _widen_by_slices(problem: Problem, ev: Evaluator, res: "FitResult", cont: list[int]):
    """Each continuous parameter's interval widened to its cost slice's 95 % region (see the
    module docstring); (the lowest slice point, its cost) when one is below the optimum."""
    todo = [i for i in cont if np.isfinite(res.std[i]) and res.std[i] > 0]
    if not todo:
        return None
    scale = max(res.s2, 1.0) * res.tau
    threshold = CHI2_95_1DOF * scale
    pts, where = [], []
    for i in todo:
        p = problem.params[i]
        for sign in (-1.0, 1.0):
            for k in SLICE_SDS:
                y = res.theta.copy()
                y[i] = min(max(y[i] + sign * k * res.std[i], p.low), p.high)
                pts.append(y)
                where.append((i, sign, k))
    costs = [_cost(r) for r in ev.map(pts)]
    res.slices = {}
    for i in todo:
        label = problem.params[i].label
        ends = {}
        for sign in (-1.0, 1.0):
            ks = [k for (j, sg, k) in where if j == i and sg == sign]
            rise = [costs[n] - res.cost for n, w in enumerate(where) if w[0] == i and w[1] == sign]
            if min(rise) < 0.0:
                res.warnings.append(f"{label}: its cost slice goes below the optimum "
                                    f"({min(rise):.4g} at {sign * ks[int(np.argmin(rise))]:+g} "
                                    "sd): the least squares stopped short of the minimum")
            ends[sign] = _slice_end(np.array(ks), np.array(rise), threshold)
            if ends[sign] >= ks[-1]:
                res.warnings.append(f"{label}: its cost rises by less than the 95 % threshold "
                                    f"within {ks[-1]:g} sd on the {'high' if sign > 0 else 'low'} "
                                    "side: the interval is at least that wide")
        lo = res.theta[i] - ends[-1.0] * res.std[i]
        hi = res.theta[i] + ends[1.0] * res.std[i]
        res.low95[i], res.high95[i] = min(res.low95[i], lo), max(res.high95[i], hi)
        res.slices[label] = {"sd": [-k for k in SLICE_SDS[::-1]] + list(SLICE_SDS),
                             "rise": [costs[n] - res.cost for n, w in enumerate(where)
                                      if w[0] == i and w[1] < 0][::-1] +
                                     [costs[n] - res.cost for n, w in enumerate(where)
                                      if w[0] == i and w[1] > 0],
                             "threshold": threshold}
    k = int(np.argmin(costs))
    return (pts[k], costs[k]) if costs[k] < res.cost else None


def fit_at_task_local(problem: Problem, ev: Evaluator, x: np.ndarray):
    y, r, _ = least_squares_at(problem, ev, x, PROFILE_NFEV)
    return y, _cost(r)


def autocorrelation_time(r: np.ndarray, n_signals: int, max_lag: int = 5000) -> float:
    """The residuals' integrated autocorrelation time in samples, tau = 1 + 2 sum rho_k (each
    signal's series, weighted by its share of the cost; the sum stops at the first negative
    rho_k): n residuals that are correlated over tau samples carry the information of n / tau
    independent ones. 1 for white residuals."""
    series = r.reshape(-1, n_signals)
    total, weight = 0.0, 0.0
    for j in range(n_signals):
        y = series[:, j] - series[:, j].mean()
        e = float(np.dot(y, y))
        if e == 0.0:
            continue
        n = y.size
        f = np.fft.rfft(y, 2 * n)
        acf = np.fft.irfft(f * np.conj(f))[:min(n, max_lag)] / e
        neg = np.nonzero(acf < 0)[0]
        k = int(neg[0]) if neg.size else acf.size
        total += e * (1.0 + 2.0 * float(np.sum(acf[1:k])))
        weight += e
    return max(total / weight, 1.0) if weight else 1.0


def _statistics(problem: Problem, x, r, jac, cont, disc, profiles) -> FitResult:
    params = problem.params
    n = len(params)
    m = r.size
    cost = _cost(r)
    s2 = cost / max(m - len(cont), 1)
    # logs are fitted one after the other, each samples x signals: the time series of a signal
    # is every n_signals-th residual of its log (their concatenation: a few joins, no matter)
    tau = autocorrelation_time(r, problem.sigma.size)
    scale = max(s2, 1.0) * tau
    std = np.full(n, np.nan)
    corr = np.full((n, n), np.nan)
    lo, hi = x.copy(), x.copy()
    warnings = []
    cond = float("nan")
    if cont:
        jtj = jac.T @ jac
        d = np.sqrt(np.maximum(np.diag(jtj), 1e-300))
        normed = jtj / np.outer(d, d)
        cond = float(np.linalg.cond(normed))
        if not np.isfinite(cond) or cond > CONDITION_WARNING:
            warnings.append(f"J^T J is near-singular (condition {cond:.3g}): the data cannot "
                            "determine every parameter; the intervals are not reliable")
        cov = np.linalg.pinv(normed) / np.outer(d, d) * scale
        sd = np.sqrt(np.maximum(np.diag(cov), 0.0))
        c = cov / np.outer(np.where(sd > 0, sd, 1), np.where(sd > 0, sd, 1))
        for a, i in enumerate(cont):
            if not np.diag(jtj)[a] > 0.0:  # the residuals do not depend on it at all
                std[i], lo[i], hi[i] = np.inf, params[i].low, params[i].high
                warnings.append(f"{params[i].label}: the residuals do not depend on it; its "
                                "interval is its bounds")
                continue
            std[i] = sd[a]
            lo[i], hi[i] = x[i] - Z95 * sd[a], x[i] + Z95 * sd[a]
            for b, j in enumerate(cont):
                corr[i, j] = c[a, b]
        for a, i in enumerate(cont):
            for b, j in enumerate(cont):
                if b > a and abs(c[a, b]) > CORRELATION_WARNING:
                    warnings.append(f"{params[i].label} and {params[j].label} are correlated "
                                    f"{c[a, b]:+.3f}: the data hardly tell them apart")
            p = params[i]
            if min(x[i] - p.low, p.high - x[i]) < 1e-6 * (p.high - p.low):
                warnings.append(f"{p.label} = {x[i]:.6g} is at a bound [{p.low:g}, {p.high:g}]")
    for i in disc:
        grid, costs = profiles[params[i].label]
        inside = grid[costs <= costs.min() + CHI2_95_1DOF * scale]
        lo[i], hi[i] = float(inside.min()), float(inside.max())
    return FitResult([p.label for p in params], x, lo, hi, std, corr, cost, cost, m, s2, cond,
                     tau, warnings, {k: (list(map(float, g)), list(map(float, c)))
                                for k, (g, c) in profiles.items()})
