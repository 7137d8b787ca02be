"""paper.md of ``cosim report paper``: our numbers next to the paper's, section by section.

Every number of ours comes from the runs (:mod:`.runs`, :mod:`.sweeps`) and the checks
(:mod:`.checks`, :mod:`.speed`) the report has just made; the paper's come from
:mod:`.reference`, labelled as the paper's. Calibration numbers are read from the sidecars of
the committed calibration files (:mod:`.calibration`). The text speaks to a reader of the
report: what was run, how to read each number, and where it agrees with the paper or not.
"""

from __future__ import annotations

import datetime as _dt
import os
from pathlib import Path

from controllers.calibration import GAMMA_LAYOUT

from .calibration import calibration_files, read_calibration
from .checks import Check, improvement, magnitude_comparisons, thickness_variants
from .formatting import fmt, fmt_metric
from .reference import (CONTROLLERS, F_D_N, FLOWS, KNOWN_FAILS, MAGNITUDE_FACTOR,
                        PAPER_FORCE_EST_RANGE_N, PAPER_PATH, PAPER_POINT, PAPER_TABLE_I,
                        PAPER_TABLE_I_IMPROVEMENT, PAPER_TABLE_II, PAPER_TABLE_II_COUNTS,
                        PATH_METRICS, POINT_FAMILIES, POINT_METRICS, REPORT_BUDGET_S, SCENARIOS,
                        SETTLE_BAND_N, SPEED_RUN, SPEED_TARGET_X, TRACKING_FAMILIES, flow_key,
                        point_variant)
from .experiments import ScenarioResult, missing
from .speed import speed_check

#: Markdown notes the scenario authors write next to their scenarios (linked from paper.md).
NOTES_DOCS = ("docs/paper/contact.md", "docs/paper/free_and_gauge.md")


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join(" --- " for _ in header) + "|"]
    lines += ["| " + " | ".join(str(c) for c in r) + " |" for r in rows]
    return lines


def _not_run(sr: ScenarioResult | None, name: str) -> list[str]:
    if sr is None:
        return [f"**Not run**: {name} is not part of this report.", ""]
    if sr.status == "not run":
        return [f"**Not run**: `scenarios/paper/{name}.yaml` does not exist yet.", ""]
    if sr.status == "load error":
        return [f"**Not run (load error)**: {sr.problem}", ""]
    return ["**Not run**: the scenario has no variants.", ""]


def _run_errors(sr: ScenarioResult) -> list[str]:
    errs = [f"- **run error** in `{v}`: {vr.error}" for v, vr in sr.variants.items() if vr.error]
    return errs + [""] if errs else []


def _section_generic(sr: ScenarioResult) -> list[str]:
    """Every metric of every variant (the appendix)."""
    names = sorted({k for vr in sr.variants.values() for k in vr.metrics})
    rows = [[f"`{v}`", *[fmt_metric(n, vr.metrics.get(n)) for n in names]]
            for v, vr in sr.variants.items()]
    return _table(["variant", *[f"`{n}`" for n in names]], rows) + [""]


def spec_text(sr: ScenarioResult, metric: str) -> str:
    """A metric's declaration in a few words, e.g. ``mean of est.F_ext_B[2], from 3.0 s,
    scale -1``."""
    b = sr.metric_specs.get(metric)
    if not b:
        return "not declared"
    sig = b.get("signal") or ", ".join(map(str, b.get("signals", [])))
    parts = [f"{b.get('type')} of {sig}"]
    if "sensor_rate_hz" in b:
        rate = float(b["sensor_rate_hz"])
        cut = float(b.get("sensor_cutoff_hz", rate / 4))
        parts.append(f"as a {rate:g} Hz sensor with a {cut:g} Hz anti-aliasing filter reports it")
    if "reference" in b or "references" in b:
        parts.append(f"against {b.get('reference', None) or ', '.join(map(str, b['references']))}")
    if "target" in b:
        parts.append(f"target {b['target']} +- {b.get('band')}")
    if "contact" in b:
        parts.append(f"counted from the first {b['contact']} > 0.5")
    if "when" in b:
        parts.append(f"{b.get('stat', 'mean')} at samples where {b['when']} > 0.5")
    for key, word in (("from", "from"), ("to", "to"), ("last", "last")):
        if key in b:
            parts.append(f"{word} {b[key]} s")
    if "windows" in b:
        parts.append("per window " + ", ".join(f"[{a}, {z}] s" for a, z in b["windows"]))
    if float(b.get("scale", 1.0)) != 1.0:
        parts.append(f"scale {float(b['scale']):g}")
    return ", ".join(parts)


