"""``cosim report paper``: run every paper scenario, compare with the paper, write a report.

Output folder (``--out``, default ``reports/paper/``)::

    runs/<scenario>/<variant>/recording.npz, run.json   # one folder per variant run
    speed/<variant>/                                  # the benchmark run, repeated alone
    metrics.json                                      # {scenario: {variant: {metric: value}}}
    paper.md                                          # tables, shape checks, disagreements, speed
    fig*.png                                          # analogues of the paper's figures

Every number of ours in ``paper.md`` comes from the runs this command has just made; the
paper's numbers are the constants ``PAPER_*`` below (Sec. V of the paper, Tables I and II).
A scenario file that does not exist is reported as "not run"; one that cannot be loaded or a
run that stops on an error is reported and makes the command exit non-zero. Shape checks that
fail are findings, not errors.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
import re
import shutil
import time
from dataclasses import dataclass, field
from pathlib import Path

from .errors import CosimError

#: The paper scenarios, in report order (issue 5).
SCENARIOS = ("force_estimation", "tracking", "point_inspection", "path_inspection", "thickness")

#: Markdown notes the scenario authors write next to their scenarios (linked from paper.md).
NOTES_DOCS = ("docs/paper_contact.md", "docs/paper_free_and_gauge.md")

FLOWS = (0.0, 0.5, 1.0)  # m/s
CONTROLLERS = (("ctc", "CTC"), ("ctc_usde", "CTC-USDE"), ("ctc_usde_st", "CTC-USDE-ST"))

# ----------------------------------------------------------------- the paper's numbers (Sec. V)

#: Table I: tool-tip position RMSE (mm) per flow speed (m/s) and controller.
PAPER_TABLE_I = {
    0.0: {"ctc": 4.7612, "ctc_usde": 1.4168, "ctc_usde_st": 1.1700},
    0.5: {"ctc": 5.0033, "ctc_usde": 1.5043, "ctc_usde_st": 1.2501},
    1.0: {"ctc": 5.9256, "ctc_usde": 1.8161, "ctc_usde_st": 1.4906},
}
#: Table I: improvement over CTC (%) as printed.
PAPER_TABLE_I_IMPROVEMENT = {
    0.0: {"ctc": 0.0, "ctc_usde": 70.2, "ctc_usde_st": 75.4},
    0.5: {"ctc": 0.0, "ctc_usde": 69.9, "ctc_usde_st": 75.0},
    1.0: {"ctc": 0.0, "ctc_usde": 69.3, "ctc_usde_st": 74.8},
}
#: Table II (0.5 m/s flow): nominal and actual wall (mm); (min, max, mean) mm per mode.
PAPER_TABLE_II = {
    "ss1.8": {"nominal": 1.8, "true": 1.81, "point": (1.81, 1.91, 1.848),
              "path": (1.73, 1.95, 1.836)},
    "ss2.8": {"nominal": 2.8, "true": 2.84, "point": (2.82, 2.93, 2.852),
              "path": (2.77, 3.04, 2.847)},
    "ss3.8": {"nominal": 3.8, "true": 3.84, "point": (3.86, 3.96, 3.894),
              "path": (3.80, 4.06, 3.919)},
    "pvc6.0": {"nominal": 6.0, "true": 6.05, "point": (6.03, 6.15, 6.096),
               "path": (6.01, 6.29, 6.113)},
    "pvc9.0": {"nominal": 9.0, "true": 9.12, "point": (9.09, 9.23, 9.156),
               "path": (9.05, 9.30, 9.186)},
}
PAPER_TABLE_II_COUNTS = {"point": 10, "path": 18}
#: Point inspection (Fig. 12-13): peak f_z (N, the paper's sign: negative when pressing).
PAPER_POINT = {"traditional_peak_fz_N": -34.73, "proposed_peak_fz_N": -23.92,
               "proposed_converge_s": 4.0}
#: Force estimation (Fig. 9): half range of the estimated force on the flow axis at 1.0 m/s.
PAPER_FORCE_EST_RANGE_N = {"minus_z": 1.0, "plus_x": 0.6}
#: Path inspection (Fig. 15): f_z excursions (N) and time to converge after a direction change.
PAPER_PATH = {"segment2_fz_N": -20.0, "segment3_start_fz_N": -22.0, "reconverge_s": 6.0}

# ----------------------------------------------------------------- requirement thresholds (issue 5)

USDE_MIN_IMPROVEMENT_PCT = 50.0
PEAK_RATIO_MIN = 1.3
F_D_N = 10.0
SETTLE_BAND_N = 1.0
SETTLE_WITHIN_S = 5.0
FORCE_EST_BIAS_MAX_N = 1.0
THICKNESS_POINT_TOL_MM = 0.1
#: Path mode bound: the paper's largest path-mode deviation from the actual wall is 0.24 mm
#: (PVC 6.0: max 6.29 vs 6.05); we allow 0.25 mm.
THICKNESS_PATH_TOL_MM = 0.25
SPEED_TARGET_X = 25.0
SPEED_RUN = ("point_inspection", "proposed_flow0.5")
REPORT_BUDGET_S = 300.0


# ----------------------------------------------------------------- number formats (tests use them)

def fmt(x, digits: int = 2) -> str:
    """A metric as printed in paper.md: fixed decimals, "null" for a missing value."""
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "null"
    if isinstance(x, (list, tuple)):  # a per-axis or per-window metric
        return "[" + ", ".join(fmt(v, digits) for v in x) + "]"
    if isinstance(x, bool):
        return str(x)
    if isinstance(x, int) or (isinstance(x, float) and x.is_integer() and digits == 0):
        return str(int(x))
    return f"{float(x):.{digits}f}"


#: decimals used for each metric name in paper.md (default 2)
DIGITS = {"rmse_mm": 3, "min_mm": 3, "max_mm": 3, "mean_mm": 3, "true_mm": 3, "n_valid": 0,
          "contact_losses": 0, "path_rmse_mm": 3}


def fmt_metric(name: str, x) -> str:
    if name.startswith("rmse_axis_mm") or name.endswith("_mm"):
        return fmt(x, 3)
    return fmt(x, DIGITS.get(name, 2))


# ----------------------------------------------------------------- results


@dataclass
class VariantResult:
    name: str
    out_dir: Path
    metrics: dict = field(default_factory=dict)
    error: str | None = None
    run: dict = field(default_factory=dict)  # run.json
    _rec: object = None

    def recording(self):
        """The run's Recording, or None if it wrote none."""
        if self._rec is None:
            from .recording import Recording

            path = self.out_dir / "recording.npz"
            if not path.exists():
                return None
            self._rec = Recording.read_npz(path)
        return self._rec

    @property
    def real_time_factor(self):
        return self.run.get("real_time_factor")


