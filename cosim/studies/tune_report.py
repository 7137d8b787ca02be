"""tune.md and its figures, from the Optuna study and the validation runs."""

from __future__ import annotations

import math
from pathlib import Path

from .plots import _plt


def _fmt(x, nd=4):
    if x is None:
        return "null"
    if isinstance(x, float):
        return f"{x:.{nd}g}" if math.isfinite(x) else str(x)
    return str(x)


def history_plot(study, path: Path) -> Path:
    import optuna

    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 3.6))
    done = [t for t in study.get_trials(deepcopy=False)
            if t.state == optuna.trial.TrialState.COMPLETE]
    xs = [t.number for t in done]
    ys = [t.user_attrs.get("objective", t.value) for t in done]
    feas = [all(v <= 0 for v in t.user_attrs.get("constraints", [1])) for t in done]
    ax.scatter([x for x, f in zip(xs, feas) if f], [y for y, f in zip(ys, feas) if f], s=14,
               label="feasible")
    ax.scatter([x for x, f in zip(xs, feas) if not f], [y for y, f in zip(ys, feas) if not f],
               s=14, marker="x", label="violates a constraint")
    best, run = [], math.inf
    for x, y, f in sorted(zip(xs, ys, feas)):
        if f:
            run = min(run, y)
        best.append(run)
    if xs:
        ax.step(sorted(xs), best, where="post", color="k", lw=1, label="best feasible")
    failed = [t.number for t in study.get_trials(deepcopy=False)
              if t.state == optuna.trial.TrialState.FAIL]
    if failed and ys:
        lo = min(ys)
        ax.scatter(failed, [lo] * len(failed), marker="|", color="r", s=40,
                   label="failed or rejected")
    ax.set_xlabel("trial")
    ax.set_ylabel("objective")
    ax.set_yscale("symlog")
    ax.legend(fontsize=7)
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def importance_plot(study, path: Path) -> tuple[Path | None, dict]:
    import warnings

    import optuna

    complete = study.get_trials(deepcopy=False, states=[optuna.trial.TrialState.COMPLETE])
    if len(complete) < 4:
        return None, {}
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            imp = optuna.importance.get_param_importances(study)
    except Exception:  # e.g. one parameter only, or every value the same
        return None, {}
    if not imp:
        return None, {}
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 1.5 + 0.4 * len(imp)))
    names = list(imp)[::-1]
    ax.barh(names, [imp[n] for n in names])
    ax.set_xlabel("importance (fANOVA, normalised)")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path, imp


def pareto_plot(study, x: str, y: str, path: Path) -> tuple[Path | None, list]:
    """Trials' mean metrics x vs y (both minimised); the non-dominated ones joined."""
    import optuna

    pts = []
    for t in study.get_trials(deepcopy=False, states=[optuna.trial.TrialState.COMPLETE]):
        m = t.user_attrs.get("metrics_mean", {})
        if x in m and y in m:
            pts.append((m[x], m[y], t.number))
    if not pts:
        return None, []
    front = [p for p in pts if not any(q[0] <= p[0] and q[1] <= p[1] and q[:2] != p[:2]
                                       for q in pts)]
    front.sort()
    plt = _plt()
    fig, ax = plt.subplots(figsize=(5.5, 4))
    ax.scatter([p[0] for p in pts], [p[1] for p in pts], s=12, alpha=0.5, label="trials")
    ax.plot([p[0] for p in front], [p[1] for p in front], "o-", color="C3",
            label="Pareto front")
    ax.set_xlabel(f"{x} (mean over the runs)")
    ax.set_ylabel(f"{y} (mean over the runs)")
    ax.legend(fontsize=7)
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path, front


def heatmap_plot(study, spec, path: Path) -> Path | None:
    """For a study of exactly two numeric parameters: the objective over their plane (each
    complete trial a point, coloured by its objective; log axes where the range is log)."""
    import optuna

    params = [p for p in spec.params if p.choices is None]
    if len(params) != 2 or len(spec.params) != 2:
        return None
    done = study.get_trials(deepcopy=False, states=[optuna.trial.TrialState.COMPLETE])
    if not done:
        return None
    plt = _plt()
    fig, ax = plt.subplots(figsize=(5.5, 4.2))
    x = [t.params[params[0].name] for t in done]
    y = [t.params[params[1].name] for t in done]
    z = [t.user_attrs.get("objective", t.value) for t in done]
    sc = ax.scatter(x, y, c=z, cmap="viridis_r", s=40)
    fig.colorbar(sc, ax=ax, label="objective")
    ax.set_xscale("log" if params[0].log else "linear")
    ax.set_yscale("log" if params[1].log else "linear")
    ax.set_xlabel(params[0].name)
    ax.set_ylabel(params[1].name)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def _cell(metrics: dict, name: str) -> str:
    """A run's metric for the table: ``name[i]`` its i-th window; "-" where the run's scenario
    has no such metric (a case of another scenario)."""
    from .objective import metric_element

    base, index = metric_element(name)
    if base not in metrics:
        return "-"
    v = metrics[base]
    if index is not None:
        v = v[index - 1] if isinstance(v, list) and 1 <= index <= len(v) else None
    return _fmt(v)


