"""The identification's results: ``identified.json`` (the parameters with their 95 %
intervals, the FMU values they give, the correlations, the warnings, the validation's NRMSE)
and ``report.md`` with its figures (measured vs predicted and the residuals per signal, for
the fitted and the held-out logs; the parameters with their intervals)."""

from __future__ import annotations

import json
import math
from pathlib import Path


from .fit import FitResult
from .problem import Problem
from .validation import Prediction, per_signal


def _num(x):
    return None if x is None or (isinstance(x, float) and not math.isfinite(x)) else float(x)


def result_dict(problem: Problem, res: FitResult, checks: list[dict], component: str | None):
    params = {}
    for i, p in enumerate(problem.params):
        params[p.label] = {"value": float(res.theta[i]), "low95": float(res.low95[i]),
                           "high95": float(res.high95[i]), "std": _num(res.std[i]),
                           "kind": "scale" if p.scale else "value", "discrete_step": p.grid,
                           "bounds": [p.low, p.high], "targets": problem.targets[i]}
    values = problem.fitted_values(res.theta)
    corr = [[_num(v) for v in row] for row in res.correlation]
    return {"spec": str(problem.spec.file), "fmu": problem.model.path, "component": component,
            "parameters": params, "values": values,
            "sets": [f"{component}.{k}={v!r}" for k, v in values.items()] if component else [],
            "correlation": {"labels": res.labels, "matrix": corr},
            "warnings": res.warnings, "cost": res.cost, "cost_start": res.cost_start,
            "residuals": res.n_residuals, "s2": res.s2, "tau_samples": res.tau, "condition": _num(res.condition),
            "profiles": res.profiles, "slices": res.slices, "global_start": res.global_start,
            "evaluations": res.evaluations, "wall_time_s": res.wall_time_s,
            "noise": {s.output: {"std": [float(v) for v in s.noise], "estimated": s.estimated}
                      for s in problem.signals},
            "logs": [str(p) for p in problem.spec.logs], "checks": checks}


def _plot_signal(problem: Problem, preds: list[Prediction], k: int, path: Path, title: str):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sig = problem.signals[k]
    start = sum(len(s.scalars) for s in problem.signals[:k])
    n = len(sig.scalars)
    fig, axes = plt.subplots(n, 2, figsize=(11, 1.6 * n + 0.8), sharex=True, squeeze=False)
    m = preds[0]
    for j in range(n):
        c = start + j
        ax, axr = axes[j]
        ax.plot(m.time, m.measured[:, c], "k", lw=1.0, label="measured")
        for p in preds:
            if p.predicted is not None:
                ax.plot(p.time, p.predicted[:, c], lw=0.8, label=p.label)
                axr.plot(p.time, p.predicted[:, c] - p.measured[:, c], lw=0.6, label=p.label)
        ax.set_ylabel(sig.scalars[j], fontsize=7)
        axr.set_ylabel("residual", fontsize=7)
    axes[0][0].legend(fontsize=7)
    axes[0][1].legend(fontsize=7)
    axes[-1][0].set_xlabel("t (s)")
    axes[-1][1].set_xlabel("t (s)")
    fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def _plot_parameters(problem: Problem, res: FitResult, path: Path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    n = len(problem.params)
    fig, axes = plt.subplots(1, n, figsize=(2.4 * n, 2.6), squeeze=False)
    for i, p in enumerate(problem.params):
        ax = axes[0][i]
        ax.errorbar([0], [res.theta[i]], yerr=[[res.theta[i] - res.low95[i]],
                                                [res.high95[i] - res.theta[i]]],
                    fmt="o", capsize=4)
        ax.axhline(1.0 if p.scale else float(problem.nominal[i][0]), color="grey", ls="--",
                   lw=0.8, label="nominal")
        ax.set_title(p.label + (" (scale)" if p.scale else ""), fontsize=8)
        ax.set_xticks([])
        ax.legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)


def write_report(out: Path, problem: Problem, res: FitResult,
                 runs: list[tuple[str, list[Prediction]]], summary: dict) -> Path:
    """runs: (a title such as 'fit: LOG' or 'held out: LOG', its predictions: nominal and
    identified)."""
    out.mkdir(parents=True, exist_ok=True)
    _plot_parameters(problem, res, out / "parameters.png")
    lines = ["# Identification", "",
             f"Spec: `{problem.spec.file}`; FMU `{Path(problem.model.path).name}`; "
             f"{len(problem.spec.logs)} log(s) fitted, {res.n_residuals} weighted residuals; "
             f"{res.evaluations} replays in {res.wall_time_s:.1f} s.", "",
             "## Parameters (95 % intervals)", "",
             "| parameter | kind | nominal | identified | 95 % interval | bounds |",
             "| --- | --- | --- | --- | --- | --- |"]
    for i, p in enumerate(problem.params):
        nom = 1.0 if p.scale else float(problem.nominal[i][0])
        lines.append(f"| {p.label} | {'scale of ' + ', '.join(p.targets) if p.scale else 'value'}"
                     f"{' (grid ' + format(p.grid, 'g') + ')' if p.grid else ''} | {nom:.6g} | "
                     f"{res.theta[i]:.6g} | [{res.low95[i]:.6g}, {res.high95[i]:.6g}] | "
                     f"[{p.low:g}, {p.high:g}] |")
    lines += ["", "![parameters](parameters.png)", "",
              f"Cost (sum of squared residuals in noise units): {res.cost_start:.4g} at the "
              f"start, {res.cost:.4g} at the optimum; s^2 = {res.s2:.4g} per degree of "
              f"freedom; the residuals' autocorrelation time {res.tau:.4g} samples (the "
              f"intervals are widened by its square root); condition of the scaled J^T J: "
              f"{res.condition:.3g}.", ""]
    cont = [i for i, p in enumerate(problem.params) if not p.grid]
    if len(cont) > 1:
        lines += ["Correlations:", "", "| | " + " | ".join(problem.params[i].label
                                                             for i in cont) + " |",
                  "| --- |" + " --- |" * len(cont)]
        for i in cont:
            lines.append(f"| {problem.params[i].label} | " + " | ".join(
                f"{res.correlation[i, j]:+.3f}" for j in cont) + " |")
        lines.append("")
    lines += ["Warnings: " + ("; ".join(res.warnings) if res.warnings else "none") + ".", ""]
    lines += ["## Predictions (NRMSE: RMS error / range of the measured element; worst "
              "element per signal)", "",
              "| log | plant | " + " | ".join(s.output for s in problem.signals) + " |",
              "| --- | --- |" + " --- |" * len(problem.signals)]
    for n, (title, preds) in enumerate(runs):
        for p in preds:
            cells = per_signal(problem, p)
            lines.append(f"| {title} | {p.label} | " + " | ".join(
                f"{100 * cells[s.output]['worst']:.3g} %" for s in problem.signals) + " |")
    lines += ["", "Replays (what each log's inputs were taken as):", ""]
    lines += [f"- {title}: {preds[0].replay}." for title, preds in runs]
    lines.append("")
    for n, (title, preds) in enumerate(runs):
        for k, sig in enumerate(problem.signals):
            name = f"run{n + 1}_{sig.output}.png"
            _plot_signal(problem, preds, k, out / name, f"{title}: {sig.output}")
            lines.append(f"![{title} {sig.output}]({name})")
        lines.append("")
    (out / "report.md").write_text("\n".join(lines) + "\n")
    (out / "identified.json").write_text(json.dumps(summary, indent=1) + "\n")
    return out / "report.md"
