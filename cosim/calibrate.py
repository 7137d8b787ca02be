"""``cosim calibrate``: identify the F/T sensor's tool parameters gamma (paper eqs. 7-12) in
co-simulation.

The arm (plant FMU) is held by the position controller FMU at a set of static poses, one after
the other (events change the joint reference q_c); the flow FMU sets the current (0 m/s as in
the paper). For each pose, the raw wrench ft_raw_S and the joint angles are averaged over the
last part of the hold, when the arm is at rest; the least-squares fit of eqs. (9)-(12) gives
gamma, written as a parameter file (``gamma: [...]``) that scenarios load with
``parameters_file:`` on their ft_estimator component. The generated scenario is kept next to
the parameter file so that the calibration can be re-run and inspected.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from .errors import CosimError
from .master import Master
from .scenario import load_scenario, resolve


@dataclass
class CalibrationRun:
    gamma: np.ndarray
    residual_force_N: float
    residual_torque_Nm: float
    condition: float
    parameter_file: Path
    scenario_file: Path
    poses_measured: np.ndarray


def calibration_scenario(poses: np.ndarray, hold: float, flow_speed: float,
                         plant_parameters: dict | None = None) -> dict:
    """The co-simulation that visits every pose; a plain scenario document."""
    events = [{"at": round(i * hold, 6), "set": {"hold.q_c": [float(x) for x in pose]}}
              for i, pose in enumerate(poses) if i > 0]
    return {
        "name": "ft_calibration",
        "description": "static poses for the F/T tool-parameter calibration (paper Sec. III)",
        "stop_time": round(len(poses) * hold, 6),
        "step": 0.001,
        "components": {
            "plant": {"fmu": "plant",
                      "parameters": {"q0": [float(x) for x in poses[0]],
                                     **(plant_parameters or {})}},
            "flow": {"fmu": "flow", "step": 0.01, "parameters": {"mean_speed": flow_speed}},
            "hold": {"fmu": "position_controller",
                     "parameters": {"mode": 1, "q_c": [float(x) for x in poses[0]],
                                    "qd_c": 0.0, "qdd_c": 0.0, "F_ext_B": 0.0}},
        },
        "connections": ["plant.q -> hold.q", "plant.qd -> hold.qd", "hold.tau -> plant.tau",
                        "flow.v_current_B -> plant.v_current_B"],
        "events": events,
        "record": {"interval": 0.01, "variables": ["plant.q", "plant.ft_raw_S", "plant.qd"]},
    }


def calibrate(out: Path, poses=None, hold: float = 3.0, settle: float = 2.0,
              flow_speed: float = 0.0, sets: list[str] | None = None) -> CalibrationRun:
    from controllers import calibration
    from controllers.robot_model import RobotModel

    poses = np.asarray(calibration.default_poses() if poses is None else poses, dtype=float)
    if poses.ndim != 2 or poses.shape[1] != 6 or len(poses) < 4:
        raise CosimError("calibrate: poses must be a list of at least 4 joint vectors of 6 "
                         "angles (rad)")
    if not 0 < settle < hold:
        raise CosimError(f"calibrate: need 0 < settle ({settle}) < hold ({hold}) seconds")
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    scenario_file = out.with_name(out.stem + "_scenario.yaml")
    doc = calibration_scenario(poses, hold, flow_speed)
    for item in sets or []:  # written into the scenario so that it re-runs as it ran
        key, _, text = item.partition("=")
        comp, _, var = key.strip().partition(".")
        if comp not in doc["components"] or not var:
            raise CosimError(f"calibrate: --set {item}: expected plant|flow|hold.variable=value")
        doc["components"][comp].setdefault("parameters", {})[var] = yaml.safe_load(text)
    scenario_file.write_text(yaml.safe_dump(doc, sort_keys=False))
    rec, stats = Master(resolve(load_scenario(scenario_file))).run()
    if stats.error:
        raise CosimError(f"calibrate: the co-simulation failed: {stats.error}")
    t = rec.time
    q_cols = [f"plant.q[{i}]" for i in range(1, 7)]
    w_cols = [f"plant.ft_raw_S[{i}]" for i in range(1, 7)]
    qd_cols = [f"plant.qd[{i}]" for i in range(1, 7)]
    q_mean, w_mean = [], []
    for i in range(len(poses)):
        win = (t >= i * hold + settle - 1e-9) & (t < (i + 1) * hold - 1e-9)
        speed = np.max(np.abs(np.column_stack([rec[c][win] for c in qd_cols])))
        if speed > 0.02:
            raise CosimError(f"calibrate: the arm is still moving at pose {i + 1} "
                             f"(|qd| up to {speed:.3g} rad/s); use a longer --hold/--settle")
        q_mean.append([float(np.mean(rec[c][win])) for c in q_cols])
        w_mean.append([float(np.mean(rec[c][win])) for c in w_cols])
    model = RobotModel.from_mjcf()
    try:
        result = calibration.calibrate_joint_poses(np.array(q_mean), np.array(w_mean), model)
    except calibration.IllConditionedPoses as e:
        raise CosimError(f"calibrate: {e}") from None
    note = (f"cosim calibrate: {len(poses)} poses, hold {hold} s (mean over the last "
            f"{hold - settle} s), current {flow_speed} m/s; scenario {scenario_file.name}")
    calibration.write_parameter_file(result, out, note=note)
    res_f, res_t = result.residual
    return CalibrationRun(np.asarray(result.gamma), res_f, res_t, result.condition, out,
                          scenario_file, np.array(q_mean))
