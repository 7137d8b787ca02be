"""Least-squares calibration of the wrist F/T sensor's tool load and offsets (eqs. 6-12).

Our base frame {B} has z up and gravity (0, 0, -g0) (the paper writes g = [0 0 g0]^T with its z
axis along gravity). With u = R_S_B^T e_z, the "up" direction seen in the sensor frame {S}, the
reading in still water with no contact (eq. 6) is

    f^S  = -g0 (m - rho V) u        + f_off^S            (N)
    mu^S =  u x g0 (m r_g - rho V r_b) + mu_off^S        (N.m, about the {S} origin)

(r_g, r_b: tool CoG and CoB in {S}; weight down, buoyancy up). So, per pose,

    [f; mu] = Phi(R) gamma,   Phi = [[-g0 u, I3, 0, 0], [0, 0, [u]x, I3]]   (6 x 10)
    gamma   = [(m - rho V), f_off (3), g0 (m r_g - rho V r_b) (3), mu_off (3)]

which is eqs. (7)-(12) with the paper's g0 factor written into the regressor (its eq. 8 omits
it although gamma_1 is a mass). The force and torque blocks are solved separately, as in the
paper; because Phi is block diagonal that equals one joint least-squares fit.

The *condition* reported is that of the stacked regressor with the first column divided by g0, so
that it measures the spread of the poses only (every column is then a direction cosine or 1):
it is 1.22 for directions u spread evenly over the sphere and infinite if u never changes
(e.g. poses that only spin the sensor about a vertical axis); for gravity directions spread over a
cone of half-angle theta (rad) it is about 4 / theta. Pose sets above MAX_CONDITION = 100 (a
spread below about 2.3 degrees) are refused: the least-squares error of gamma grows like
condition x (wrench noise) / sqrt(N).
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .linalg import skew_np

MAX_CONDITION = 100.0
G0 = 9.81
#: What each entry of gamma is (units; vectors in {S}), as written next to it in the files.
GAMMA_LAYOUT = ("[m - rho V (kg), f_off_S (N, 3), g0 (m r_g - rho V r_b)_S (N.m, 3), "
                "mu_off_S (N.m, 3)]")


class IllConditionedPoses(ValueError):
    """The pose set does not excite every calibration parameter."""


@dataclass
class CalibrationResult:
    gamma: np.ndarray            # (10,) see module docstring; kg, N, N.m, N.m
    residual_force: float        # RMS over poses of |f_measured - f_model|, N
    residual_torque: float       # RMS over poses of |mu_measured - mu_model|, N.m
    condition: float             # of the g0-normalised stacked regressor
    n_poses: int

    @property
    def residual(self) -> tuple[float, float]:
        """(force RMS in N, torque RMS in N.m)."""
        return self.residual_force, self.residual_torque


def regressor(rotation_S_B, g0: float = G0) -> np.ndarray:
    """Phi(R) (6 x 10) of one pose: [f; mu] = Phi gamma."""
    u = np.asarray(rotation_S_B, float).reshape(3, 3).T @ np.array([0.0, 0.0, 1.0])
    phi = np.zeros((6, 10))
    phi[:3, 0] = -g0 * u
    phi[:3, 1:4] = np.eye(3)
    phi[3:, 4:7] = skew_np(u)
    phi[3:, 7:10] = np.eye(3)
    return phi


def condition_number(rotations, g0: float = G0) -> float:
    phi = np.vstack([regressor(r, g0) for r in rotations])
    phi[:, 0] /= g0
    s = np.linalg.svd(phi, compute_uv=False)
    return float(s[0] / s[-1]) if s[-1] > 0 else float("inf")


def calibrate(rotations, wrenches, g0: float = G0,
              max_condition: float = MAX_CONDITION) -> CalibrationResult:
    """gamma from N static poses: ``rotations`` R_S_B (N x 3 x 3, or N x 9 row-major) and the
    raw wrenches ``[fx fy fz mx my mz]`` in {S} (N x 6) recorded there (no contact)."""
    rots = [np.asarray(r, float).reshape(3, 3) for r in rotations]
    w = np.asarray(wrenches, float).reshape(-1, 6)
    if len(rots) != len(w):
        raise ValueError(f"{len(rots)} rotations but {len(w)} wrenches")
    if len(rots) < 3:
        raise IllConditionedPoses(f"{len(rots)} poses: at least 3 with different sensor "
                                  "orientations are needed for 10 parameters")
    cond = condition_number(rots, g0)
    if not cond <= max_condition:
        raise IllConditionedPoses(
            f"the pose set is ill-conditioned: condition {cond:.3g} > {max_condition:g}; "
            "tilt the sensor through clearly different directions of gravity (see "
            "controllers/calibration.py)")
    phi = np.stack([regressor(r, g0) for r in rots])          # N x 6 x 10
    phi_f = phi[:, :3, :4].reshape(-1, 4)
    phi_m = phi[:, 3:, 4:].reshape(-1, 6)
    gamma1 = np.linalg.lstsq(phi_f, w[:, :3].reshape(-1), rcond=None)[0]   # eq. (10)
    gamma2 = np.linalg.lstsq(phi_m, w[:, 3:].reshape(-1), rcond=None)[0]   # same for eq. (11)
    gamma = np.concatenate([gamma1, gamma2])                                  # eq. (12)
    err = w - np.einsum("nij,j->ni", phi, gamma)
    return CalibrationResult(
        gamma=gamma,
        residual_force=float(np.sqrt(np.mean(np.sum(err[:, :3] ** 2, axis=1)))),
        residual_torque=float(np.sqrt(np.mean(np.sum(err[:, 3:] ** 2, axis=1)))),
        condition=cond, n_poses=len(rots))


def calibrate_joint_poses(poses, wrenches, model=None, **kwargs) -> CalibrationResult:
    """:func:`calibrate` from joint angles (rad, N x 6): R_S_B from RobotModel.sensor_pose."""
    if model is None:
        from .robot_model import RobotModel
        model = RobotModel.from_mjcf()
    return calibrate(pose_rotations(model, poses), wrenches, **kwargs)


def metadata_path(path: str | Path) -> Path:
    """The JSON sidecar of a parameter file: ``gamma.yaml`` -> ``gamma.meta.json``."""
    path = Path(path)
    return path.with_name(path.stem + ".meta.json")


def write_parameter_file(result: CalibrationResult, path: str | Path,
                         metadata: dict | None = None) -> Path:
    """A scenario ``parameters_file`` for the ft_estimator component (``gamma: [10 numbers]``)
    and its JSON sidecar (:func:`metadata_path`): the fit's numbers (poses, residuals,
    condition) and whatever ``metadata`` the caller adds (how the wrenches were obtained).

    The metadata is not in the YAML file because a scenario reads every key of a parameter file
    as a parameter of the component."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    meta = {"gamma_layout": GAMMA_LAYOUT, "n_poses": result.n_poses,
            "residual_rms_force_N": result.residual_force,
            "residual_rms_torque_Nm": result.residual_torque,
            "condition": result.condition, **(metadata or {})}
    side = metadata_path(path)
    text = json.dumps(meta, indent=2)
    # one line per vector of numbers (a pose, gamma), not one line per number
    text = re.sub(r"\[\s*([-+.\deE,\s]+?)\s*\]",
                  lambda m: "[" + ", ".join(x.strip() for x in m[1].split(",")) + "]", text)
    side.write_text(text + "\n")
    lines = [
        "# F/T sensor calibration (paper eqs. 7-12), written by controllers/calibration.py",
        f"# gamma = {GAMMA_LAYOUT}",
        f"# how it was made, residuals and condition: {side.name}",
        "gamma: [" + ", ".join(repr(float(v)) for v in result.gamma) + "]",
    ]
    path.write_text("\n".join(lines) + "\n")
    return path


