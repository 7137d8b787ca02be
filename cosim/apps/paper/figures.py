"""Figures of ``cosim report paper``: analogues of the paper's Figs. 8-10 and 12-15 as PNG.

Each figure reads only signals that the scenarios record; a curve whose signal is not
recorded is skipped and noted. Where a scenario's metric declares the signals it uses (for
example ``rmse_mm: {type: rmse_vector, signals: [...], references: [...]}``), the figure
plots those same signals, so the pictures show what the numbers measure.

Sign convention of the contact force plots: ``plant.contact_normal_force``, the normal force of the
pipe on the probe, positive when pressing (the paper plots f_z, the force the tool applies,
which is its negative).

The figures read the runs (:mod:`.runs`) and the paper's numbers (:mod:`.reference`) only; the
markdown links to them by file name.
"""

from __future__ import annotations

import re
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .reference import F_D_N, PAPER_POINT  # noqa: E402

FIGURES = ("fig8_9_force_estimation.png", "fig10_tracking.png", "fig12_point_force.png",
           "fig13_velocity_adaptive.png", "fig14_path.png", "fig15_path_force.png",
           "still_point_inspection.png", "still_path_inspection.png")
#: the run each still of the arm shows (cosim replay's sheet: start, touch, peak force, end)
STILL_VARIANT = "proposed_flow0.0"

FLOW_COLOURS = {0.0: "tab:blue", 0.5: "tab:orange", 1.0: "tab:red"}
CONTROLLER_STYLE = {"ctc": ("CTC", "tab:red"), "ctc_usde": ("CTC-USDE", "tab:orange"),
                    "ctc_usde_st": ("CTC-USDE-ST", "tab:green"),
                    "ctc_usde_st_implicit": ("CTC-USDE-ST, implicit", "tab:blue"),
                    "paper_gains_ctc_usde_st": ("CTC-USDE-ST, printed T1, T2", "tab:purple")}
DPI = 110


def _sig(rec, name):
    return rec[name] if rec is not None and name in rec else None


def _flow_of(variant: str):
    m = re.search(r"flow(\d+(?:\.\d+)?)", variant)
    return float(m[1]) if m else None


def _by_flow(sr, prefix: str) -> list[tuple[float, object]]:
    """(flow, VariantResult) of the variants named ``<prefix>flowX``, by flow."""
    out = []
    for v, vr in sr.variants.items():
        m = re.fullmatch(re.escape(prefix) + r"flow(\d+(?:\.\d+)?)", v)
        if m:
            out.append((float(m[1]), vr))
    return sorted(out, key=lambda x: x[0])


def _colour(flow: float) -> str:
    return FLOW_COLOURS.get(round(flow, 1), "tab:gray")


def _first_contact(rec):
    c = _sig(rec, "plant.in_contact")
    if c is None:
        return None
    idx = np.nonzero(c > 0.5)[0]
    return float(rec.time[idx[0]]) if idx.size else None


def _save(fig, path: Path, drew: bool = True) -> Path | None:
    """Write the figure if it has any curve; close it either way."""
    if drew:
        fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path if drew else None


def _ran(sr) -> bool:
    return sr is not None and sr.ran


def _legend_outside(ax, **kw) -> None:
    """The legend to the right of the axes, never over the data."""
    if ax.lines or ax.collections or ax.patches:
        ax.legend(fontsize=kw.pop("fontsize", 8), loc="upper left", bbox_to_anchor=(1.01, 1.0),
                  borderaxespad=0.0, **kw)


# ----------------------------------------------------------------- Figs. 8 and 9


def _scaled(rec, sr, metric: str, fallback: str):
    """(values, label, window start) of a metric's signal times its scale, as the metric sees it."""
    body = sr.metric_specs.get(metric) or {}
    name = body.get("signal", fallback)
    x = _sig(rec, name)
    scale = float(body.get("scale", 1.0))
    label = name if scale == 1.0 else ("-" if scale == -1.0 else f"{scale:g} x ") + name
    return (None if x is None else x * scale), label, body.get("from")


