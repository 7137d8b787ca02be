"""`cosim report paper` machinery: runs, metrics.json, paper.md, figures, not-run sections."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest

from cosim.apps.paper import calibration, checks, markdown, report
from cosim.apps.paper.formatting import fmt_metric
from cosim.apps.paper.reference import PAPER_POINT, PAPER_TABLE_I, PAPER_TABLE_II, POINT_METRICS
from cosim.apps.paper.experiments import ScenarioResult, VariantResult
from cosim.cli import make_parser
from cosim.recording import Recording
from cosim.scenario import load_scenario
from fmus.paths import project_root

PAPER = project_root() / "scenarios" / "paper"
FMUS = ("task", "admittance", "ik", "position_controller", "ft_estimator", "plant", "flow", "gauge")


def _row(variant: str, metrics: dict) -> str:
    """The appendix row of a run, as paper.md must print it from metrics.json."""
    names = sorted(metrics)
    return "| " + " | ".join([f"`{variant}`", *[fmt_metric(n, metrics[n]) for n in names]]) + " |"


@pytest.fixture(scope="module")
def small_report(built_fmus, tmp_path_factory):
    """The report over a tiny paper folder: the point inspection cut to 8 s, a thickness file
    that does not load, and no other scenario."""
    for name in FMUS:
        built_fmus[name]
    paper = tmp_path_factory.mktemp("paper")
    shutil.copy(PAPER / "point_inspection.yaml", paper / "point_inspection.yaml")
    shutil.copytree(PAPER / "calibration", paper / "calibration")
    (paper / "thickness.yaml").write_text("name: thickness\ncomponents: [\n")
    out = tmp_path_factory.mktemp("report")
    rep = report.report_paper(out, paper_dir=paper, workers=2, progress=False,
                              sets=["scenario.stop_time=8.0"])
    return rep, out


@pytest.mark.slow  # the small report: 4 co-simulations
def test_runs_every_variant_and_writes_metrics_json(small_report):
    rep, out = small_report
    doc = json.loads((out / "metrics.json").read_text())
    assert list(doc) == ["point_inspection"]
    variants = list(load_scenario(PAPER / "point_inspection.yaml").variants)
    assert {"traditional_flow0.0", "proposed_flow0.0", "proposed_flow0.5",
            "proposed_flow1.0"} <= set(variants)
    assert list(doc["point_inspection"]) == variants
    for v in variants:
        run = json.loads((out / "runs" / "point_inspection" / v / "run.json").read_text())
        assert run["variant"] == v and run["error"] is None
        assert run["sim_time_s"] == pytest.approx(8.0)
        rec = Recording.read_npz(out / "runs" / "point_inspection" / v / "recording.npz")
        assert not (out / "runs" / "point_inspection" / v / "recording.csv").exists()
        assert rec.time[-1] == pytest.approx(8.0, abs=0.01)
        m = doc["point_inspection"][v]
        assert set(m) >= set(POINT_METRICS.values()) | {"peak_force_true_N"}
        assert m["peak_force_true_N"] == pytest.approx(
            np.max(np.abs(rec["plant.contact_normal_force"])))


@pytest.mark.slow  # the small report: 4 co-simulations
def test_paper_md_numbers_are_those_of_metrics_json(small_report):
    rep, out = small_report
    text = rep.paper_md.read_text()
    doc = json.loads((out / "metrics.json").read_text())
    for v, m in doc["point_inspection"].items():
        assert _row(v, m) in text.splitlines(), v
        point_row = next(line for line in text.splitlines() if line.startswith(f"| `{v}` |"))
        peak = POINT_METRICS["peak"]
        assert f"| {fmt_metric(peak, m[peak])} |" in point_row
        assert f"| {fmt_metric('contact_losses', m['contact_losses'])} |" in point_row
    # the paper's numbers, labelled as the paper's
    for paper_number in (abs(PAPER_POINT["traditional_peak_fz_N"]),
                         abs(PAPER_POINT["proposed_peak_fz_N"]), PAPER_TABLE_I[0.0]["ctc"]):
        assert f"{paper_number:g}" in text, paper_number
    # the speed section reports the benchmark run, made again alone
    bench = json.loads((out / "speed" / "proposed_flow0.5" / "run.json").read_text())
    assert bench["variant"] == "proposed_flow0.5" and bench["error"] is None
    assert f"{bench['real_time_factor']:.1f}x" in text
    assert "as a fresh CLI call (`cosim run " in text
    assert "Total wall time of this report" in text


@pytest.mark.slow  # the small report: 4 co-simulations
def test_missing_and_broken_scenarios_are_reported_not_run(small_report):
    rep, out = small_report
    text = rep.paper_md.read_text()
    for name in ("force_estimation", "tracking", "path_inspection"):
        assert rep.scenarios[name].status == "not run"
        assert f"`scenarios/paper/{name}.yaml` does not exist yet" in text
    assert rep.scenarios["thickness"].status == "load error"
    assert "Not run (load error)" in text
    assert rep.exit_code == 1 and any(e.startswith("thickness: cannot load") for e in rep.errors)
    verdicts = {c.requirement: c.verdict for c in rep.checks}
    assert all(v == "NOT RUN" for r, v in verdicts.items() if r.startswith("Table"))
    assert all(v in ("PASS", "FAIL") for r, v in verdicts.items() if r.startswith("Fig. 12"))
    # the failing checks are listed where the simulation disagrees with the paper
    disagree = text.split("## Where the simulation disagrees with the paper")[1]
    for c in rep.checks:
        if c.verdict == "FAIL":
            assert c.requirement in disagree


@pytest.mark.slow  # the small report: 4 co-simulations
def test_figures_are_pngs_and_missing_ones_are_noted(small_report):
    rep, out = small_report
    for name in ("fig12_point_force.png", "fig13_velocity_adaptive.png",
                 "still_point_inspection.png"):  # the last: the arm of proposed_flow0.0
        data = (out / name).read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 20_000
        assert rep.figures[name] == out / name
    for name in ("fig8_9_force_estimation.png", "fig10_tracking.png", "fig14_path.png",
                 "still_path_inspection.png"):
        assert rep.figures[name] is None and not (out / name).exists()
    assert "fig14: path_inspection not run" in rep.paper_md.read_text()


def _synthetic(name: str, metrics: dict[str, dict]) -> ScenarioResult:
    sr = ScenarioResult(name, Path(f"{name}.yaml"), "run")
    sr.variants = {v: VariantResult(v, Path("."), m) for v, m in metrics.items()}
    return sr


def test_table_i_checks_follow_the_numbers():
    rm = {"0.0": (5.0, 1.5, 1.2), "0.5": (5.5, 1.6, 1.3), "1.0": (6.0, 1.8, 1.4)}
    good = _synthetic("tracking", {f"{c}_flow{f}": {"rmse_mm": r[i]} for f, r in rm.items()
                                   for i, c in enumerate(("ctc", "ctc_usde", "ctc_usde_st"))})
    assert [c.verdict for c in checks.check_table_i(good)] == ["PASS"] * 3
    mags = checks.magnitude_comparisons({"tracking": good})
    assert len(mags) == 9 and ("Table I RMSE, CTC at 0.0 m/s (mm)", 5.0,
                                 PAPER_TABLE_I[0.0]["ctc"]) in mags
    good.variants["ctc_usde_st_flow1.0"].metrics["rmse_mm"] = 1.9  # worse than USDE, 1.0 m/s
    good.variants["ctc_usde_flow0.5"].metrics["rmse_mm"] = 3.0  # only 45 % better than CTC
    order, usde, flow = checks.check_table_i(good)
    assert (order.verdict, usde.verdict, flow.verdict) == ("FAIL", "FAIL", "FAIL")
    assert "1.0 m/s: 6.000 > 1.800 > 1.900 mm no" in order.detail
    assert "0.5 m/s: 45.5%" in usde.detail
    assert "CTC-USDE: 1.500 < 3.000 < 1.800 mm no" in flow.detail
    assert "CTC: 5.000 < 5.500 < 6.000 mm yes" in flow.detail
    assert [c.verdict for c in checks.check_table_i(None)] == ["NOT RUN"] * 3


def test_thickness_checks_use_the_true_wall():
    def t(lo, hi, true):
        return {"min_mm": lo, "max_mm": hi, "mean_mm": (lo + hi) / 2, "true_mm": true,
                "n_valid": 10.0}

    sr = _synthetic("thickness", {"ss1.8_point": t(1.78, 1.88, 1.81),
                                  "pvc9.0_point": t(9.10, 9.25, 9.12),
                                  "pvc9.0_path": t(9.00, 9.30, 9.12)})
    point, path, path_ideal = checks.check_thickness(sr)
    assert path_ideal.key == "table_ii_path_ideal_plant" and path_ideal.verdict == "NOT RUN"
    assert point.verdict == "FAIL" and "pvc9.0: 9.100..9.250 vs 9.120 mm (dev 0.130" in point.detail
    assert path.verdict == "PASS"
    text = "\n".join(markdown._section_table_ii(sr))
    paper = PAPER_TABLE_II["pvc9.0"]  # the paper's true wall and its point readings, Table II
    assert (f"| pvc9.0 | point | 9.120 | 9.100 | 9.250 | 9.175 | 10 | {paper['true']:g} | "
            f"{paper['point'][0]:.3f} | {paper['point'][1]:.3f} |") in text
    assert "| ss2.8 | point | not run |" in text


def test_point_checks_and_calibration_metadata():
    peak, settle, losses = (POINT_METRICS[k] for k in ("peak", "settle", "losses"))
    sr = _synthetic("point_inspection", {
        "traditional_flow0.0": {peak: 30.0, settle: None, losses: 2.0},
        "proposed_flow0.0": {peak: 20.0, settle: 3.5, losses: 0.0},
        "proposed_flow0.5": {peak: 21.0, settle: 4.5, losses: 0.0},
        "proposed_flow1.0": {peak: 22.0, settle: None, losses: 6.0}})
    peak, settle, loss = checks.check_point(sr)
    assert peak.verdict == "PASS" and "ratio 1.50" in peak.detail
    assert settle.verdict == "FAIL" and "1.0 m/s: null s" in settle.detail
    # at most 2 losses at 0 m/s and 5 at 0.5 and 1 m/s: 6 at 1 m/s fails, 5 passes
    assert loss.verdict == "FAIL" and "1.0 m/s: 6" in loss.detail
    sr.variants["proposed_flow1.0"].metrics[losses] = 5.0
    assert checks.check_point(sr)[2].verdict == "PASS"
    sr.variants["proposed_flow1.0"].error = "fmi2DoStep failed"
    by_req = {c.requirement: c for c in checks.shape_checks({"point_inspection": sr})}
    assert by_req[settle.requirement].verdict == "ERROR"  # not a finding: the run broke
    assert by_req[peak.requirement].verdict == "PASS"
    # the same ratio with the proposed law bouncing too compares two failures
    sr.variants["proposed_flow0.0"].metrics[losses] = 4.0  # more than the 2 allowed
    peak = checks.check_point(sr)[0]
    assert peak.verdict == "FAIL" and "ratio 1.50" in peak.detail
    assert "loses contact 4 times" in peak.detail
    cal = calibration.read_calibration(PAPER / "calibration" / "gamma_flow0.0.yaml")
    assert len(cal["gamma"]) == 10 and 0 < cal["residual_force_N"] < 0.5
    assert cal["poses"] == 12


def test_cli_has_the_report_command():
    args = make_parser().parse_args(["report", "paper"])
    assert (args.which, args.out, args.workers, args.no_progress) == ("paper", "reports/paper",
                                                                        2, False)
    with pytest.raises(SystemExit):
        make_parser().parse_args(["report", "other"])


def test_path_figures_from_recorded_signals(tmp_path):
    """Figs. 14-15 from synthetic recordings: drawn from what is recorded, the rest noted."""
    from cosim.apps.paper import figures as report_figures

    t = np.arange(0.0, 12.0, 0.01)
    variants = {}
    for i, flow in enumerate((0.0, 0.5, 1.0)):
        names = ["plant.p_ee_B[1]", "plant.p_ee_B[2]", "plant.p_ee_B[3]",
                 "plant.contact_normal_force", "task.segment"]
        if i < 2:  # the 1.0 m/s run records no desired path and no tangential force
            names += ["task.p_d_B[1]", "task.p_d_B[2]", "task.p_d_B[3]",
                      "plant.F_contact_B[1]", "plant.F_contact_B[2]", "plant.F_contact_B[3]"]
        rec = Recording(names, t.size)
        rec.data[:, 0] = t
        cols = {"plant.p_ee_B[1]": 0.6 + 0.01 * (t > 8), "plant.p_ee_B[2]": 0.01 * t,
                "plant.p_ee_B[3]": -0.1 + 0.0 * t,
                "plant.contact_normal_force": 10 + np.sin(t) * flow,
                "task.segment": np.floor(t / 4) + 1, "plant.F_contact_B[1]": 0.5 * np.cos(t),
                "plant.F_contact_B[2]": -0.5 + 0 * t, "plant.F_contact_B[3]": 10 + 0 * t}
        cols.update({f"task.p_d_B[{k}]": cols[f"plant.p_ee_B[{k}]"] for k in (1, 2, 3)})
        for n in names:
            rec.data[:, rec._index[n]] = cols[n]
        rec.rows = t.size
        d = tmp_path / f"proposed_flow{flow:.1f}"
        d.mkdir()
        rec.write_npz(d / "recording.npz")
        variants[d.name] = VariantResult(d.name, d, {})
    sr = ScenarioResult("path_inspection", tmp_path / "path_inspection.yaml", "run",
                        variants=variants)
    figs, notes = report_figures.draw_all({"path_inspection": sr}, tmp_path)
    for name in ("fig14_path.png", "fig15_path_force.png"):
        assert figs[name] == tmp_path / name and (tmp_path / name).stat().st_size > 20_000
    assert figs["fig12_point_force.png"] is None
    assert any("proposed_flow1.0 records neither plant.F_contact_B" in n for n in notes)
    assert not any("does not record plant.contact_normal_force" in n for n in notes)
    assert not any("does not record task.p_d_B" in n for n in notes)  # drawn from 0.0 m/s
