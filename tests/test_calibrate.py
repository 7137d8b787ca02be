"""cosim calibrate: the co-simulated calibration recovers the plant's tool and sensor offsets."""

from __future__ import annotations

import numpy as np
import pytest

from cosim.apps.paper.calibration import calibrate
from cosim.cli import main
from cosim.fmu_instance import ModelInfo
from fmus.plant import model as plant_model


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