def fig_force_estimation(sr, path: Path, notes: list[str]):
    if not _ran(sr):
        notes.append("fig8_9: force_estimation not run")
        return None
    directions = (("minus_z", "flow along -z of {S}", "plant.ft_raw_S[3]"),
                  ("plus_x", "flow along +x of {S}", "plant.ft_raw_S[1]"))
    if "est_bias_N" not in sr.metric_specs:
        notes.append("fig8_9: the scenario declares no est_bias_N metric; estimated curves skipped")
    fig, axes = plt.subplots(2, 2, figsize=(12, 7.5), sharex=True, squeeze=False)
    drew = False
    for row, (d, title, default_raw) in enumerate(directions):
        variants = _by_flow(sr, f"{d}_")
        panels = (("raw_bias_N", default_raw, "Fig. 8 analogue", "with the 0 m/s calibration"),
                  ("est_bias_N", None, "Fig. 9 analogue", "after estimation"))
        for col, (metric, fallback, fig_name, what) in enumerate(panels):
            ax = axes[row][col]
            label, start = None, None
            for f, vr in variants:
                rec = vr.recording()
                if metric not in sr.metric_specs and fallback is None:
                    continue
                x, label, start = _scaled(rec, sr, metric, fallback)
                if x is None:
                    notes.append(f"fig8_9: {vr.name} does not record {label}")
                    continue
                ax.plot(rec.time, x, color=_colour(f), lw=0.8, label=f"{f:.1f} m/s")
                drew = True
            ax.axhspan(-1.0, 1.0, color="0.88", zorder=0, label="+-1 N")
            if start is not None:
                ax.axvline(float(start), color="0.4", ls=":", lw=1.0,
                           label=f"metrics from {float(start):g} s")
            ax.set_title(f"{fig_name}, {title}: {what}", fontsize=9)
            ax.set_ylabel(f"force along the flow (N)\n{label or '(not recorded)'}", fontsize=9)
            ax.grid(alpha=0.3)
            _legend_outside(ax)
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    fig.suptitle("Figs. 8-9 analogue: force on the flow axis under flow, 0 m/s calibration vs "
                 "estimated (signals and signs as the scenario's metrics use them)", fontsize=11)
    fig.tight_layout()
    return _save(fig, path, drew)


# ----------------------------------------------------------------- Fig. 10


def _tracking_signals(sr):
    body = sr.metric_specs.get("rmse_mm") or {}
    sigs = body.get("signals") or [f"plant.p_ee_B[{i}]" for i in (1, 2, 3)]
    refs = body.get("references") or [f"task.p_d_B[{i}]" for i in (1, 2, 3)]
    return list(sigs), list(refs)


def _ref_values(rec, refs):
    out = []
    for r in refs:
        if isinstance(r, str):
            x = _sig(rec, r)
            if x is None:
                return None
            out.append(x)
        else:
            out.append(np.full(rec.time.shape, float(r)))
    return np.array(out)


def fig_tracking(sr, path: Path, notes: list[str]):
    if not _ran(sr):
        notes.append("fig10: tracking not run")
        return None
    sigs, refs = _tracking_signals(sr)
    flows = sorted({f for v in sr.variants if (f := _flow_of(v)) is not None})
    if not flows:
        notes.append("fig10: no tracking variant named <controller>_flowX")
        return None
    fig, axes = plt.subplots(3, len(flows), figsize=(5.2 * len(flows), 11), squeeze=False)
    drew = False
    for col, f in enumerate(flows):
        ax_path, ax_norm, ax_y = (axes[r][col] for r in range(3))
        plane = None
        for c, (label, colour) in CONTROLLER_STYLE.items():
            vr = sr.variants.get(f"{c}_flow{f:.1f}")
            if vr is None:
                continue
            rec = vr.recording()
            p = [_sig(rec, s) for s in sigs]
            ref = _ref_values(rec, refs) if rec is not None else None
            if any(x is None for x in p) or ref is None:
                notes.append(f"fig10: {vr.name} does not record {', '.join(sigs + refs)}")
                continue
            p = np.array(p)
            if plane is None:  # the two axes along which the desired path moves most
                plane = sorted(np.argsort(np.ptp(ref, axis=1))[-2:])
                ax_path.plot(ref[plane[0]], ref[plane[1]], "k--", lw=1.2, label="desired")
            ax_path.plot(p[plane[0]], p[plane[1]], color=colour, lw=0.9, label=label)
            e = (p - ref) * 1000.0
            # log scale: CTC's error is an order of magnitude above the others'
            ax_norm.semilogy(rec.time, np.maximum(np.linalg.norm(e, axis=0), 1e-3), color=colour,
                             lw=0.8, label=label)
            if len(sigs) >= 2:
                ax_y.plot(rec.time, e[1], color=colour, lw=0.8, label=label)
            drew = True
        axn = "xyz"
        if plane is not None:
            ax_path.set_xlabel(f"{axn[plane[0]]}_B (m)")
            ax_path.set_ylabel(f"{axn[plane[1]]}_B (m)")
            ax_path.set_aspect("equal", adjustable="datalim")
        ax_path.set_title(f"({chr(97 + col)}) {f:.1f} m/s: tool-tip path", fontsize=10)
        ax_norm.set_title(f"{f:.1f} m/s: position error norm", fontsize=10)
        ax_norm.set_ylabel("|e| (mm, log scale)")
        if ax_norm.lines:
            ax_norm.set_ylim(bottom=0.01)
        ax_y.set_title(f"{f:.1f} m/s: error along y_B (flow along -y_B)", fontsize=10)
        ax_y.set_ylabel("e_y (mm)")
        for ax in (ax_norm, ax_y):
            ax.set_xlabel("time (s)")
        for ax in (ax_path, ax_norm, ax_y):
            ax.grid(alpha=0.3)
            if col == len(flows) - 1:
                _legend_outside(ax)
    fig.suptitle("Fig. 10 analogue: free-space tracking, CTC vs CTC-USDE vs CTC-USDE-ST")
    fig.tight_layout()
    return _save(fig, path, drew)