def _declared(sr: ScenarioResult, names) -> list[str]:
    return [f"- `{m}`: {spec_text(sr, m)}" for m in names if m in sr.metric_specs] + [""]


def _introduction() -> list[str]:
    return ["## How to read this report", "",
            "Each section runs one of the paper's experiments as a co-simulation of FMUs "
            "(controllers, arm and pipe, current, gauge) and sets our numbers beside the "
            "paper's. Where the paper prints gains, the `paper_gains_*` variants use them as "
            "printed, in SI units; the other variants use gains whose deviation from the paper is "
            "argued in the notes linked at the end. Contact forces are recorded every 1 ms and "
            "given twice: the true force (`*_true_*`) and the force a 200 Hz F/T sensor behind a "
            "50 Hz anti-aliasing filter would report (`*_sensor200Hz_*`), which is what the "
            "paper's plots show; contact losses are counted at 1 ms. The plant is the one the "
            "scenarios select (see each scenario's `plant` parameters): what it idealises bounds "
            "what these numbers say about the controllers. Shape checks state what the paper "
            "shows and whether we see it; a failing check is a finding, and the known ones say "
            "why.", ""]


FORCE_COLUMNS = ("raw_bias_N", "est_bias_N", "est_range_N", "est_peak_N")


def _section_force(sr: ScenarioResult | None) -> list[str]:
    out = ["## Force estimation under flow (Sec. V-B, Figs. 7-9)", ""]
    if missing(sr):
        return out + _not_run(sr, "force_estimation")
    out += ["The arm holds still in the current. Per posture and flow, on the flow axis: the "
            "force left by the 0 m/s calibration (Fig. 8, `raw_bias_N`) and by the calibration "
            "repeated under the flow (Fig. 9: `est_bias_N`, `est_range_N` half the peak-to-peak, "
            "`est_peak_N` the largest |f|). Every calibration is held out from this evaluation "
            "(other poses, other seeds; see the calibration section). The paper gives no number "
            "for the raw bias and reports the estimate within "
            f"+-{PAPER_FORCE_EST_RANGE_N['minus_z']:.1f} N along -z and "
            f"+-{PAPER_FORCE_EST_RANGE_N['plus_x']:.1f} N along +x at 1.0 m/s, which we compare "
            "with `est_peak_N`. As the scenario declares them:", ""]
    out += _declared(sr, FORCE_COLUMNS)
    rows = []
    for d, label in (("minus_z", "-z of {S}"), ("plus_x", "+x of {S}")):
        for f in FLOWS:
            v = f"{d}_flow{flow_key(f)}"
            m = sr.variants[v].metrics if v in sr.variants else {}
            paper = f"+-{PAPER_FORCE_EST_RANGE_N[d]:.1f}" if f == 1.0 else "-"
            rows.append([label, flow_key(f), *[fmt_metric(k, m.get(k)) for k in FORCE_COLUMNS],
                         paper])
    out += _table(["flow direction", "flow (m/s)", "raw bias (N)", "estimated bias (N)",
                   "estimated half range (N)", "estimated largest abs (N)",
                   "paper: estimated within (N)"], rows)
    return out + [""] + _run_errors(sr)


