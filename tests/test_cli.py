"""The cosim command: build, info, validate and run on the example scenario."""

from __future__ import annotations

import json
import logging

from cosim.cli import main

from cosim_helpers import write_scenario

EXAMPLE = "scenarios/examples/msd_pid.yaml"


def test_build_reports_cached_fmus(built_fmus, capsys):
    built_fmus["gain"]
    assert main(["build", "gain"]) == 0
    assert "cached" in capsys.readouterr().out
    assert main(["build", "gian"]) == 1
    assert "did you mean 'gain'" in capsys.readouterr().err


def test_info_lists_variables_and_dependencies(built_fmus, capsys):
    assert main(["info", str(built_fmus["pid"])]) == 0
    out = capsys.readouterr().out
    assert "kp" in out and "parameter" in out
    line = next(ln for ln in out.splitlines() if ln.strip().startswith("u "))
    assert "r, y" in line


def test_validate_prints_the_order(built_fmus, capsys):
    assert main(["validate", EXAMPLE, "--variant", "soft"]) == 0
    out = capsys.readouterr().out
    assert "OK" in out and "plant -> ctrl" in out


def test_run_all_variants_writes_one_metrics_object_per_variant(built_fmus, tmp_path, capsys):
    assert main(["run", EXAMPLE, "--out", str(tmp_path), "--no-progress"]) == 0
    mets = json.loads((tmp_path / "metrics.json").read_text())
    assert set(mets) == {"base", "soft", "stiff"}  # the scenario as written, then its variants
    assert abs(mets["soft"]["final_position_m"] - 0.1) < 0.01
    assert (tmp_path / "stiff" / "run.json").exists() and (tmp_path / "base" / "run.json").exists()
    out = capsys.readouterr().out
    assert "final_position_m" in out and "soft" in out


def test_fmu_log_messages_reach_python_logging(built_fmus, tmp_path, caplog):
    path = write_scenario(tmp_path, """\
stop_time: 0.01
step: 0.001
components:
  g: {fmu: gain, step: 0.001, parameters: {u: 1.0, T_s: 0.002}}
  h: {fmu: gain, parameters: {u: 1.0}}
""")
    with caplog.at_level(logging.WARNING):
        assert main(["run", str(path), "--out", str(tmp_path / "o"), "--no-progress"]) == 1
    fmu_records = [r for r in caplog.records if r.name == "cosim.fmu.g"]
    assert any("not a whole multiple" in r.getMessage() for r in fmu_records)
    # each instance's messages reach its own logger, not the last one instantiated
    assert not any("not a whole multiple" in r.getMessage() for r in caplog.records
                   if r.name == "cosim.fmu.h")


def test_sweep_runs_the_grid_on_workers(built_fmus, tmp_path):
    import csv

    assert main(["sweep", EXAMPLE, "--variant", "soft", "--grid", "ctrl.kd=10,40",
                 "--grid", "ctrl.kp=100,400", "--workers", "2", "--out", str(tmp_path),
                 "--no-progress"]) == 0
    rows = list(csv.DictReader(open(tmp_path / "sweep.csv")))
    assert [(r["ctrl.kd"], r["ctrl.kp"]) for r in rows] == [
        ("10", "100"), ("10", "400"), ("40", "100"), ("40", "400")]
    overshoot = {(r["ctrl.kd"], r["ctrl.kp"]): float(r["peak_position_m"]) for r in rows}
    assert overshoot[("40", "100")] < overshoot[("10", "100")]  # more damping, less overshoot
    assert (tmp_path / "point0003" / "run.json").exists()


def test_grid_values_may_be_a_yaml_list_of_vectors():
    from cosim.studies.samplers import parse_grid

    assert parse_grid(["a.k=1,2.5"]) == [("a.k", [1, 2.5])]
    assert parse_grid(["a.v=[[1, 2], [3, 4]]"]) == [("a.v", [[1, 2], [3, 4]])]