@dataclass
class ScenarioResult:
    name: str
    file: Path
    status: str  # "run", "not run" (no file), "load error"
    description: str = ""
    problem: str | None = None
    metric_specs: dict = field(default_factory=dict)  # the scenario's metrics: declarations
    variants: dict[str, VariantResult] = field(default_factory=dict)
    variant_names: list = field(default_factory=list)  # to run (None: a scenario without any)
    stop_times: dict = field(default_factory=dict)  # variant -> simulated time (s)

    @property
    def ran(self) -> bool:
        return self.status == "run" and bool(self.variants)

    def metric(self, variant: str, name: str):
        v = self.variants.get(variant)
        return None if v is None else v.metrics.get(name)


@dataclass
class Check:
    requirement: str
    verdict: str  # PASS, FAIL, NOT RUN, ERROR (a run it needs stopped on an error)
    detail: str


@dataclass
class ReportOutcome:
    out_dir: Path
    paper_md: Path
    scenarios: dict[str, ScenarioResult]
    checks: list[Check]
    figures: dict[str, Path | None]
    wall_time_s: float
    errors: list[str]
    speed: Check | None = None

    @property
    def exit_code(self) -> int:
        ran = sum(len(s.variants) for s in self.scenarios.values())
        return 1 if self.errors or ran == 0 else 0


# ----------------------------------------------------------------- calibration files


def read_calibration(path: Path) -> dict:
    """gamma and the comment lines of a file written by controllers.calibration."""
    from controllers.calibration import read_parameter_file

    info = {"file": path, "gamma": list(read_parameter_file(path)), "residual_force_N": None,
            "residual_torque_Nm": None, "poses": None, "condition": None, "notes": []}
    for line in path.read_text().splitlines():
        if not line.startswith("#"):
            continue
        text = line.lstrip("#").strip()
        m = re.match(r"fit residual RMS: force (\S+) N, torque (\S+) N\.m", text)
        if m:
            info["residual_force_N"], info["residual_torque_Nm"] = float(m[1]), float(m[2])
            continue
        m = re.match(r"poses: (\d+)", text)
        if m:
            info["poses"] = int(m[1])
            continue
        m = re.match(r"regressor condition.*: (\S+)", text)
        if m:
            info["condition"] = float(m[1])
            continue
        if not text.startswith(("F/T sensor calibration", "gamma =")):
            info["notes"].append(text)
    return info