def _axis_rmse(sr: ScenarioResult, variant: str) -> str:
    """The per-axis RMSE metric (``rmse_axis_mm``) of a tracking run."""
    m = sr.variants[variant].metrics if variant in sr.variants else {}
    keys = sorted(k for k in m if k.startswith("rmse") and k != "rmse_mm")
    return ", ".join(f"{fmt(m[k], 3)}" for k in keys) or "-"


def _section_table_i(sr: ScenarioResult | None) -> list[str]:
    out = ["## Table I: trajectory tracking in free space (Sec. V-C, Fig. 10)", ""]
    if missing(sr):
        rows = [[flow_key(f), label, f"{PAPER_TABLE_I[f][c]:.4f}",
                 f"{PAPER_TABLE_I_IMPROVEMENT[f][c]:.1f}%"] for f in FLOWS
                for c, label in CONTROLLERS]
        return out + _not_run(sr, "tracking") + ["The paper's Table I, for reference:", ""] \
            + _table(["flow (m/s)", "controller", "paper RMSE (mm)", "paper improvement"],
                     rows) + [""]
    out += ["Tool-tip position RMSE (mm) over the motion and improvement over CTC, ours next to "
            "the paper's. The controllers' nominal model is deliberately wrong (mass +10%, "
            "hydrodynamics +30%), the same for all. CTC and CTC-USDE share one PID with the "
            "integral action a joint servo has (a triple pole at -8 rad/s, the rate the sliding "
            "surface has with the paper's eta = 8): without it, CTC sags under the model error "
            "and any estimator looks like a 95% improvement. The paper does not give its CTC "
            "gains, so the size of the improvement depends on this choice (the notes show it "
            "for other poles); the order of the controllers is what Table I shows. The last two "
            "rows of each flow are the same CTC-USDE-ST with its super-twisting terms "
            "discretised by implicit Euler, and with the paper's printed T1, T2.", ""]
    rows = []
    rows_of = [(c, label, c) for c, label in CONTROLLERS]
    rows_of += [(prefix, f"CTC-USDE-ST ({label})", None)
                for prefix, label in TRACKING_FAMILIES.values()]
    for f in FLOWS:
        ctc = sr.metric(f"ctc_flow{flow_key(f)}", "rmse_mm")
        for prefix, label, paper_key in rows_of:
            v = f"{prefix}_flow{flow_key(f)}"
            r = sr.metric(v, "rmse_mm")
            imp = improvement(ctc, r)
            rows.append([flow_key(f), label, fmt(r, 3), _axis_rmse(sr, v),
                         "0" if prefix == "ctc" else fmt(imp, 1) + "%",
                         f"{PAPER_TABLE_I[f][paper_key]:.4f}" if paper_key else "-",
                         f"{PAPER_TABLE_I_IMPROVEMENT[f][paper_key]:.1f}%" if paper_key else "-"])
    out += _table(["flow (m/s)", "controller", "RMSE (mm)", "x / y / z RMSE (mm)",
                   "improvement", "paper RMSE (mm)", "paper improvement"], rows)
    return out + [""] + _run_errors(sr)