def read_parameter_file(path: str | Path) -> np.ndarray:
    """gamma from a file written by :func:`write_parameter_file`."""
    for line in Path(path).read_text().splitlines():
        if line.startswith("gamma:"):
            body = line.split(":", 1)[1].strip().strip("[]")
            return np.array([float(v) for v in body.split(",")])
    raise ValueError(f"{path}: no 'gamma:' line")


def read_metadata(path: str | Path) -> dict:
    """The sidecar of a parameter file as a dict; {} when it has none."""
    side = metadata_path(path)
    if not side.exists():
        return {}
    try:
        meta = json.loads(side.read_text())
    except json.JSONDecodeError as e:
        raise ValueError(f"{side}: not valid JSON: {e}") from None
    if not isinstance(meta, dict):
        raise ValueError(f"{side}: expected a JSON object")
    return meta


# Static calibration poses for fmus/plant/manipulator.xml, rad: the arm leans forward by 0.7 rad
# (j2 + j3) with the wrist high (tool tip above z = 0.7 m, clear of base and pipe) and the wrist
# pitches j5 in {-1.5, -0.5, 0.5, 1.5} times rolls j6 in {0, +pi/2, -pi/2}, so that gravity seen
# in {S} sweeps both hemispheres. Condition 1.83 on the real MJCF (checked by
# tests/test_ft_estimator.py together with the joint limits).
_J6 = (0.0, 1.5708, -1.5708)
DEFAULT_POSES: list[list[float]] = [[0.0, 0.3, 0.4, 0.0, j5, j6]
                                    for j5 in (-1.5, -0.5, 0.5, 1.5) for j6 in _J6]


def default_poses() -> np.ndarray:
    return np.array(DEFAULT_POSES, float)


def pose_rotations(model, poses=None) -> list[np.ndarray]:
    """R_S_B of each pose from RobotModel.sensor_pose (numeric)."""
    import casadi as ca

    q = ca.SX.sym("q", model.n)
    f = ca.Function("sensor_rot", [q], [model.sensor_pose(q)[1]])
    poses = default_poses() if poses is None else poses
    return [np.array(f(np.asarray(p, float))) for p in poses]