def calibration_files(paper_dir: Path) -> list[Path]:
    out = []
    for p in sorted((paper_dir / "calibration").glob("*.yaml")):
        try:
            if any(line.startswith("gamma:") for line in p.read_text().splitlines()):
                out.append(p)
        except OSError:
            pass
    return out


# ----------------------------------------------------------------- running


def _prepare(paper_dir: Path, names, sets) -> tuple[dict[str, ScenarioResult], list]:
    """Load and check each scenario in this process (this also builds the FMUs once, before
    the workers start); a missing file is "not run", a broken one a "load error"."""
    from .scenario import load_scenario, resolve

    results: dict[str, ScenarioResult] = {}
    for name in names:
        path = paper_dir / f"{name}.yaml"
        if not path.exists():
            results[name] = ScenarioResult(name, path, "not run",
                                           problem=f"{path.name} does not exist (yet)")
            continue
        try:
            sc = load_scenario(path, sets=sets)
            resolve(sc)
            variants = list(sc.variants) or [None]
            stop_times = {}
            for v in variants:  # a bad variant fails here, before any run
                stop_times[v] = load_scenario(path, variant=v, sets=sets).stop_time
        except CosimError as e:
            msg = "; ".join(getattr(e, "problems", None) or [str(e)])
            results[name] = ScenarioResult(name, path, "load error", problem=msg)
            continue
        results[name] = ScenarioResult(name, path, "run", description=" ".join(
            sc.description.split()), metric_specs={k: dict(v) for k, v in sc.metrics.items()},
            variant_names=variants, stop_times=stop_times)
    return results, []


def run_scenarios(paper_dir: Path, out_dir: Path, workers: int = 2, progress: bool = True,
                  sets: list[str] | None = None,
                  names=SCENARIOS) -> tuple[dict[str, ScenarioResult], list[str]]:
    """Run every variant of every existing paper scenario as one job each on ``workers``
    processes; write OUT/runs/<scenario>/<variant>/ and OUT/metrics.json."""
    from .batch import Job, run_jobs

    results, errors = _prepare(paper_dir, names, sets)
    runs_dir = out_dir / "runs"
    if runs_dir.exists():
        shutil.rmtree(runs_dir)  # stale runs of a scenario that no longer exists must not show
    jobs, length = [], {}
    for name, sr in results.items():
        if sr.status != "run":
            if sr.status == "load error":
                errors.append(f"{name}: cannot load {sr.file}: {sr.problem}")
            continue
        for v in sr.variant_names:
            label = f"{name}/{v or 'default'}"
            jobs.append(Job(str(sr.file), v, list(sets or []), str(runs_dir / label), label))
            length[label] = sr.stop_times.get(v, 0.0)
    # longest runs first, so that the workers finish together
    jobs.sort(key=lambda j: -length[j.label])
    try:
        done = run_jobs(jobs, workers=workers, progress=progress) if jobs else []
    except Exception as e:  # a worker died (e.g. a crash inside an FMU): report, do not lose it
        errors.append(f"the worker pool failed: {type(e).__name__}: {e}")
        done = [{"label": j.label, "metrics": {}, "error": "not finished: the worker pool failed",
                 "real_time_factor": None} for j in jobs]
    for job, r in zip(jobs, done):
        name, vname = job.label.split("/", 1)
        vr = VariantResult(vname, Path(job.out_dir), r["metrics"] or {}, r["error"])
        # keep recording.npz and run.json; the CSV copy of each recording would be ~90 % of
        # the folder
        (vr.out_dir / "recording.csv").unlink(missing_ok=True)
        run_json = vr.out_dir / "run.json"
        if run_json.exists():
            vr.run = json.loads(run_json.read_text())
        results[name].variants[vname] = vr
        if vr.error:
            errors.append(f"{job.label}: {vr.error}")
    for sr in results.values():  # back to the order of the scenario file
        order = [v or "default" for v in sr.variant_names]
        sr.variants = {v: sr.variants[v] for v in order if v in sr.variants}
    doc = {n: {v: vr.metrics for v, vr in sr.variants.items()} for n, sr in results.items()
           if sr.variants}
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "metrics.json").write_text(json.dumps(doc, indent=2) + "\n")
    return results, errors