def _section_point(sr: ScenarioResult | None) -> list[str]:
    out = ["## Point inspection (Sec. V-D, Figs. 12-13)", ""]
    if missing(sr):
        return out + _not_run(sr, "point_inspection")
    out += [f"Desired force {F_D_N:g} N, X_d on the pipe surface for both laws. Peak force is "
            "the largest normal contact force; settle time counts from the first contact until "
            f"the force stays within +-{SETTLE_BAND_N:g} N of F_d (null: it was not within the "
            "band at the end of the run); steady error is the RMS force error over the last "
            "2 s; each is given for the true force and the 200 Hz sensor's. The paper plots f_z, "
            "the force the tool applies (negative when pressing): traditional peak "
            f"{PAPER_POINT['traditional_peak_fz_N']:.2f} N, proposed "
            f"{PAPER_POINT['proposed_peak_fz_N']:.2f} N, converging within about "
            f"{PAPER_POINT['proposed_converge_s']:g} s (no numbers at 0.5 and 1.0 m/s: higher "
            "flow increases overshoot and convergence time). Families: the implicit "
            "super-twisting with the documented gains; the same with the printed (explicit) "
            "super-twisting (`*_explicit_*`); the paper's printed gains in SI with the printed "
            "law (`paper_gains_*`); the CTC-USDE without its super-twisting, with gains tuned "
            "for it, the proposed law only (`proposed_usde_*`).", ""]
    paper_peak = {"traditional": f"{abs(PAPER_POINT['traditional_peak_fz_N']):.2f}",
                  "proposed": f"{abs(PAPER_POINT['proposed_peak_fz_N']):.2f}"}
    paper_of = {point_variant(law, fam, 0.0): law for fam in POINT_FAMILIES
                for law in ("traditional", "proposed")}
    rows = []
    for v, vr in sr.variants.items():
        m = vr.metrics
        law = paper_of.get(v)
        rows.append([f"`{v}`", fmt_metric(POINT_METRICS["peak"], m.get(POINT_METRICS["peak"])),
                     fmt(m.get("peak_force_true_N")), paper_peak.get(law, "-"),
                     fmt(m.get(POINT_METRICS["settle"])), fmt(m.get("settle_time_true_s")),
                     f"~{PAPER_POINT['proposed_converge_s']:g}" if law == "proposed" else "-",
                     fmt(m.get(POINT_METRICS["steady"])), fmt(m.get("steady_error_true_N")),
                     fmt_metric(POINT_METRICS["losses"], m.get(POINT_METRICS["losses"]))])
    out += _table(["variant", "peak, sensor (N)", "peak, true (N)", "paper peak abs(f_z) (N)",
                   "settle, sensor (s)", "settle, true (s)", "paper converge (s)",
                   "steady error, sensor (N)", "steady error, true (N)",
                   "contact losses (1 ms)"], rows)
    return out + [""] + _run_errors(sr)


def _section_depth(sweep) -> list[str]:
    out = ["## Surface-planning error: where X_d lies (Fig. 12a)", ""]
    if sweep is None:
        return out + ["**Not run**: needs `point_inspection.yaml` with its `traditional_flow0.0` "
                      "and `proposed_flow0.0` variants.", ""]
    out += ["The traditional law (eq. 3) regulates position with the stiffness Kd: its force "
            "follows where X_d lies relative to the surface. The proposed law has no stiffness on "
            "the force axis. Here X_d ends `depth` inside the pipe (a planning error of the "
            "surface position; 0 = on the surface), 0 m/s, the documented gains. The paper does "
            "not say where its X_d was; its ratio of peaks is "
            f"{abs(PAPER_POINT['traditional_peak_fz_N']) / abs(PAPER_POINT['proposed_peak_fz_N']):.2f}"
            ".", ""]
    rows = []
    for d in sweep.depths_mm:
        def val(law, metric, digits=2):
            return fmt(sweep.value(law, d, metric), digits)

        rows.append([f"{d:g}", val("traditional", POINT_METRICS["peak"]),
                     val("traditional", POINT_METRICS["steady"]),
                     val("traditional", POINT_METRICS["losses"], 0),
                     val("proposed", POINT_METRICS["peak"]),
                     val("proposed", POINT_METRICS["steady"]),
                     val("proposed", POINT_METRICS["losses"], 0), fmt(sweep.ratio(d))])
    out += _table(["depth (mm)", "traditional peak (N)", "traditional steady error (N)",
                   "traditional contact losses", "proposed peak (N)",
                   "proposed steady error (N)", "proposed contact losses",
                   "peak ratio traditional / proposed"], rows)
    errs = [f"- **run error** at {law}, {d:g} mm: {e}" for (law, d), e in sweep.errors.items()]
    return out + [""] + (errs + [""] if errs else []) + [
        "(forces as the 200 Hz sensor reports them; contact losses at 1 ms)", ""]