def write_report(result, study, spec, objective, note: str = "") -> Path:
    from .plots import histograms
    from .store import RunRow

    out = result.out_dir
    lines = [f"# Tuning: {spec.file.name}", ""]
    lines += [f"Scenario `{spec.scenario.name}`" + (f", variant `{spec.variant}`"
                                                   if spec.variant else "") +
              f"; objective `{spec.objective}` ({spec.aggregate} over "
              f"{len(spec.cases)} case(s) x {len(spec.seeds)} seed(s)); constraints "
              + (", ".join(f"`{c}`" for c in spec.constraints) or "none") +
              (f"; stop condition `{spec.stop}` (evaluated on the recording after the run)"
               if spec.stop else "") + ".", ""]
    lines += [f"Trials: {result.n_trials} ({result.n_complete} complete, {result.n_failed} "
              f"failed runs or stopped, {result.n_rejected} rejected by the loop pre-check "
              + (f"(phase margin >= {spec.pm_limit:g} deg) " if spec.pm_limit is not None
                 else "(off: pm_limit null) ") + "without simulating); sampler "
              f"{spec.sampler}.", ""]
    if spec.case_specs:
        lines += ["Cases with their own scenario or scoring:", ""]
        lines += [f"- `{name}`: " + "; ".join(
            part for part in (
                f"scenario `{cs.scenario.name}`" if cs.scenario else "",
                f"variant `{cs.variant}`" if cs.variant else "",
                f"objective `{cs.objective}`" if cs.objective else "",
                "constraints " + (", ".join(f"`{c}`" for c in cs.constraints) or "none")
                if cs.constraints is not None else "",
                f"pass `{cs.passes}`" if cs.passes else "") if part)
            for name, cs in spec.case_specs.items()]
        lines += ["", "Each run is valued by its case's objective; the aggregate goes over all "
                  "runs; a constraint holds when it holds on every run of the cases that have "
                  "it.", ""]
    if note:
        lines += [note, ""]
    if result.best:
        b = result.best
        lines += ["## Best gains", "",
                  f"Trial {b['number']}" + ("" if b["feasible"] else
                                            " (no trial met every constraint: the best "
                                            "infeasible one)") +
                  f": training score {_fmt(b['score'])}.", "",
                  "| parameter | value |", "| --- | --- |"]
        lines += [f"| `{k}` | {_fmt(v, 6)} |" for k, v in b["values"].items()]
        own = [f for f in result.files if f.parent == out / "best_parameters"]
        kept = [f for f in result.files if f not in own]
        lines += ["", "Written as parameters files (`components.<name>.parameters_file`): " +
                  ", ".join(f"`best_parameters/{f.name}`" for f in own) +
                  (f"; copied to `{kept[0].parent}`" if kept else "") + ".", ""]
    if result.validation:
        lines += ["## Validation on held-out seeds", "",
                  "| gains | training score | validation score | pass rate | failed |",
                  "| --- | --- | --- | --- | --- |"]
        for name, v in result.validation.items():
            train = result.best["score"] if name == "best" and result.best else None
            pr = v["pass_rate"]
            lines.append(f"| {name} | {_fmt(train)} | {_fmt(v['score'])} | "
                         f"{'-' if pr is None else f'{100 * pr:.0f} %'} | {v['failed'] or ''} |")
        lines += ["", f"Pass: `{spec.passes}` on each run." if spec.passes else "", ""]
        lines += ["| run | gains | status | pass | " +
                  " | ".join(sorted(objective.metric_names)) + " |",
                  "| --- | --- | --- | --- | " + " | ".join("---" for _ in
                                                           objective.metric_names) + " |"]
        for name, v in result.validation.items():
            for r in v["runs"]:
                m = r["metrics"] or {}
                lines.append(f"| {r['label']} | {name} | {r['status']} | "
                             f"{'yes' if r['passes'] else 'no'} | " +
                             " | ".join(_cell(m, k) for k in sorted(objective.metric_names))
                             + " |")
        lines.append("")
    figs = [("Optimisation history", history_plot(study, out / "tune_history.png"))]
    imp_path, imp = importance_plot(study, out / "tune_importances.png")
    if imp_path:
        figs.append(("Parameter importances", imp_path))
    names = [n for n in objective.expr.names]
    px, py = spec.pareto or (names + sorted(objective.metric_names))[:2]
    heat = heatmap_plot(study, spec, out / "tune_heatmap.png")
    if heat:
        figs.append(("Objective over the two parameters", heat))
    par_path, front = pareto_plot(study, px, py, out / "tune_pareto.png")
    if par_path:
        figs.append((f"Pareto front, {px} vs {py}", par_path))
    if result.validation:
        groups = {name: [RunRow(key="", study="", label=r["label"], position=None,
                                variant=None, sets=[], params={}, metrics=r["metrics"],
                                status=r["status"]) for r in v["runs"]]
                  for name, v in result.validation.items()}
        h = histograms(out / "tune_validation_histograms.png", groups,
                       sorted(objective.metric_names))
        if h:
            figs.append(("Validation runs (robustness)", h))
    lines += ["## Figures", ""]
    for title, p in figs:
        lines += [f"### {title}", "", f"![{title}]({p.name})", ""]
    if imp:
        lines += ["Importances: " + ", ".join(f"{k} {v:.2f}" for k, v in imp.items()), ""]
    if front:
        lines += ["Pareto front (trial: x, y): " +
                  "; ".join(f"{n}: {_fmt(a)}, {_fmt(b)}" for a, b, n in front), ""]
    path = out / "tune.md"
    path.write_text("\n".join(lines) + "\n")
    result.report = path
    return path