# ----------------------------------------------------------------- shape checks


def _flow_key(f: float) -> str:
    return f"{f:.1f}"


def _verdict(ok: bool) -> str:
    return "PASS" if ok else "FAIL"


def _missing(sr: ScenarioResult | None) -> bool:
    return sr is None or not sr.ran


def check_table_i(sr: ScenarioResult | None) -> list[Check]:
    req_order = ("Table I: RMSE of CTC > CTC-USDE > CTC-USDE-ST at every flow")
    req_usde = (f"Table I: CTC-USDE improves on CTC by at least {USDE_MIN_IMPROVEMENT_PCT:g}% "
                "at every flow")
    req_flow = "Table I: RMSE grows with flow speed (each controller)"
    if _missing(sr):
        return [Check(r, "NOT RUN", "tracking.yaml not run") for r in (req_order, req_usde,
                                                                        req_flow)]
    rm = {f: {c: sr.metric(f"{c}_flow{_flow_key(f)}", "rmse_mm") for c, _ in CONTROLLERS}
          for f in FLOWS}
    checks = []
    parts, ok = [], True
    for f in FLOWS:
        a, b, c = (rm[f][k] for k, _ in CONTROLLERS)
        good = None not in (a, b, c) and a > b > c
        ok &= good
        parts.append(f"{_flow_key(f)} m/s: {fmt(a, 3)} > {fmt(b, 3)} > {fmt(c, 3)} mm "
                     f"{'yes' if good else 'no'}")
    checks.append(Check(req_order, _verdict(ok), "; ".join(parts)))
    parts, ok = [], True
    for f in FLOWS:
        a, b = rm[f]["ctc"], rm[f]["ctc_usde"]
        imp = improvement(a, b)
        good = imp is not None and imp >= USDE_MIN_IMPROVEMENT_PCT
        ok &= good
        parts.append(f"{_flow_key(f)} m/s: {fmt(imp, 1)}%")
    checks.append(Check(req_usde, _verdict(ok), "; ".join(parts)))
    parts, ok = [], True
    for c, label in CONTROLLERS:
        seq = [rm[f][c] for f in FLOWS]
        good = None not in seq and all(x < y for x, y in zip(seq, seq[1:]))
        ok &= good
        parts.append(f"{label}: {' < '.join(fmt(x, 3) for x in seq)} mm "
                     f"{'yes' if good else 'no'}")
    checks.append(Check(req_flow, _verdict(ok), "; ".join(parts)))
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
    if _missing(sr):
        return [Check(r, "NOT RUN", "point_inspection.yaml not run")
                for r in (req_peak, req_settle, req_loss)]
    trad = sr.metric("traditional_flow0.0", "peak_force_N")
    prop = sr.metric("proposed_flow0.0", "peak_force_N")
    ratio = trad / prop if trad is not None and prop else None
    p_trad, p_prop = (abs(PAPER_POINT[k]) for k in ("traditional_peak_fz_N", "proposed_peak_fz_N"))
    checks = [Check(req_peak, _verdict(ratio is not None and ratio >= PEAK_RATIO_MIN),
                    f"traditional {fmt(trad)} N, proposed {fmt(prop)} N, ratio {fmt(ratio)} "
                    f"(paper: {p_trad:.2f} / {p_prop:.2f} N = {p_trad / p_prop:.2f})")]
    parts, ok = [], True
    for f in FLOWS:
        st = sr.metric(f"proposed_flow{_flow_key(f)}", "settle_time_s")
        good = st is not None and st <= SETTLE_WITHIN_S
        ok &= good
        parts.append(f"{_flow_key(f)} m/s: {fmt(st)} s")
    checks.append(Check(req_settle, _verdict(ok), "; ".join(parts)))
    parts, ok = [], True
    for f in FLOWS:
        n = sr.metric(f"proposed_flow{_flow_key(f)}", "contact_losses")
        good = n is not None and n == 0
        ok &= good
        parts.append(f"{_flow_key(f)} m/s: {fmt(n, 0)}")
    checks.append(Check(req_loss, _verdict(ok), "; ".join(parts)))
    return checks