def _section_path(sr: ScenarioResult | None) -> list[str]:
    out = ["## Path inspection (Figs. 14-15)", ""]
    if missing(sr):
        return out + _not_run(sr, "path_inspection")
    out += ["After 5 s of pressing on the top of the pipe, the probe follows three segments on "
            "the surface with two changes of direction: 10 cm along the pipe, 5 cm around it, "
            "15 cm back, under the proposed law. The task's X_d runs along straight chords "
            "between waypoints on the surface; on the segment around the pipe the chord cuts "
            "up to 1.6 mm inside the arc, so there X_d is not a path the tip can follow: the "
            "force law keeps the probe on the surface, and the distance from X_d "
            "(`path_rmse_mm`) includes this chord error (Fig. 14 draws both). The paper "
            f"reports f_z excursions of about {abs(PAPER_PATH['segment2_fz_N']):g} N in the "
            f"second segment and {abs(PAPER_PATH['segment3_start_fz_N']):g} N at the start of the "
            f"third, re-converging after roughly {PAPER_PATH['reconverge_s']:g} s; ours are the "
            "largest f_z per segment and the time f_z needs after the start of segment 3 to stay "
            "within 10 +- 1 N (both as the 200 Hz sensor reports it).", ""]
    out += _declared(sr, ("force_rms_error_sensor200Hz_N", PATH_METRICS["segment_max"],
                          PATH_METRICS["reconverge"], "path_rmse_mm"))
    start = float((sr.metric_specs.get(PATH_METRICS["reconverge"]) or {}).get("from", 0.0))
    rows = []
    for v, vr in sr.variants.items():
        m = vr.metrics
        seg_max = m.get(PATH_METRICS["segment_max"]) or [None, None, None]
        back = m.get(PATH_METRICS["reconverge"])
        rows.append([f"`{v}`", fmt(m.get("force_rms_error_sensor200Hz_N")),
                     fmt(seg_max[1] if len(seg_max) > 1 else None),
                     f"{abs(PAPER_PATH['segment2_fz_N']):g}",
                     fmt(seg_max[2] if len(seg_max) > 2 else None),
                     f"{abs(PAPER_PATH['segment3_start_fz_N']):g}",
                     fmt(None if back is None else back - start),
                     f"~{PAPER_PATH['reconverge_s']:g}",
                     fmt_metric("path_rmse_mm", m.get("path_rmse_mm")),
                     fmt_metric("contact_losses", m.get("contact_losses"))])
    out += _table(["variant", "RMS force error per segment (N)", "largest f_z, segment 2 (N)",
                   "paper", "largest f_z, segment 3 (N)", "paper", "re-converged after (s)",
                   "paper", "path RMSE incl. chord (mm)", "contact losses (1 ms)"], rows)
    return out + [""] + _run_errors(sr)


