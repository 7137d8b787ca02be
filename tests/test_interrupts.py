"""Ctrl-C in a batch: the runs that finished are kept, the others are marked, nothing more starts.

The signal itself is tested on `cosim run` (tests/test_commands.py); here the batch layer and the
paper report are given a KeyboardInterrupt from inside the executor after the first finished
run, as Ctrl-C delivers it there.
"""

from __future__ import annotations

import json
import shutil

import pytest

from cosim.apps.paper import report
from cosim.studies import batch
from cosim.studies.executor import Executor
from fmus.paths import project_root

PAPER = project_root() / "scenarios" / "paper"
EXAMPLE = project_root() / "scenarios" / "examples" / "msd_pid.yaml"


@pytest.fixture
def interrupt_after_first_result(monkeypatch):
    """Executor.run delivers its first result, then Ctrl-C arrives."""
    real_run = Executor.run

    def run(self, specs, fmu_files, on_result, progress=False):
        def once(result):
            on_result(result)
            raise KeyboardInterrupt

        real_run(self, specs, fmu_files, once, progress)

    monkeypatch.setattr(Executor, "run", run)


def test_run_jobs_keeps_the_finished_run_and_marks_the_others(built_fmus, tmp_path,
                                                            interrupt_after_first_result):
    built_fmus["msd_plant"], built_fmus["pid"]
    jobs = [batch.Job(str(EXAMPLE), v, [], str(tmp_path / v), v) for v in ("soft", "stiff")]
    with pytest.raises(batch.BatchInterrupted) as e:
        batch.run_jobs(jobs, workers=1, progress=False)
    done = [r for r in e.value.results if r.get("status") != "interrupted"]
    left = [r for r in e.value.results if r.get("status") == "interrupted"]
    assert len(done) == 1 and len(left) == 1
    assert done[0]["error"] is None and done[0]["metrics"]
    assert left[0]["error"] == "not run: interrupted (Ctrl-C)" and left[0]["metrics"] == {}
    assert (tmp_path / done[0]["label"] / "run.json").exists()
    assert not (tmp_path / left[0]["label"]).exists()


@pytest.mark.slow
def test_report_writes_a_partial_report_and_exits_130(built_fmus, tmp_path,
                                                      interrupt_after_first_result):
    for name in ("task", "admittance", "ik", "position_controller", "ft_estimator", "plant",
                 "flow", "gauge"):
        built_fmus[name]
    paper = tmp_path / "paper"
    paper.mkdir()
    shutil.copy(PAPER / "point_inspection.yaml", paper / "point_inspection.yaml")
    shutil.copytree(PAPER / "calibration", paper / "calibration")
    out = tmp_path / "report"
    rep = report.report_paper(out, paper_dir=paper, workers=1, progress=False,
                              sets=["scenario.stop_time=6.0"])
    assert rep.interrupted and rep.exit_code == 130
    assert rep.speed is None or rep.speed.verdict != "PASS"  # no benchmark after the signal
    text = (out / "paper.md").read_text()
    assert "**PARTIAL REPORT: interrupted by Ctrl-C.**" in text
    runs = rep.scenarios["point_inspection"].variants
    finished = [v for v, r in runs.items() if r.error is None]
    assert len(finished) == 1 and len(runs) > 1
    assert all("not run: interrupted" in r.error for v, r in runs.items() if v not in finished)
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["point_inspection"][finished[0]]  # the finished run's metrics are kept