# ----------------------------------------------------------------- Figs. 12 and 13

FORCE_SIGNAL = "plant.contact_normal_force"
FORCE_LABEL = "normal component f_n of the pipe's force\non the probe (N), pressing > 0"


def _force_curves(ax, rec, colour: str, label: str) -> bool:
    """The true normal force (thin, light) and what a 200 Hz F/T sensor reports (the
    metrics' sensor, thicker); False when the force is not recorded."""
    from cosim.metrics import sensed

    x = _sig(rec, FORCE_SIGNAL)
    if x is None:
        return False
    ax.plot(rec.time, x, color=colour, lw=0.6, alpha=0.45, label=f"{label}: true (1 ms)")
    try:
        ax.plot(rec.time, sensed(rec.time, x, 200.0, 50.0), color=colour, lw=1.1,
                label=f"{label}: 200 Hz sensor")
    except ValueError:  # a recording too coarse for the sensor: the true force only
        pass
    return True


def fig_point_force(sr, path: Path, notes: list[str]):
    """(a) both laws at 0 m/s; (b) the proposed law, one panel per flow (implicit and printed
    explicit super-twisting), so that no flow hides another."""
    if not _ran(sr):
        notes.append("fig12: point_inspection not run")
        return None
    flows = _by_flow(sr, "proposed_")
    fig = plt.figure(figsize=(14, 2.6 * max(3, len(flows)) + 0.8))
    grid = fig.add_gridspec(max(3, len(flows)), 2, width_ratios=(1.0, 1.0))
    ax_a = fig.add_subplot(grid[:, 0])
    drew = False
    panel_a = (("traditional_flow0.0", "traditional (eq. 3)", "tab:red",
                PAPER_POINT["traditional_peak_fz_N"]),
               ("proposed_flow0.0", "proposed (eqs. 21-24)", "tab:blue",
                PAPER_POINT["proposed_peak_fz_N"]))
    for v, label, colour, paper_peak in panel_a:
        vr = sr.variants.get(v)
        rec = vr.recording() if vr else None
        if not _force_curves(ax_a, rec, colour, label):
            notes.append(f"fig12: {v} not run or {FORCE_SIGNAL} not recorded")
            continue
        ax_a.axhline(abs(paper_peak), color=colour, ls=":", lw=1.0,
                     label=f"paper's peak, {label.split(' ')[0]}: {abs(paper_peak):.2f} N")
        drew = True
    ax_a.set_title("(a) 0.0 m/s, X_d on the surface: traditional vs proposed", fontsize=10)
    axes_b = []
    for row, (f, vr) in enumerate(flows):
        ax = fig.add_subplot(grid[row, 1], sharex=ax_a)
        axes_b.append(ax)
        if not _force_curves(ax, vr.recording(), _colour(f), "implicit ST"):
            notes.append(f"fig12: {vr.name} does not record {FORCE_SIGNAL}")
        else:
            drew = True
        imp = sr.variants.get(f"proposed_explicit_flow{f:.1f}")
        if imp is not None and imp.recording() is not None:
            x = _sig(imp.recording(), FORCE_SIGNAL)
            if x is not None:
                ax.plot(imp.recording().time, x, color="0.15", lw=0.8, ls="--",
                        label="printed explicit ST: true (1 ms)")
        ax.set_title(f"(b) proposed controller at {f:.1f} m/s", fontsize=10)
        ax.set_ylabel("f_n (N)")
    for ax in (ax_a, *axes_b):
        ax.axhspan(F_D_N - 1.0, F_D_N + 1.0, color="0.85", zorder=0, label="F_d = 10 N +- 1 N")
        ax.grid(alpha=0.3)
        _legend_outside(ax, fontsize=7)
    first = [_first_contact(vr.recording()) for _, vr in flows if vr.recording() is not None]
    first = [t for t in first if t is not None]
    if first:  # the approach before the touch is all zero force: start 1 s before it
        ax_a.set_xlim(left=max(0.0, min(first) - 1.0))
    ax_a.set_ylabel(FORCE_LABEL)
    ax_a.set_xlabel("time (s)")
    if axes_b:
        axes_b[-1].set_xlabel("time (s)")
    fig.suptitle("Fig. 12 analogue: contact force during point inspection "
                 "(the paper plots f_z = -f_n, the force of the tool on the pipe)")
    fig.tight_layout()
    return _save(fig, path, drew)


