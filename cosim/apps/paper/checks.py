"""Shape checks: does our run show what the paper shows (issue 5, "What the results must show")?

Each check is a requirement, a verdict (PASS, FAIL, NOT RUN, or ERROR when a run it needs
stopped on an error) and the numbers behind it. A FAIL is a finding about the simulation, not an
error of the report. :func:`magnitude_comparisons` pairs our numbers with the paper's where both
exist, for the "disagrees with the paper" section.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from .formatting import fmt
from .reference import (CONTROLLERS, F_D_N, FLOWS, FORCE_EST_BIAS_MAX_N, PAPER_FORCE_EST_RANGE_N,
                        PAPER_POINT, PAPER_TABLE_I, PAPER_TABLE_II, PEAK_RATIO_MIN,
                        SETTLE_BAND_N, SETTLE_WITHIN_S, THICKNESS_PATH_TOL_MM,
                        THICKNESS_POINT_TOL_MM, USDE_MIN_IMPROVEMENT_PCT, flow_key)
from .runs import ScenarioResult, missing


@dataclass
class Check:
    requirement: str
    verdict: str  # PASS, FAIL, NOT RUN, ERROR (a run it needs stopped on an error)
    detail: str


def verdict(ok: bool) -> str:
    return "PASS" if ok else "FAIL"


def check_table_i(sr: ScenarioResult | None) -> list[Check]:
    req_order = ("Table I: RMSE of CTC > CTC-USDE > CTC-USDE-ST at every flow")
    req_usde = (f"Table I: CTC-USDE improves on CTC by at least {USDE_MIN_IMPROVEMENT_PCT:g}% "
                "at every flow")
    req_flow = "Table I: RMSE grows with flow speed (each controller)"
    if missing(sr):
        return [Check(r, "NOT RUN", "tracking.yaml not run") for r in (req_order, req_usde,
                                                                        req_flow)]
    rm = {f: {c: sr.metric(f"{c}_flow{flow_key(f)}", "rmse_mm") for c, _ in CONTROLLERS}
          for f in FLOWS}
    checks = []
    parts, ok = [], True
    for f in FLOWS:
        a, b, c = (rm[f][k] for k, _ in CONTROLLERS)
        good = None not in (a, b, c) and a > b > c
        ok &= good
        parts.append(f"{flow_key(f)} m/s: {fmt(a, 3)} > {fmt(b, 3)} > {fmt(c, 3)} mm "
                     f"{'yes' if good else 'no'}")
    checks.append(Check(req_order, verdict(ok), "; ".join(parts)))
    parts, ok = [], True
    for f in FLOWS:
        a, b = rm[f]["ctc"], rm[f]["ctc_usde"]
        imp = improvement(a, b)
        good = imp is not None and imp >= USDE_MIN_IMPROVEMENT_PCT
        ok &= good
        parts.append(f"{flow_key(f)} m/s: {fmt(imp, 1)}%")
    checks.append(Check(req_usde, verdict(ok), "; ".join(parts)))
    parts, ok = [], True
    for c, label in CONTROLLERS:
        seq = [rm[f][c] for f in FLOWS]
        good = None not in seq and all(x < y for x, y in zip(seq, seq[1:]))
        ok &= good
        parts.append(f"{label}: {' < '.join(fmt(x, 3) for x in seq)} mm "
                     f"{'yes' if good else 'no'}")
    checks.append(Check(req_flow, verdict(ok), "; ".join(parts)))
    return checks


def improvement(ctc, other):
    """Improvement over CTC in percent, 100 (1 - other / ctc)."""
    if ctc is None or other is None or ctc <= 0:
        return None
    return 100.0 * (1.0 - other / ctc)


def check_point(sr: ScenarioResult | None) -> list[Check]:
    req_peak = (f"Fig. 12: traditional peak contact force >= {PEAK_RATIO_MIN:g}x the proposed "
                "one (0 m/s)")
    req_settle = (f"Fig. 12: proposed settles within +-{SETTLE_BAND_N:g} N of {F_D_N:g} N within "
                  f"{SETTLE_WITHIN_S:g} s of first contact at every flow")
    req_loss = "Fig. 12: no contact loss in point inspection (proposed, every flow)"
    if missing(sr):
        return [Check(r, "NOT RUN", "point_inspection.yaml not run")
                for r in (req_peak, req_settle, req_loss)]
    trad = sr.metric("traditional_flow0.0", "peak_force_N")
    prop = sr.metric("proposed_flow0.0", "peak_force_N")
    ratio = trad / prop if trad is not None and prop else None
    p_trad, p_prop = (abs(PAPER_POINT[k]) for k in ("traditional_peak_fz_N", "proposed_peak_fz_N"))
    checks = [Check(req_peak, verdict(ratio is not None and ratio >= PEAK_RATIO_MIN),
                    f"traditional {fmt(trad)} N, proposed {fmt(prop)} N, ratio {fmt(ratio)} "
                    f"(paper: {p_trad:.2f} / {p_prop:.2f} N = {p_trad / p_prop:.2f})")]
    parts, ok = [], True
    for f in FLOWS:
        st = sr.metric(f"proposed_flow{flow_key(f)}", "settle_time_s")
        good = st is not None and st <= SETTLE_WITHIN_S
        ok &= good
        parts.append(f"{flow_key(f)} m/s: {fmt(st)} s")
    checks.append(Check(req_settle, verdict(ok), "; ".join(parts)))
    parts, ok = [], True
    for f in FLOWS:
        n = sr.metric(f"proposed_flow{flow_key(f)}", "contact_losses")
        good = n is not None and n == 0
        ok &= good
        parts.append(f"{flow_key(f)} m/s: {fmt(n, 0)}")
    checks.append(Check(req_loss, verdict(ok), "; ".join(parts)))
    return checks


def check_force_estimation(sr: ScenarioResult | None) -> list[Check]:
    req = (f"Force estimation: flow-induced bias removed to within +-{FORCE_EST_BIAS_MAX_N:g} N "
           "at 1.0 m/s (both postures)")
    if missing(sr):
        return [Check(req, "NOT RUN", "force_estimation.yaml not run")]
    parts, ok = [], True
    for d in ("minus_z", "plus_x"):
        raw = sr.metric(f"{d}_flow1.0", "raw_bias_N")
        est = sr.metric(f"{d}_flow1.0", "est_bias_N")
        good = est is not None and abs(est) <= FORCE_EST_BIAS_MAX_N
        ok &= good
        parts.append(f"{d}: raw bias {fmt(raw)} N -> estimated {fmt(est)} N")
    return [Check(req, verdict(ok), "; ".join(parts))]


def thickness_variants(sr: ScenarioResult) -> dict[tuple[str, str], str]:
    """(pipe key as in PAPER_TABLE_II, mode) -> variant name, from names like ss1.8_point."""
    out = {}
    for v in sr.variants:
        m = re.fullmatch(r"(ss|pvc)(\d+(?:\.\d+)?)_(point|path)", v)
        if m:
            out[(f"{m[1]}{float(m[2]):.1f}", m[3])] = v
    return out


def check_thickness(sr: ScenarioResult | None) -> list[Check]:
    req_point = (f"Table II: point-mode readings within {THICKNESS_POINT_TOL_MM:g} mm of the "
                 "true wall")
    req_path = (f"Table II: path-mode readings within {THICKNESS_PATH_TOL_MM:g} mm of the true "
                "wall (the paper's largest path deviation is 0.24 mm)")
    if missing(sr):
        return [Check(r, "NOT RUN", "thickness.yaml not run") for r in (req_point, req_path)]
    tv = thickness_variants(sr)
    checks = []
    for mode, req, tol in (("point", req_point, THICKNESS_POINT_TOL_MM),
                           ("path", req_path, THICKNESS_PATH_TOL_MM)):
        parts, ok, any_ = [], True, False
        for pipe in PAPER_TABLE_II:
            v = tv.get((pipe, mode))
            if v is None:
                continue
            any_ = True
            m = sr.variants[v].metrics
            lo, hi, true = m.get("min_mm"), m.get("max_mm"), m.get("true_mm")
            if None in (lo, hi, true):
                ok = False
                parts.append(f"{pipe}: no reading (n_valid {fmt(m.get('n_valid'), 0)})")
                continue
            dev = max(abs(lo - true), abs(hi - true))
            ok &= dev <= tol + 1e-9
            parts.append(f"{pipe}: {fmt(lo, 3)}..{fmt(hi, 3)} vs {fmt(true, 3)} mm "
                         f"(dev {fmt(dev, 3)}, n {fmt(m.get('n_valid'), 0)})")
        checks.append(Check(req, verdict(ok and any_) if any_ else "NOT RUN",
                            "; ".join(parts) or f"no {mode}-mode variant"))
    return checks


def shape_checks(results: dict[str, ScenarioResult]) -> list[Check]:
    out = []
    for name, fn in (("tracking", check_table_i), ("point_inspection", check_point),
                     ("force_estimation", check_force_estimation), ("thickness", check_thickness)):
        sr = results.get(name)
        failed = [v for v, vr in sr.variants.items() if vr.error] if sr else []
        for c in fn(sr):
            if failed and c.verdict != "PASS":  # not a finding: the runs did not complete
                c = Check(c.requirement, "ERROR",
                          f"runs of {', '.join(failed)} stopped on an error; {c.detail}")
            out.append(c)
    return out


def magnitude_comparisons(results: dict[str, ScenarioResult]) -> list[tuple[str, float, float]]:
    """(quantity, ours, paper's) for every number of ours with a direct counterpart in the
    paper (Table I, point-inspection peaks and convergence, the estimate's range)."""
    rows = []
    tr = results.get("tracking")
    if not missing(tr):
        for f in FLOWS:
            for c, label in CONTROLLERS:
                ours = tr.metric(f"{c}_flow{flow_key(f)}", "rmse_mm")
                if ours is not None:
                    rows.append((f"Table I RMSE, {label} at {flow_key(f)} m/s (mm)", ours,
                                 PAPER_TABLE_I[f][c]))
    pi = results.get("point_inspection")
    if not missing(pi):
        for v, key in (("traditional_flow0.0", "traditional_peak_fz_N"),
                       ("proposed_flow0.0", "proposed_peak_fz_N")):
            ours = pi.metric(v, "peak_force_N")
            if ours is not None:
                rows.append((f"point inspection peak force, {v} (N)", ours, abs(PAPER_POINT[key])))
        ours = pi.metric("proposed_flow0.0", "settle_time_s")
        if ours is not None:
            rows.append(("point inspection convergence, proposed_flow0.0 (s)", ours,
                         PAPER_POINT["proposed_converge_s"]))
    fe = results.get("force_estimation")
    if not missing(fe):
        for d in ("minus_z", "plus_x"):
            ours = fe.metric(f"{d}_flow1.0", "est_range_N")
            if ours is not None:
                rows.append((f"estimated force range at 1.0 m/s, {d} (N)", ours,
                             PAPER_FORCE_EST_RANGE_N[d]))
    return rows
