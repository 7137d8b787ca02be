"""Make the under-flow F/T calibrations that force_estimation.yaml uses (paper Fig. 9).

    python scenarios/paper/calibration/flow_calibrations.py            # all four files
    python scenarios/paper/calibration/flow_calibrations.py minus_z 1.0

Each is ``cosim calibrate`` (eqs. 7-12) repeated in the current of the experiment (mean speed
V along -y of {B}, 5 % Gauss-Markov turbulence, 0.5 s correlation time), with 8 poses that turn
the sensor about the flow axis y_B only (pitch joints j2, j3, j5 with j1 = 0), around the
experiment's posture. The flow then has the same direction in {S} at every pose, so its mean
load on the tool is a constant of {S} that the fit takes into f_off and mu_off. With the
default poses (which also turn the sensor about other axes) it is not a constant of {S}: the
fit leaves a 2.9 N residual and the bias (docs/paper_free_and_gauge.md).

The calibration's own hold servo is stiffer than the controller's default (Kp 256, Kd 32)
because calibrate() refuses poses where the arm still moves (|qd| > 0.02 rad/s), which the
turbulence at 1 m/s causes with the default gains.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
HOME = np.array([0.0, 0.7678, 1.4274, 0.0, 0.9463, 0.0])
MINUS_Z = np.array([0.0, 0.7678, 1.4274, np.pi / 2, np.pi / 2, 0.0])  # z_S = +y_B
PLUS_X = HOME + np.array([0, 0, 0, 0, 0, -np.pi / 2])          # x_S = -y_B
FAMILIES = {  # rotations about y_B, split over two pitch joints, rad
    "minus_z": [MINUS_Z + np.array([0, d / 2, d / 2, 0, 0, 0])
                for d in (-1.5, -1.0, -0.5, 0.0, 0.5, 1.0, 1.5, 2.0)],
    "plus_x": [PLUS_X + np.array([0, 0, d / 2, 0, d / 2, 0])
               for d in (-2.0, -1.5, -1.0, -0.5, 0.0, 0.5, 1.0, 1.5)],
}
TURBULENCE = 0.05  # sigma / mean speed


def overrides(speed: float) -> dict:
    return {"plant.pipe_enabled": 0, "flow.direction_B": [0.0, -1.0, 0.0],
            "flow.turbulence_intensity": TURBULENCE * speed,
            "flow.turbulence_time_constant": 0.5, "flow.seed": 5, "flow.ramp_time": 1.0,
            "hold.Kp": 256.0, "hold.Kd": 32.0}


def make(posture: str, speed: float) -> Path:
    from cosim.calibrate import calibrate

    out = HERE / f"gamma_{posture}_flow{speed:.1f}.yaml"
    sets = [f"{k}={v}" for k, v in overrides(speed).items()]
    run = calibrate(out, poses=FAMILIES[posture], hold=4.0, settle=2.0, flow_speed=speed,
                    sets=sets)
    with out.open("a") as f:
        f.write(f"# under-flow calibration for force_estimation.yaml ({posture}): poses turn the "
                f"sensor about the flow axis y_B; made by flow_calibrations.py {posture} {speed}\n")
    print(f"{out.name}: gamma {np.round(run.gamma, 4).tolist()}, residual "
          f"{run.residual_force_N:.3g} N / {run.residual_torque_Nm:.3g} N.m, "
          f"condition {run.condition:.3g}")
    return out


if __name__ == "__main__":
    jobs = ([(sys.argv[1], float(sys.argv[2]))] if len(sys.argv) == 3 else
            [(p, v) for p in FAMILIES for v in (0.5, 1.0)])
    for posture, speed in jobs:
        make(posture, speed)
