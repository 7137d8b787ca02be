"""The Python API: cosim.simulate gives the recording and metrics `cosim run` writes, bit for
bit; cosim.load_study reads a sweep's store as a table, also as pandas would get it."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import cosim
from cosim.cli import main
from cosim.errors import ScenarioError

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "scenarios/examples/msd_pid.yaml"


def test_simulate_returns_what_cosim_run_writes(built_fmus, tmp_path):
    built_fmus["msd_plant"], built_fmus["pid"]
    res = cosim.simulate(EXAMPLE, variant="soft", set={"ctrl.kp": 300.0})
    assert main(["run", str(EXAMPLE), "--variant", "soft", "--set", "ctrl.kp=300.0",
                 "--out", str(tmp_path), "--no-progress"]) == 0
    with np.load(tmp_path / "soft" / "recording.npz") as z:
        assert np.array_equal(res.time, z["time"])
        for n in res.names:
            assert np.array_equal(res[n], z[n]), n
    written = json.loads((tmp_path / "metrics.json").read_text())["soft"]
    assert res.metrics == written and res.error is None
    arr = res.as_structured()
    assert arr.dtype.names[0] == "time" and np.array_equal(arr["plant.pos"], res["plant.pos"])


def test_simulate_takes_sets_as_a_list_and_a_stop_time(built_fmus):
    built_fmus["msd_plant"], built_fmus["pid"]
    res = cosim.simulate(EXAMPLE, sets=["ctrl.kp=300.0"], stop_time=1.0)
    assert res.time[-1] == pytest.approx(1.0)
    with pytest.raises(KeyError, match="did you mean 'plant.pos'"):
        res["plant.poss"]


def test_simulate_refuses_a_bad_value_as_the_cli_does(built_fmus):
    built_fmus["msd_plant"], built_fmus["pid"]
    with pytest.raises(ScenarioError) as e:
        cosim.simulate(EXAMPLE, sets={"ctrl.kpp": 1.0})
    assert "ctrl has no variable 'kpp'" in e.value.problems[0]


def test_load_study_gives_the_sweeps_rows_as_columns(built_fmus, tmp_path):
    built_fmus["msd_plant"], built_fmus["pid"]
    out = tmp_path / "study"
    assert main(["sweep", str(EXAMPLE), "--grid", "ctrl.kp=100,400", "--grid", "ctrl.kd=10,40",
                 "--workers", "2", "--out", str(out), "--no-progress", "--no-recordings"]) == 0
    table = cosim.load_study(out)
    assert len(table) == 4 and sorted(table.column("ctrl.kp")) == [100.0, 100.0, 400.0, 400.0]
    assert table.column("settle_time_2mm_s").dtype == np.float64
    import csv

    by_point = {r["point"]: r for r in csv.DictReader(open(out / "sweep.csv"))}
    for row in table.rows:  # the same numbers sweep.csv has
        assert float(by_point[row["label"]]["peak_position_m"]) == row["peak_position_m"]
    assert len(table.where(status="ok")) == 4
    with pytest.raises(KeyError, match="did you mean 'ctrl.kp'"):
        table.column("ctrl.kpp")
    import importlib.util

    if importlib.util.find_spec("pandas") is None:
        with pytest.raises(ImportError, match="needs pandas"):
            table.to_pandas()
    else:
        assert list(table.to_pandas()["ctrl.kd"]) == list(table.column("ctrl.kd"))


def test_load_study_names_a_folder_that_is_not_a_study(tmp_path):
    from cosim.errors import UsageError

    with pytest.raises(UsageError, match="no runs.sqlite"):
        cosim.load_study(tmp_path)