def fig_velocity_adaptive(sr, path: Path, notes: list[str]):
    if not _ran(sr):
        notes.append("fig13: point_inspection not run")
        return None
    vr = sr.variants.get("proposed_flow0.0")
    rec = vr.recording() if vr else None
    if rec is None:
        notes.append("fig13: proposed_flow0.0 not run")
        return None
    vz = _sig(rec, "plant.v_ee_B[3]")
    dF = _sig(rec, "adm.delta_F[3]")
    lam = _sig(rec, "adm.lambda[3]")
    for name, x in (("plant.v_ee_B[3]", vz), ("adm.delta_F[3]", dF), ("adm.lambda[3]", lam)):
        if x is None:
            notes.append(f"fig13: proposed_flow0.0 does not record {name}")
    if vz is None and dF is None and lam is None:
        return None
    t_c = _first_contact(rec)
    fig, (ax_v, ax_d) = plt.subplots(2, 1, figsize=(12, 6.5), sharex=True)
    if vz is not None:
        ax_v.plot(rec.time, vz * 1000.0, color="tab:blue", lw=0.9, label="z velocity v_z")
    ax_v.set_ylabel("v_z of the tool tip in {B} (mm/s)")
    ax_v.set_title("z-axis velocity (plant.v_ee_B[3])")
    lines = []
    if dF is not None:
        lines += ax_d.plot(rec.time, dF, color="tab:purple", lw=0.9,
                           label="adaptive term delta_F_z = lambda_z v_z (N)")
    ax_d.set_ylabel("adaptive term delta_F_z (N)")
    if lam is not None:
        ax_l = ax_d.twinx()
        lines += ax_l.plot(rec.time, lam, color="tab:green", lw=0.9, ls="--",
                           label="lambda_z = beta |F_e| (N.s/m)")
        ax_l.set_ylabel("lambda_z (N.s/m)")
    ax_d.set_title("adaptive term (adm.delta_F[3]) and its gain (adm.lambda[3])")
    ax_d.set_xlabel("time (s)")
    for ax in (ax_v, ax_d):
        if t_c is not None:
            ax.axvline(t_c, color="0.4", ls=":", lw=1.0)
        ax.grid(alpha=0.3)
    if t_c is not None:
        ax_v.plot([], [], color="0.4", ls=":", label=f"first contact, t = {t_c:.2f} s")
    _legend_outside(ax_v)
    if lines:
        ax_d.legend(lines, [ln.get_label() for ln in lines], fontsize=8, loc="upper left",
                    bbox_to_anchor=(1.08, 1.0), borderaxespad=0.0)
    fig.suptitle("Fig. 13 analogue: proposed controller, point inspection at 0.0 m/s")
    fig.tight_layout()
    return _save(fig, path)


# ----------------------------------------------------------------- Figs. 14 and 15


def _pipe_geometry():
    """(a point on the axis, unit axis, radius) of the plant's default pipe, {B}, m."""
    import mujoco

    from fmus.plant import model as pm

    m = pm.load_model()
    d = mujoco.MjData(m)
    mujoco.mj_kinematics(m, d)
    body = m.body(pm.PIPE_BODY).id
    return (d.xpos[body].copy(), d.xmat[body].reshape(3, 3)[:, 2].copy(),
            float(m.geom(pm.PIPE_BODY).size[0]))


