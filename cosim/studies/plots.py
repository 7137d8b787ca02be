"""Figures of a study, drawn from stored rows (matplotlib, Agg): sweep curves (one swept
parameter), heatmaps (a 2-D grid), histograms and metric-against-parameter scatter plots
(samples), and the tuning figures (history,
importances, Pareto front, robustness histograms)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _num(v):
    return float(v) if isinstance(v, (int, float)) and not isinstance(v, bool) \
        and math.isfinite(v) else None


def scalar_metrics(rows) -> list[str]:
    names = []
    for _, _, r in rows:
        for k, v in ((r.metrics or {}) if r else {}).items():
            if k not in names and not isinstance(v, list):
                names.append(k)
    return names


def _grid(ax, n):
    return ax if n > 1 else [ax]


def sweep_plots(out_dir: Path, params: list[str], rows) -> list[Path]:
    """sweep_heatmap.png (two swept parameters on a grid), sweep_curves.png (one), or
    sweep_histograms.png (many distinct values: samples). Returns the files written."""
    metrics = scalar_metrics(rows)[:6]
    if not metrics or not rows:
        return []
    plt = _plt()
    values = {p: [pt.get(p) for _, pt, _ in rows] for p in params}
    numeric = [p for p in params if all(_num(v) is not None for v in values[p])]
    distinct = {p: sorted({float(v) for v in values[p]}) for p in numeric}
    out = []
    n = len(metrics)
    if len(params) == 2 and len(numeric) == 2 and len(rows) == \
            len(distinct[params[0]]) * len(distinct[params[1]]):
        fig, axes = plt.subplots(1, n, figsize=(4.2 * n, 3.6), squeeze=False)
        xs, ys = distinct[params[0]], distinct[params[1]]
        for ax, m in zip(axes[0], metrics):
            z = np.full((len(ys), len(xs)), np.nan)
            for _, pt, r in rows:
                v = _num((r.metrics or {}).get(m)) if r else None
                z[ys.index(float(pt[params[1]])), xs.index(float(pt[params[0]]))] = \
                    np.nan if v is None else v
            im = ax.imshow(z, origin="lower", aspect="auto", cmap="viridis")
            ax.set_xticks(range(len(xs)), [f"{x:g}" for x in xs], rotation=45)
            ax.set_yticks(range(len(ys)), [f"{y:g}" for y in ys])
            ax.set_xlabel(params[0])
            ax.set_ylabel(params[1])
            ax.set_title(m + " (white: none)")
            fig.colorbar(im, ax=ax)
        path = out_dir / "sweep_heatmap.png"
    elif len(params) == 1 and numeric:
        fig, axes = plt.subplots(1, n, figsize=(4.2 * n, 3.4), squeeze=False)
        for ax, m in zip(axes[0], metrics):
            pts = sorted((float(pt[params[0]]), _num((r.metrics or {}).get(m)) if r else None)
                         for _, pt, r in rows)
            ax.plot([x for x, _ in pts], [np.nan if y is None else y for _, y in pts], "o-")
            ax.set_xlabel(params[0])
            ax.set_title(m)
            ax.grid(True, alpha=0.3)
        path = out_dir / "sweep_curves.png"
    else:
        path = histograms(out_dir / "sweep_histograms.png",
                          {"runs": [r for _, _, r in rows if r]}, metrics)
        scatter = sensitivity(out_dir / "sweep_scatter.png", numeric, rows, metrics)
        return [p for p in (path, scatter) if p]
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    out.append(path)
    return out


def sensitivity(path: Path, params: list[str], rows, metrics: list[str]) -> Path | None:
    """Samples: each metric against each varied parameter (at most 6 x 6), with the rank
    correlation in the title, so that what a metric depends on shows at a glance."""
    params, metrics = params[:6], metrics[:6]
    if not params or not metrics:
        return None
    from scipy.stats import spearmanr

    plt = _plt()
    fig, axes = plt.subplots(len(metrics), len(params), figsize=(2.8 * len(params),
                                                                 2.3 * len(metrics)),
                             squeeze=False)
    for i, m in enumerate(metrics):
        for j, p in enumerate(params):
            ax = axes[i][j]
            pairs = [(float(pt[p]), _num((r.metrics or {}).get(m))) for _, pt, r in rows if r]
            pairs = [(x, y) for x, y in pairs if y is not None]
            if pairs:
                x, y = zip(*pairs)
                ax.plot(x, y, ".", ms=3)
                rho = spearmanr(x, y).statistic if len(set(x)) > 1 and len(set(y)) > 1 \
                    else float("nan")
                ax.set_title(f"rank corr. {rho:+.2f}", fontsize=8)
            if i == len(metrics) - 1:
                ax.set_xlabel(p, fontsize=8)
            if j == 0:
                ax.set_ylabel(m, fontsize=8)
            ax.tick_params(labelsize=7)
            ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=80)
    plt.close(fig)
    return path


def histograms(path: Path, groups: dict[str, list], metrics: list[str],
               limits: dict[str, float] | None = None) -> Path | None:
    """One histogram per metric, one colour per group of runs (e.g. tuned vs paper gains);
    a dashed line at each metric's pass limit, if given."""
    if not metrics:
        return None
    plt = _plt()
    n = len(metrics)
    fig, axes = plt.subplots(1, n, figsize=(4.2 * n, 3.4), squeeze=False)
    for ax, m in zip(axes[0], metrics):
        for g, rows in groups.items():
            vals = [_num((r.metrics or {}).get(m)) for r in rows]
            vals = [v for v in vals if v is not None]
            missing = sum(1 for r in rows if _num((r.metrics or {}).get(m)) is None)
            if vals:
                ax.hist(vals, bins=min(30, max(5, len(vals) // 5)), alpha=0.6,
                        label=f"{g} (n={len(vals)}, none: {missing})")
        if limits and m in limits:
            ax.axvline(limits[m], color="k", ls="--", lw=1)
        ax.set_title(m)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