def _section_table_ii(sr: ScenarioResult | None) -> list[str]:
    out = ["## Table II: wall thickness at 0.5 m/s (Sec. V-D)", ""]
    if missing(sr):
        rows = [[pipe, mode, f"{p['true']:.2f}", *[f"{x:.3f}" for x in p[mode]]]
                for pipe, p in PAPER_TABLE_II.items() for mode in ("point", "path")]
        return out + _not_run(sr, "thickness") + ["The paper's Table II, for reference:", ""] \
            + _table(["pipe", "mode", "paper actual (mm)", "paper min", "paper max",
                      "paper mean"], rows) + [""]
    out += [f"Point mode ({PAPER_TABLE_II_COUNTS['point']} measurements) and path mode (a "
            f"reading every 3 s, {PAPER_TABLE_II_COUNTS['path']} in all); min / max / mean in mm, "
            "ours and the paper's.", ""]
    tv = thickness_variants(sr)
    rows = []
    for pipe, p in PAPER_TABLE_II.items():
        for mode in ("point", "path"):
            v = tv.get((pipe, mode))
            m = sr.variants[v].metrics if v else {}
            rows.append([pipe, mode, fmt(m.get("true_mm"), 3) if v else "not run",
                         fmt(m.get("min_mm"), 3), fmt(m.get("max_mm"), 3),
                         fmt(m.get("mean_mm"), 3), fmt(m.get("n_valid"), 0),
                         f"{p['true']:.2f}", *[f"{x:.3f}" for x in p[mode]],
                         str(PAPER_TABLE_II_COUNTS[mode])])
    out += _table(["pipe", "mode", "true (mm)", "min", "max", "mean", "n", "paper actual",
                   "paper min", "paper max", "paper mean", "paper n"], rows)
    others = [v for v in sr.variants if v not in tv.values()]
    if others:
        out += ["", "Other variants: " + ", ".join(f"`{v}`" for v in others)]
    return out + [""] + _run_errors(sr)


def _section_calibration(paper_dir: Path) -> list[str]:
    out = ["## F/T calibration (eqs. 7-12)", ""]
    files = calibration_files(paper_dir)
    if not files:
        return out + ["**Not found**: no calibration file under `scenarios/paper/calibration/`.",
                      ""]
    out += ["Committed inputs (made by `cosim calibrate` and "
            "`scenarios/paper/calibration/flow_calibrations.py`), not re-run by the report. "
            f"gamma = {GAMMA_LAYOUT}. Held out: the smallest joint distance of a calibration "
            "pose from the posture the force estimation is evaluated at, and the seeds of the "
            "flow and the sensor noise against the evaluation's.", ""]
    texts = {n: (paper_dir / f"{n}.yaml").read_text() for n in SCENARIOS
             if (paper_dir / f"{n}.yaml").exists()}
    rows = []
    for p in files:
        c = read_calibration(p)
        users = [n for n, t in texts.items() if p.name in t]
        rows.append([f"`{p.name}`", "[" + ", ".join(f"{g:.4g}" for g in c["gamma"]) + "]",
                     fmt(c["residual_force_N"], 4), fmt(c["residual_torque_Nm"], 5),
                     fmt(c["poses"], 0), fmt(c["condition"]), _held_out_text(c["metadata"]),
                     ", ".join(users) or "-", "; ".join(c["notes"]) or "-"])
    out += _table(["file", "gamma", "fit residual force (N)", "fit residual torque (N.m)",
                   "poses", "condition", "held out", "used by", "how"], rows)
    return out + [""]


def _held_out_text(meta: dict) -> str:
    held = meta.get("held_out")
    if not held:
        return "not recorded"
    blocks = held.values() if "nearest_pose_rad" not in held else [held]
    gap = min(b.get("nearest_pose_rad", float("inf")) for b in blocks)
    seeds = meta.get("seeds", {})
    evaluation = next(iter(blocks)).get("evaluation_seeds", {})
    return (f"nearest pose {gap:.2f} rad; seeds "
            + ", ".join(f"{k} {v} (eval. {evaluation.get(k, '-')})" for k, v in seeds.items()))


def _verdict_cell(c: Check) -> str:
    if c.verdict in ("FAIL", "ERROR"):
        return f"**{c.verdict}**" + (" (documented)" if c.key in KNOWN_FAILS else "")
    if c.verdict == "PASS" and c.key in KNOWN_FAILS:
        return "PASS (documented as failing: the notes are out of date)"
    return c.verdict


def _section_checks(checks: list[Check]) -> list[str]:
    out = ["## Shape checks: does the simulation show what the paper shows?", ""]
    rows = [[_verdict_cell(c), c.requirement, c.detail,
             KNOWN_FAILS.get(c.key, "-") if c.verdict != "PASS" else "-"] for c in checks]
    return out + _table(["verdict", "requirement", "numbers", "why it fails"], rows) + [""]