def _below_surface(p: np.ndarray, pipe) -> np.ndarray:
    """How far each point p (3 x n, m) lies inside the pipe's surface (m; < 0 outside)."""
    c, a, r = pipe
    rel = p - c[:, None]
    radial = rel - a[:, None] * (a @ rel)
    return r - np.linalg.norm(radial, axis=0)


def fig_path(sr, path: Path, notes: list[str]):
    """One row per flow (small multiples): the path seen from above with X_d, and, against
    time, the tip's distance from X_d next to X_d's depth below the pipe surface (the straight
    chord between two waypoints on the arc runs inside the pipe: the tip cannot follow it)."""
    if not _ran(sr):
        notes.append("fig14: path_inspection not run")
        return None
    runs = _by_flow(sr, "proposed_")
    if not runs:
        notes.append("fig14: no proposed_flowX variant")
        return None
    try:
        pipe = _pipe_geometry()
    except Exception as e:  # the chord curve is an explanation, not the figure
        pipe = None
        notes.append(f"fig14: pipe geometry not available ({type(e).__name__}); no chord curve")
    fig, axes = plt.subplots(len(runs), 2, figsize=(14, 3.3 * len(runs) + 0.8), squeeze=False,
                             gridspec_kw={"width_ratios": (1.0, 1.4)})
    # X_d is the task's, the same at every flow: a run that does not record it borrows it
    desired = {}
    for f, vr in runs:
        rec = vr.recording()
        d = [_sig(rec, f"task.p_d_B[{i}]") for i in (1, 2, 3)]
        if all(x is not None for x in d):
            desired[f] = (rec.time, np.array(d))
    drew = False
    for (ax2, axe), (f, vr) in zip(axes, runs):
        rec = vr.recording()
        p = [_sig(rec, f"plant.p_ee_B[{i}]") for i in (1, 2, 3)]
        if any(x is None for x in p):
            notes.append(f"fig14: {vr.name} does not record plant.p_ee_B")
            continue
        # from the hold at contact on (task phase >= 2), when the phase is recorded: the
        # approach from the home pose would squash the path on the pipe
        phase = _sig(rec, "task.phase")
        keep = phase >= 2 if phase is not None and np.any(phase >= 2) else slice(None)
        p = np.array(p)[:, keep]
        t = rec.time[keep]
        src = desired.get(f) or next(iter(desired.values()), None)
        if src is None:
            notes.append(f"fig14: {vr.name} does not record task.p_d_B; no desired path")
            d = None
        else:
            d = np.array([np.interp(t, src[0], row) for row in src[1]])
            ax2.plot(d[1], d[0], "k--", lw=1.1, label="X_d (task): straight chords")
        ax2.plot(p[1], p[0], color=_colour(f), lw=1.0, label="tool tip")
        drew = True
        if d is not None:
            axe.plot(t, np.linalg.norm(p - d, axis=0) * 1000.0, color=_colour(f), lw=0.9,
                     label="|p_tip - X_d|")
            if pipe is not None:
                axe.plot(t, _below_surface(d, pipe) * 1000.0, color="k", lw=0.9, ls="--",
                         label="X_d below the pipe surface\n(the chord)")
                axe.plot(t, _below_surface(p, pipe) * 1000.0, color="0.5", lw=0.8, ls=":",
                         label="tip below the undeformed\nsurface")
        ax2.set_title(f"{f:.1f} m/s: seen from above (x-y plane of {{B}})", fontsize=10)
        ax2.set_xlabel("y_B, along the pipe (m)")
        ax2.set_ylabel("x_B, across (m)")
        axe.set_title(f"{f:.1f} m/s: tip against X_d and the surface", fontsize=10)
        axe.set_ylabel("mm")
        axe.set_xlabel("time (s)")
        for ax in (ax2, axe):
            ax.grid(alpha=0.3)
            _legend_outside(ax)
    fig.suptitle("Fig. 14 analogue: continuous path inspection, proposed controller, one row "
                 "per flow (from the hold at contact on, when task.phase is recorded)")
    fig.tight_layout()
    return _save(fig, path, drew)


def _segment_starts(rec):
    seg = _sig(rec, "task.segment")
    if seg is None:
        return []
    change = np.nonzero(np.diff(seg) != 0)[0] + 1
    return [(float(rec.time[i]), int(round(seg[i]))) for i in change if seg[i] > 0.5]


