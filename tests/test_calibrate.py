"""cosim calibrate: the co-simulated calibration recovers the plant's tool and sensor offsets."""

from __future__ import annotations

import numpy as np
import pytest
import yaml

from cosim.apps.paper.calibration import calibrate
from cosim.cli import main
from cosim.fmu_instance import ModelInfo
from fmus.plant import model as plant_model


@pytest.mark.slow
def test_calibration_in_cosimulation_recovers_tool_and_offsets(built_fmus, tmp_path):
    built_fmus["plant"]
    run = calibrate(tmp_path / "gamma.yaml")
    tool = plant_model.tool_params()
    net_mass = tool.mass - 1000.0 * tool.volume  # m - rho V, kg (plant's water density)
    info = ModelInfo(built_fmus["plant"])
    bias = np.array([float(info.variables[f"ft_bias_S[{i}]"].start) for i in range(1, 7)])
    drift = np.array([float(info.variables[f"ft_drift_rate[{i}]"].start) for i in range(1, 7)])
    n_poses = len(run.poses_measured)
    t_mean = np.mean([i * 3.0 + 2.5 for i in range(n_poses)])  # centre of the averaging windows
    offset = bias + drift * t_mean  # the sensor drifts during the calibration
    assert run.gamma[0] == pytest.approx(net_mass, rel=0.02)
    np.testing.assert_allclose(run.gamma[1:4], offset[:3], atol=0.03)   # N
    np.testing.assert_allclose(run.gamma[7:10], offset[3:], atol=0.005)  # N.m
    assert run.residual_force_N < 0.1 and run.condition < 10
    assert "gamma: [" in (tmp_path / "gamma.yaml").read_text()


def test_calibrate_refuses_bad_arguments(capsys):
    assert main(["calibrate", "--hold", "1.0", "--settle", "2.0", "--out", "/tmp/x.yaml"]) == 1
    assert "settle" in capsys.readouterr().err


@pytest.mark.slow
def test_calibration_writes_its_metadata_as_data(built_fmus, tmp_path):
    """The sidecar says how the file was made; the report reads it, not comments."""
    from cosim.apps.paper.calibration import read_calibration
    from controllers.calibration import metadata_path, read_metadata

    built_fmus["plant"]
    out = tmp_path / "gamma_flow0.2.yaml"
    run = calibrate(out, flow_speed=0.2, sets=["flow.seed=7"], about={"purpose": "a test"})
    meta = read_metadata(out)
    assert metadata_path(out).name == "gamma_flow0.2.meta.json"
    assert (meta["n_poses"], meta["hold_s"], meta["settle_s"], meta["flow_speed_m_s"]) == (
        12, 3.0, 2.0, 0.2)
    assert meta["seeds"] == {"flow.seed": 7} and meta["overrides"] == ["flow.seed=7"]
    np.testing.assert_allclose(meta["poses_measured_rad"], run.poses_measured)
    assert meta["residual_rms_force_N"] == run.residual_force_N
    assert meta["scenario_file"] == run.scenario_file.name and meta["date"].endswith("Z")
    info = read_calibration(out)
    assert info["poses"] == 12 and info["condition"] == pytest.approx(run.condition)
    assert info["notes"] == ["cosim calibrate: 12 poses, hold 3.0 s (mean over the last 1.0 s), "
                             "current 0.2 m/s; scenario gamma_flow0.2_scenario.yaml",
                             "a test; made by cosim calibrate"]
    # a scenario reads every key of a parameter file as a parameter: only gamma may be there
    assert yaml.safe_load(out.read_text()) == {"gamma": [float(g) for g in run.gamma]}