def check_force_estimation(sr: ScenarioResult | None) -> list[Check]:
    req = (f"Force estimation: flow-induced bias removed to within +-{FORCE_EST_BIAS_MAX_N:g} N "
           "at 1.0 m/s (both postures)")
    if _missing(sr):
        return [Check(req, "NOT RUN", "force_estimation.yaml not run")]
    parts, ok = [], True
    for d in ("minus_z", "plus_x"):
        raw = sr.metric(f"{d}_flow1.0", "raw_bias_N")
        est = sr.metric(f"{d}_flow1.0", "est_bias_N")
        good = est is not None and abs(est) <= FORCE_EST_BIAS_MAX_N
        ok &= good
        parts.append(f"{d}: raw bias {fmt(raw)} N -> estimated {fmt(est)} N")
    return [Check(req, _verdict(ok), "; ".join(parts))]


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
    if _missing(sr):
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
        checks.append(Check(req, _verdict(ok and any_) if any_ else "NOT RUN",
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


# ----------------------------------------------------------------- paper.md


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
    """Every metric of every variant (used for the path inspection and as an appendix)."""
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
    if float(b.get("scale", 1.0)) != 1.0:
        parts.append(f"scale {float(b['scale']):g}")
    return ", ".join(parts)


FORCE_COLUMNS = ("raw_bias_N", "est_bias_N", "est_range_N")


def _section_force(sr: ScenarioResult | None) -> list[str]:
    out = ["## Force estimation under flow (Sec. V-B, Figs. 7-9)", ""]
    if _missing(sr):
        return out + _not_run(sr, "force_estimation")
    extra = sorted({k for vr in sr.variants.values() for k in vr.metrics} - set(FORCE_COLUMNS))
    out += ["Per posture and flow, on the flow axis: `raw_bias_N`, the force with the 0 m/s "
            "calibration (Fig. 8); `est_bias_N` and `est_range_N`, the estimated external force "
            "(Fig. 9). The paper gives no number for the raw bias and reports the estimate "
            f"within +-{PAPER_FORCE_EST_RANGE_N['minus_z']:.1f} N along -z and "
            f"+-{PAPER_FORCE_EST_RANGE_N['plus_x']:.1f} N along +x at 1.0 m/s. As the scenario "
            "declares them:", ""]
    out += [f"- `{m}`: {spec_text(sr, m)}" for m in (*FORCE_COLUMNS, *extra)] + [""]
    rows = []
    for d, label in (("minus_z", "-z of {S}"), ("plus_x", "+x of {S}")):
        for f in FLOWS:
            v = f"{d}_flow{_flow_key(f)}"
            m = sr.variants[v].metrics if v in sr.variants else {}
            paper = f"+-{PAPER_FORCE_EST_RANGE_N[d]:.1f}" if f == 1.0 else "-"
            rows.append([label, _flow_key(f), *[fmt_metric(k, m.get(k)) for k in FORCE_COLUMNS],
                         paper, *[fmt_metric(k, m.get(k)) for k in extra]])
    out += _table(["flow direction", "flow (m/s)", "raw bias (N)", "estimated bias (N)",
                   "estimated range (N)", "paper: estimated within (N)",
                   *[f"`{k}`" for k in extra]], rows)
    return out + [""] + _run_errors(sr)


def _axis_rmse(sr: ScenarioResult, variant: str) -> str:
    """The per-axis RMSE metrics (``rmse_axis_mm...``, any naming) of a tracking run."""
    m = sr.variants[variant].metrics if variant in sr.variants else {}
    keys = sorted(k for k in m if k.startswith("rmse") and k != "rmse_mm")
    return ", ".join(f"{k} {fmt(m[k], 3)}" for k in keys) or "-"


def _section_table_i(sr: ScenarioResult | None) -> list[str]:
    out = ["## Table I: trajectory tracking in free space (Sec. V-C, Fig. 10)", ""]
    if _missing(sr):
        rows = [[_flow_key(f), label, f"{PAPER_TABLE_I[f][c]:.4f}",
                 f"{PAPER_TABLE_I_IMPROVEMENT[f][c]:.1f}%"] for f in FLOWS
                for c, label in CONTROLLERS]
        return out + _not_run(sr, "tracking") + ["The paper's Table I, for reference:", ""] \
            + _table(["flow (m/s)", "controller", "paper RMSE (mm)", "paper improvement"],
                     rows) + [""]
    out += ["Tool-tip position RMSE (mm) and improvement over CTC, ours next to the paper's. "
            "The controllers' nominal model is deliberately mismatched (mass +10%, "
            "hydrodynamics +30%), the same for all three.", ""]
    rows = []
    for f in FLOWS:
        ctc = sr.metric(f"ctc_flow{_flow_key(f)}", "rmse_mm")
        for c, label in CONTROLLERS:
            v = f"{c}_flow{_flow_key(f)}"
            r = sr.metric(v, "rmse_mm")
            imp = improvement(ctc, r)
            rows.append([_flow_key(f), label, fmt(r, 3), _axis_rmse(sr, v),
                         "0" if c == "ctc" else fmt(imp, 1) + "%",
                         f"{PAPER_TABLE_I[f][c]:.4f}",
                         f"{PAPER_TABLE_I_IMPROVEMENT[f][c]:.1f}%"])
    out += _table(["flow (m/s)", "controller", "RMSE (mm)", "per-axis RMSE (mm)",
                   "improvement", "paper RMSE (mm)", "paper improvement"], rows)
    return out + [""] + _run_errors(sr)


def _section_point(sr: ScenarioResult | None) -> list[str]:
    out = ["## Point inspection (Sec. V-D, Figs. 12-13)", ""]
    if _missing(sr):
        return out + _not_run(sr, "point_inspection")
    out += [f"Desired force {F_D_N:g} N. Peak force is the largest contact force magnitude; "
            f"settle time counts from the first contact until the force stays within "
            f"+-{SETTLE_BAND_N:g} N of F_d; steady error is the RMS force error over the last 2 s. "
            "A settle time of null means the force was not within the band at the end of the run. "
            "The paper plots f_z, the force the tool applies (negative when pressing): "
            f"traditional peak {PAPER_POINT['traditional_peak_fz_N']:.2f} N, proposed "
            f"{PAPER_POINT['proposed_peak_fz_N']:.2f} N, converging within about "
            f"{PAPER_POINT['proposed_converge_s']:g} s (no numbers at 0.5 and 1.0 m/s: higher "
            "flow increases overshoot and convergence time).", ""]
    paper_peak = {"traditional_flow0.0": f"{abs(PAPER_POINT['traditional_peak_fz_N']):.2f}",
                  "proposed_flow0.0": f"{abs(PAPER_POINT['proposed_peak_fz_N']):.2f}"}
    rows = []
    for v, vr in sr.variants.items():
        m = vr.metrics
        rows.append([f"`{v}`", fmt(m.get("peak_force_N")), paper_peak.get(v, "-"),
                     fmt(m.get("settle_time_s")),
                     f"~{PAPER_POINT['proposed_converge_s']:g}" if v == "proposed_flow0.0" else "-",
                     fmt(m.get("steady_error_N")), fmt(m.get("contact_losses"), 0)])
    out += _table(["variant", "peak force (N)", "paper peak abs(f_z) (N)", "settle time (s)",
                   "paper converge (s)", "steady error (N)", "contact losses"], rows)
    return out + [""] + _run_errors(sr)


def _section_path(sr: ScenarioResult | None) -> list[str]:
    out = ["## Path inspection (Figs. 14-15)", ""]
    if _missing(sr):
        return out + _not_run(sr, "path_inspection")
    out += ["Three segments along the pipe with a change of direction, proposed controller. The "
            f"paper reports f_z excursions of about {PAPER_PATH['segment2_fz_N']:g} N in the "
            f"second segment and {PAPER_PATH['segment3_start_fz_N']:g} N at the start of the "
            f"third, re-converging after roughly {PAPER_PATH['reconverge_s']:g} s (no RMS "
            "numbers).", ""]
    return out + _section_generic(sr) + _run_errors(sr)


def _section_table_ii(sr: ScenarioResult | None) -> list[str]:
    out = ["## Table II: wall thickness at 0.5 m/s (Sec. V-D)", ""]
    if _missing(sr):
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
    out += ["Committed inputs (made by `cosim calibrate`), not re-run by the report. gamma = "
            "[m - rho V (kg), f_off_S (N, 3), g0 (m r_g - rho V r_b)_S (N.m, 3), "
            "mu_off_S (N.m, 3)].", ""]
    texts = {n: (paper_dir / f"{n}.yaml").read_text() for n in SCENARIOS
             if (paper_dir / f"{n}.yaml").exists()}
    rows = []
    for p in files:
        c = read_calibration(p)
        users = [n for n, t in texts.items() if p.name in t]
        rows.append([f"`{p.name}`", "[" + ", ".join(f"{g:.4g}" for g in c["gamma"]) + "]",
                     fmt(c["residual_force_N"], 4), fmt(c["residual_torque_Nm"], 5),
                     fmt(c["poses"], 0), fmt(c["condition"]), ", ".join(users) or "-",
                     "; ".join(c["notes"]) or "-"])
    out += _table(["file", "gamma", "fit residual force (N)", "fit residual torque (N.m)",
                   "poses", "condition", "used by", "how"], rows)
    return out + [""]


def _section_checks(checks: list[Check]) -> list[str]:
    out = ["## Shape checks (issue 5, \"What the results must show\")", ""]
    rows = [[f"**{c.verdict}**" if c.verdict in ("FAIL", "ERROR") else c.verdict,
             c.requirement, c.detail] for c in checks]
    return out + _table(["verdict", "requirement", "numbers"], rows) + [""]


MAGNITUDE_FACTOR = 2.0


def magnitude_comparisons(results: dict[str, ScenarioResult]) -> list[tuple[str, float, float]]:
    """(quantity, ours, paper's) for every number of ours with a direct counterpart in the
    paper (Table I, point-inspection peaks and convergence, the estimate's range)."""
    rows = []
    tr = results.get("tracking")
    if not _missing(tr):
        for f in FLOWS:
            for c, label in CONTROLLERS:
                ours = tr.metric(f"{c}_flow{_flow_key(f)}", "rmse_mm")
                if ours is not None:
                    rows.append((f"Table I RMSE, {label} at {_flow_key(f)} m/s (mm)", ours,
                                 PAPER_TABLE_I[f][c]))
    pi = results.get("point_inspection")
    if not _missing(pi):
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
    if not _missing(fe):
        for d in ("minus_z", "plus_x"):
            ours = fe.metric(f"{d}_flow1.0", "est_range_N")
            if ours is not None:
                rows.append((f"estimated force range at 1.0 m/s, {d} (N)", ours,
                             PAPER_FORCE_EST_RANGE_N[d]))
    return rows


def _section_disagreements(results: dict[str, ScenarioResult], checks: list[Check],
                           root: Path, out_dir: Path) -> list[str]:
    out = ["## Where the simulation disagrees with the paper", ""]
    fails = [c for c in checks if c.verdict in ("FAIL", "ERROR")]
    if fails:
        out += ["Shape checks that fail (ERROR: a run they need did not complete):", ""]
        out += [f"- **{c.requirement}**: {c.detail}" for c in fails]
    else:
        out += ["No shape check fails" + (" (some were not run)." if any(
            c.verdict == "NOT RUN" for c in checks) else ".")]
    far = [(q, o, p) for q, o, p in magnitude_comparisons(results)
           if p and not (1 / MAGNITUDE_FACTOR <= o / p <= MAGNITUDE_FACTOR)]
    out += ["", f"Numbers of ours more than {MAGNITUDE_FACTOR:g}x away from the paper's "
            "counterpart (the shape checks compare shapes, these are magnitudes):", ""]
    out += [f"- {q}: ours {fmt(o, 3)}, paper {p:g} ({o / p:.2f}x)" for q, o, p in far] or [
        "- none"]
    out += ["", "The scenario authors' notes (each scenario's `description`; deviations from the "
            "paper's values and why):", ""]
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
    return out + ["Longer notes:", ""] + docs + [""]


def _relpath(target: Path, start: Path) -> str:
    """target relative to start when both are inside the project, else absolute."""
    import os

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


def run_speed_benchmark(results: dict[str, ScenarioResult], out_dir: Path,
                        sets: list[str] | None = None) -> dict | None:
    """Repeat the benchmark run (SPEED_RUN) alone after the pool has finished, as the README
    command ``cosim run FILE --variant V`` in a fresh process: the pool's runs share the cores
    with each other, and the benchmark also bounds the CLI's start-up around the loop."""
    import os
    import subprocess
    import sys

    sr = results.get(SPEED_RUN[0])
    if sr is None or not sr.ran or SPEED_RUN[1] not in sr.variant_names:
        return None
    folder = out_dir / "speed"
    if folder.exists():
        shutil.rmtree(folder)
    cmd = [sys.executable, "-m", "cosim.cli", "run", str(sr.file), "--variant", SPEED_RUN[1],
           "--out", str(folder), "--no-progress"]
    for item in sets or []:
        cmd += ["--set", item]
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True)
    cli_wall = time.perf_counter() - t0
    run_json = folder / SPEED_RUN[1] / "run.json"
    run = json.loads(run_json.read_text()) if run_json.exists() else {}
    (folder / SPEED_RUN[1] / "recording.csv").unlink(missing_ok=True)
    error = None
    if proc.returncode != 0:
        lines = (proc.stderr or proc.stdout).strip().splitlines()
        error = f"exit {proc.returncode}: {lines[-1] if lines else ''}"
    return {"dir": folder / SPEED_RUN[1], "error": error, "run": run, "load_before": load,
            "cli_wall_s": cli_wall, "command": "cosim " + " ".join(cmd[3:]),
            "real_time_factor": run.get("real_time_factor")}


def speed_check(results: dict[str, ScenarioResult], speed: dict | None = None) -> Check:
    req = (f"Speed: `{SPEED_RUN[0]}` `{SPEED_RUN[1]}` at least {SPEED_TARGET_X:g}x real time "
           "(run alone)")
    if speed is not None and speed.get("real_time_factor") is not None:
        return Check(req, _verdict(speed["real_time_factor"] >= SPEED_TARGET_X),
                     f"{fmt(speed['real_time_factor'], 1)}x")
    sr = results.get(SPEED_RUN[0])
    vr = sr.variants.get(SPEED_RUN[1]) if sr else None
    if vr is None or vr.real_time_factor is None:
        return Check(req, "NOT RUN", "not run")
    rt = vr.real_time_factor
    return Check(req, _verdict(rt >= SPEED_TARGET_X), f"{fmt(rt, 1)}x (in the pool: no solo run)")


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
                   f"{__import__('os').cpu_count()} cores (other processes share the machine)"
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
                   wall: float, errors: list[str], speed: dict | None = None) -> Path:
    from fmus.paths import project_root

    now = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    n_runs = sum(len(s.variants) for s in results.values())
    lines = ["# Reproducing the paper: robust admittance control of an underwater manipulator",
             "", f"Generated by `cosim report paper` on {now}: {n_runs} runs of the scenarios in "
             f"`{_relpath(paper_dir, out_dir)}` on {workers} worker processes. Every number "
             "labelled ours comes from these runs (`metrics.json`, `runs/`); the paper's numbers "
             "are labelled as the paper's.", ""]
    status = [[f"`{n}`", results[n].status if n in results else "not run",
               str(len(results[n].variants)) if n in results else "0"] for n in SCENARIOS]
    lines += _table(["scenario", "status", "variants run"], status) + [""]
    if errors:
        lines += ["**Errors**:", ""] + [f"- {e}" for e in errors] + [""]
    lines += _section_checks(checks)
    lines += _section_calibration(paper_dir)
    lines += _section_force(results.get("force_estimation"))
    lines += _section_table_i(results.get("tracking"))
    lines += _section_point(results.get("point_inspection"))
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


# ----------------------------------------------------------------- entry point


def report_paper(out_dir: Path, paper_dir: Path | None = None, workers: int = 2,
                 progress: bool = True, sets: list[str] | None = None) -> ReportOutcome:
    """Run, check, draw and write the whole paper report (see the module docstring)."""
    from fmus.paths import project_root

    from . import report_figures

    t0 = time.perf_counter()
    out_dir = Path(out_dir)
    paper_dir = Path(paper_dir) if paper_dir else project_root() / "scenarios" / "paper"
    out_dir.mkdir(parents=True, exist_ok=True)
    results, errors = run_scenarios(paper_dir, out_dir, workers, progress, sets)
    checks = shape_checks(results)
    speed = run_speed_benchmark(results, out_dir, sets)
    if speed is not None and speed["error"]:
        errors.append(f"speed benchmark run: {speed['error']}")
    figures, fig_notes = report_figures.draw_all(results, out_dir)
    wall = time.perf_counter() - t0
    paper_md = write_paper_md(out_dir, paper_dir, results, checks, figures, fig_notes, workers,
                              wall, errors, speed)
    return ReportOutcome(out_dir, paper_md, results, checks, figures, wall, errors,
                         speed_check(results, speed))