def fig_path_force(sr, path: Path, notes: list[str]):
    if not _ran(sr):
        notes.append("fig15: path_inspection not run")
        return None
    runs = _by_flow(sr, "proposed_")
    if not runs:
        notes.append("fig15: no proposed_flowX variant")
        return None
    fig, axes = plt.subplots(len(runs), 1, figsize=(13, 3.2 * len(runs) + 0.6), sharex=True,
                             sharey=True, squeeze=False)
    drew = False
    for ax, (f, vr) in zip(axes[:, 0], runs):
        rec = vr.recording()
        # the wrench of the pipe on the probe in {B} (f_z > 0 when pressing, the paper's f_z is
        # its negative); else the sensor estimate; the normal force if neither is recorded
        src = next((n for n in ("plant.F_contact_B", "est.F_ext_B")
                    if _sig(rec, f"{n}[3]") is not None), None)
        if src is None:
            notes.append(f"fig15: {vr.name} records neither plant.F_contact_B nor est.F_ext_B; "
                         "only the normal force is drawn")
            x = _sig(rec, "plant.contact_normal_force")
            if x is None:
                notes.append(f"fig15: {vr.name} does not record plant.contact_normal_force")
            else:
                ax.plot(rec.time, x, color="tab:blue", lw=0.9, label="normal f_n (pressing > 0)")
                drew = True
        else:
            for i, (axis, colour) in enumerate((("x", "tab:orange"), ("y", "tab:green"),
                                                ("z", "tab:blue")), 1):
                ax.plot(rec.time, rec[f"{src}[{i}]"], color=colour, lw=0.8 if i == 3 else 0.7,
                        label=f"f_{axis} ({src}[{i}])")
            drew = True
        for t, s in _segment_starts(rec):
            ax.axvline(t, color="0.4", ls=":", lw=1.0)
            ax.text(t, 0.02, f" segment {s}", transform=ax.get_xaxis_transform(), fontsize=7,
                    va="bottom")
        ax.axhspan(F_D_N - 1.0, F_D_N + 1.0, color="0.85", zorder=0, label="F_d = 10 N +- 1 N")
        ax.set_title(f"{f:.1f} m/s", fontsize=10)
        ax.set_ylabel("components of the pipe's force\non the probe in {B} (N), f_z > 0 "
                      "pressing")
        ax.grid(alpha=0.3)
        _legend_outside(ax, fontsize=7)
    axes[-1, 0].set_xlabel("time (s)")
    fig.suptitle("Fig. 15 analogue: contact forces along the path (pipe on probe, in {B}; "
                 "dotted: segment starts)")
    fig.tight_layout()
    return _save(fig, path, drew)


# ----------------------------------------------------------------- all


def still_of_arm(sr, path: Path, notes: list[str]) -> Path | None:
    """The arm of the contact experiment's proposed_flow0.0 run, drawn by MuJoCo (cosim
    replay's still)."""
    from ..replay.render import load_run, still

    vr = sr.variants.get(STILL_VARIANT) if sr is not None else None
    if vr is None or vr.error:
        notes.append(f"{path.name}: no finished {STILL_VARIANT} run to draw")
        return None
    return still(load_run(vr.out_dir), path)


def draw_all(results: dict, out_dir: Path) -> tuple[dict[str, Path | None], list[str]]:
    """Draw every figure into out_dir; a stale figure from an earlier report is removed first."""
    out_dir = Path(out_dir)
    for name in FIGURES:
        (out_dir / name).unlink(missing_ok=True)
    notes: list[str] = []
    pi, pa = results.get("point_inspection"), results.get("path_inspection")
    plan = ((FIGURES[0], fig_force_estimation, results.get("force_estimation")),
            (FIGURES[1], fig_tracking, results.get("tracking")),
            (FIGURES[2], fig_point_force, pi), (FIGURES[3], fig_velocity_adaptive, pi),
            (FIGURES[4], fig_path, pa), (FIGURES[5], fig_path_force, pa),
            (FIGURES[6], still_of_arm, pi), (FIGURES[7], still_of_arm, pa))
    figures = {}
    for name, fn, sr in plan:
        try:
            figures[name] = fn(sr, out_dir / name, notes)
        except Exception as e:  # a figure must never cost the report
            plt.close("all")
            notes.append(f"{name}: not drawn ({type(e).__name__}: {e})")
            figures[name] = None
    return figures, notes