def _section_disagreements(results: dict[str, ScenarioResult], checks: list[Check],
                           root: Path, out_dir: Path) -> list[str]:
    out = ["## Where the simulation disagrees with the paper", ""]
    fails = [c for c in checks if c.verdict in ("FAIL", "ERROR")]
    if fails:
        out += ["Shape checks that fail (ERROR: a run they need did not complete):", ""]
        out += [f"- **{c.requirement}**: {c.detail}"
                + (f". Why: {KNOWN_FAILS[c.key]}" if c.key in KNOWN_FAILS else
                   ". Not documented yet.") for c in fails]
    else:
        out += ["No shape check fails" + (" (some were not run)." if any(
            c.verdict == "NOT RUN" for c in checks) else ".")]
    far = [(q, o, p) for q, o, p in magnitude_comparisons(results)
           if p and not (1 / MAGNITUDE_FACTOR <= o / p <= MAGNITUDE_FACTOR)]
    out += ["", f"Numbers of ours more than {MAGNITUDE_FACTOR:g}x away from the paper's "
            "counterpart (the shape checks compare shapes, these are magnitudes):", ""]
    out += [f"- {q}: ours {fmt(o, 3)}, paper {p:g} ({o / p:.2f}x)" for q, o, p in far] or [
        "- none"]
    out += ["", "What each scenario runs and how its gains deviate from the paper's (each "
            "scenario's `description`):", ""]
    for name in SCENARIOS:
        sr = results.get(name)
        if sr is None or sr.status != "run":
            out.append(f"- `{name}`: not run.")
        else:
            out.append(f"- `{name}`: {sr.description or '(no description)'}")
    out.append("")
    docs = []
    for d in NOTES_DOCS:
        p = root / d
        rel = _relpath(p, out_dir)
        docs.append(f"- [{d}]({rel})" + ("" if p.exists() else " (not written yet)"))
    return out + ["The reasons in full, with the measurements behind them:", ""] + docs + [""]


def _relpath(target: Path, start: Path) -> str:
    """target relative to start when both are inside the project, else absolute."""
    from fmus.paths import project_root

    root = project_root().resolve()
    t, s = Path(target).resolve(), Path(start).resolve()
    if t.is_relative_to(root) and s.is_relative_to(root):
        return os.path.relpath(t, s)
    return str(t)


def speed_rows(results: dict[str, ScenarioResult]) -> list[list[str]]:
    rows = []
    for name, sr in results.items():
        for v, vr in sr.variants.items():
            r = vr.run
            rows.append([f"`{name}`", f"`{v}`", fmt(r.get("sim_time_s"), 1),
                         fmt(r.get("wall_time_s"), 2), fmt(r.get("init_time_s"), 2),
                         fmt(vr.real_time_factor, 1)])
    return rows


def _section_speed(results, workers: int, wall: float, speed: dict | None) -> list[str]:
    sc = speed_check(results, speed)
    out = ["## Speed", ""]
    if speed is not None and speed.get("run"):
        r = speed["run"]
        load = speed.get("load_before")
        loop = r.get("wall_time_s") or 0.0
        out += [f"Benchmark: `{SPEED_RUN[0]}` variant `{SPEED_RUN[1]}` (every block at a 1 ms "
                "communication step) run again alone after the others, as a fresh CLI call "
                f"(`{speed['command']}`): {fmt(r.get('sim_time_s'), 1)} s simulated in "
                f"{fmt(loop, 2)} s of stepping loop; the whole CLI call took "
                f"{speed['cli_wall_s']:.2f} s, so start-up, checks, initialisation "
                f"({fmt(r.get('init_time_s'), 2)} s) and writing results added "
                f"{speed['cli_wall_s'] - loop:.2f} s around the loop"
                + (f". The 1-minute load average before it was {load:.2f} on "
                   f"{os.cpu_count()} cores (other processes share the machine)"
                   if load is not None else "") + ".", ""]
    out += [f"**{sc.verdict}**: {sc.requirement}: {sc.detail} (target {SPEED_TARGET_X:g}x).", "",
            f"Real-time factor (simulated time / wall time of the stepping loop, from each "
            f"`run.json`) of every run of the report; these ran {workers} at a time.", ""]
    out += _table(["scenario", "variant", "simulated (s)", "loop wall (s)", "init (s)",
                   "x real time"], speed_rows(results))
    verdict = "within" if wall <= REPORT_BUDGET_S else "over"
    out += ["", f"Total wall time of this report: {wall:.1f} s ({verdict} the "
            f"{REPORT_BUDGET_S:g} s budget; Python start-up before the report began is not "
            "included).", ""]
    return out


