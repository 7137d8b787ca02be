"""Tiny runs go to the workers several per Dask task, sized from a warm run's time; every run
still comes back once, with its own result, stored as it would be one per task."""

from __future__ import annotations

import sqlite3
from pathlib import Path

import numpy as np
import pytest

from cosim.studies import executor
from cosim.studies.executor import chunk_size
from cosim.studies.sweep import sweep

ROOT = Path(__file__).resolve().parents[1]


def test_chunk_size_from_the_warm_run_time_bounded_by_balance_and_the_maximum():
    assert chunk_size([], 1000, 2) == 1  # nothing measured yet: one per task
    # 5 ms warm runs (the 0.3 s cold ones say nothing): 0.25 s of work = 50 runs per task
    assert chunk_size([0.3, 0.3, 0.005], 10_000, 2) == 50
    assert chunk_size([0.0001], 10_000, 2) == executor.CHUNK_MAX
    assert chunk_size([0.005], 80, 2) == 10  # at least 4 tasks per worker for what is left
    assert chunk_size([2.0], 10_000, 2) == 1  # long runs: one per task


@pytest.mark.slow
def test_a_chunked_sweep_returns_every_run_once_as_one_per_task_does(built_fmus, tmp_path,
                                                                     monkeypatch):
    built_fmus["msd_plant"], built_fmus["pid"]
    scenario = ROOT / "scenarios/examples/msd_pid.yaml"
    points = [{"ctrl.kp": 100.0 + 5 * i} for i in range(60)]
    submitted = []
    real = executor.Executor.submit_chunk

    def spy(self, specs):
        submitted.append(len(specs))
        return real(self, specs)

    monkeypatch.setattr(executor.Executor, "submit_chunk", spy)
    chunked = sweep(scenario, points, tmp_path / "chunked", workers=2, progress=False,
                    keep_recordings=False, plot=False)
    assert submitted and max(submitted) > 1, submitted  # the rest went in chunks
    assert sum(submitted) == 60 - 4  # 2 per worker went alone, to measure a run
    monkeypatch.setattr(executor, "CHUNK_MAX", 1)
    single = sweep(scenario, points, tmp_path / "single", workers=2, progress=False,
                   keep_recordings=False, plot=False)
    a = [(label, r.status, r.metrics) for label, _, r in chunked.rows]
    b = [(label, r.status, r.metrics) for label, _, r in single.rows]
    assert a == b and all(s == "ok" for _, s, _ in a)
    with sqlite3.connect(tmp_path / "chunked" / "runs.sqlite") as c:
        assert c.execute("SELECT COUNT(*), COUNT(DISTINCT key) FROM runs").fetchone() == (60, 60)


@pytest.mark.slow
def test_a_sampled_sweep_plots_each_metric_against_each_varied_parameter(built_fmus, tmp_path):
    from cosim.studies import samplers
    from cosim.studies.plots import sensitivity

    built_fmus["msd_plant"], built_fmus["pid"]
    vary = [("plant.c", samplers.parse_distribution("uniform(1, 3)", "c")),
            ("ctrl.kp", samplers.parse_distribution("loguniform(100, 1000)", "kp"))]
    points = samplers.points([], vary, 24, "lhs", 3)
    res = sweep(ROOT / "scenarios/examples/msd_pid.yaml", points, tmp_path, workers=2,
                progress=False, keep_recordings=False)
    assert {p.name for p in res.plots} == {"sweep_histograms.png", "sweep_scatter.png"}
    # the tracking error falls with the gain, whatever the damping: the scatter's rank
    # correlation says so (drawn again here to read the numbers it titles)
    from scipy.stats import spearmanr

    kp = [pt["ctrl.kp"] for _, pt, _ in res.rows]
    err = [r.metrics["tracking_rms_error_m"] for _, _, r in res.rows]
    assert spearmanr(kp, err).statistic < -0.9
    assert sensitivity(tmp_path / "again.png", [], res.rows, ["x"]) is None


def test_a_sweep_point_records_what_cosim_run_with_its_sets_records(built_fmus, tmp_path):
    """The workers lay a point's values over a resolution they keep (Master.rerun's checks);
    the result is the run `cosim run --set` makes, bit for bit, and a value that breaks the
    scenario still fails the point as it would fail the run."""
    from cosim.cli import main

    built_fmus["msd_plant"], built_fmus["pid"]
    scenario = ROOT / "scenarios/examples/msd_pid.yaml"
    points = [{"ctrl.kp": 250.0, "plant.c": 1.5}, {"ctrl.kp": 400.0, "plant.c": 3.0},
              {"ctrl.kp": 250.0, "plant.m": 1e-300}]
    res = sweep(scenario, points, tmp_path / "sweep", workers=1, progress=False, plot=False)
    assert [r.status for _, _, r in res.rows] == ["ok", "ok", "failed"]
    for i, p in enumerate(points[:2]):
        out = tmp_path / f"run{i}"
        sets = [x for k, v in p.items() for x in ("--set", f"{k}={v}")]
        assert main(["run", str(scenario), "--variant", "base", *sets, "--out", str(out),
                     "--no-progress"]) == 0
        with np.load(tmp_path / "sweep" / f"point{i:04d}" / "recording.npz") as a, \
                np.load(out / "base" / "recording.npz") as b:
            assert sorted(a.files) == sorted(b.files)
            assert all(np.array_equal(a[k], b[k]) for k in b.files), i
    assert "became non-finite" in res.rows[2][2].error