def _section_figures(figures: dict[str, Path | None], notes: list[str]) -> list[str]:
    out = ["## Figures", ""]
    for name, path in figures.items():
        out.append(f"- `{name}`" + (f": ![{name}]({path.name})" if path else ": not drawn"))
    if notes:
        out += ["", "Figure notes (signals a scenario does not record are skipped):", ""]
        out += [f"- {n}" for n in notes]
    return out + [""]


def write_paper_md(out_dir: Path, paper_dir: Path, results: dict[str, ScenarioResult],
                   checks: list[Check], figures: dict, fig_notes: list[str], workers: int,
                   wall: float, errors: list[str], speed: dict | None = None,
                   depth_sweep=None, partial: bool = False) -> Path:
    from fmus.paths import project_root

    now = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    n_runs = sum(len(s.variants) for s in results.values())
    n_sweep = len(depth_sweep.metrics) if depth_sweep is not None else 0
    lines = ["# Reproducing the paper: robust admittance control of an underwater manipulator",
             "", f"Generated by `cosim report paper` on {now}: {n_runs} runs of the scenarios in "
             f"`{_relpath(paper_dir, out_dir)}` and {n_sweep} of the surface-planning sweep, on "
             f"{workers} worker processes. Every number labelled ours comes from these runs "
             "(`metrics.json`, `runs/`); the paper's numbers are labelled as the paper's.", ""]
    if partial:
        lines += ["**PARTIAL REPORT: interrupted by Ctrl-C.** Runs that had not finished are "
                  "\"not run: interrupted\"; the surface-planning sweep and the speed benchmark "
                  "may be missing, and shape checks over missing runs say so. Run the command "
                  "again for the whole report.", ""]
    status = [[f"`{n}`", results[n].status if n in results else "not run",
               str(len(results[n].variants)) if n in results else "0"] for n in SCENARIOS]
    lines += _table(["scenario", "status", "variants run"], status) + [""]
    if errors:
        lines += ["**Errors**:", ""] + [f"- {e}" for e in errors] + [""]
    lines += _introduction()
    lines += _section_checks(checks)
    lines += _section_calibration(paper_dir)
    lines += _section_force(results.get("force_estimation"))
    lines += _section_table_i(results.get("tracking"))
    lines += _section_point(results.get("point_inspection"))
    lines += _section_depth(depth_sweep)
    lines += _section_path(results.get("path_inspection"))
    lines += _section_table_ii(results.get("thickness"))
    lines += _section_disagreements(results, checks, project_root(), out_dir)
    lines += _section_figures(figures, fig_notes)
    lines += _section_speed(results, workers, wall, speed)
    lines += ["## Appendix: every metric of every run", "",
              "The same numbers as `metrics.json`, per scenario.", ""]
    for name, sr in results.items():
        if sr.variants:
            lines += [f"### {name}", ""] + _section_generic(sr)
            lines += [f"- `{m}`: {spec_text(sr, m)}" for m in sr.metric_specs] + [""]
    path = out_dir / "paper.md"
    path.write_text("\n".join(lines))
    return path
