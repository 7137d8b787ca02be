"""The F/T estimator block (eq. 13): raw wrist wrench and joint angles in, contact wrench out.

    F_ext^S = F^S - Phi(R_S_B(q)) gamma          (eq. 4 minus eq. 6; Phi in controllers/calibration)
    F_ext_B = blockdiag(R_S_B, R_S_B) F_ext^S     (eq. 13)

F^S (``ft_raw_S``) is the wrench the tool side exerts on the flange, in {S}, torque about the {S}
origin. F_ext_B is then the environment's wrench on the tool: force in {B} (N) and torque about
the sensor origin, expressed in {B} (N.m). R_S_B(q) comes from the MJCF through RobotModel.
Memoryless: no state, every output depends directly on every input element it uses.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .block import WRENCH_UNITS, Block, BlockBuilder
from .linalg import skew
from .robot_model import RobotModel


def regressor_sx(r_s_b: ca.SX, g0) -> ca.SX:
    """Phi(R) of controllers.calibration.regressor, symbolic."""
    u = r_s_b.T[:, 2]  # R^T e_z
    phi = ca.SX.zeros(6, 10)
    phi[:3, 0] = -g0 * u
    phi[:3, 1:4] = ca.SX.eye(3)
    phi[3:, 4:7] = skew(u)
    phi[3:, 7:10] = ca.SX.eye(3)
    return phi


def nominal_gamma(model: RobotModel) -> np.ndarray:
    """gamma of the nominal tool (everything distal to the sensor site), zero offsets.

    The default of the FMU's ``gamma`` so that it works before any calibration; a calibration
    file (controllers/calibration.py) replaces it with identified values.
    """
    body_s, pos_s, rot_s = model.sites["ft_site"]
    q0 = np.array([b.qpos0 for b in model.bodies if b.dof is not None])
    q = ca.SX.sym("q", model.n)
    poses = model.body_poses(q)
    # subtree of the sensor body (it carries the site) and below
    members = [i for i in range(len(model.bodies)) if _in_subtree(model, i, body_s)]
    p_s, r_s = model.site_pose(q, "ft_site", poses)
    mass, first = 0.0, ca.SX.zeros(3)
    for i in members:
        b = model.bodies[i]
        p, r = poses[i]
        c_s = ca.mtimes(r_s.T, p + ca.mtimes(r, ca.SX(b.com)) - p_s)  # CoG in {S}
        mass += b.mass
        first += b.mass * c_s
        vol = float(getattr(b.hydro, "volume", 0.0) or 0.0) if b.hydro is not None else 0.0
        if vol > 0:
            cob = np.asarray(b.hydro.r_b, float)
            b_s = ca.mtimes(r_s.T, p + ca.mtimes(r, ca.SX(cob)) - p_s)
            mass -= model.rho * vol
            first -= model.rho * vol * b_s
    f = ca.Function("g", [q], [first])
    gamma = np.zeros(10)
    gamma[0] = mass
    gamma[4:7] = model.g0 * np.array(f(q0)).ravel()
    return gamma


def _in_subtree(model: RobotModel, i: int, root: int) -> bool:
    while i >= 0:
        if i == root:
            return True
        i = model.bodies[i].parent
    return False


def ft_estimator(model: RobotModel | None = None) -> Block:
    model = model or RobotModel.from_mjcf()
    b = BlockBuilder("ft_estimator",
                     "F/T estimation, eq. (13): environment's wrench on the tool in {B} from the "
                     "raw wrist wrench, with the tool's weight, buoyancy and the sensor offsets "
                     "(calibrated gamma, eqs. 7-12) removed")
    raw = b.input("ft_raw_S", 6, unit=WRENCH_UNITS,
                  description="raw wrist wrench in {S}: fx fy fz (N), mx my mz (N.m) about the "
                              "{S} origin, exerted by the tool side on the flange")
    q = b.input("q", model.n, unit="rad", description="joint angles")
    gamma = b.parameter("gamma", 10, start=list(nominal_gamma(model)),
                        description="calibrated [m - rho V (kg), f_off_S (N), "
                                    "g0 (m r_g - rho V r_b)_S (N.m), mu_off_S (N.m)]")
    g0 = b.parameter("g0", start=model.g0, unit="m/s2", description="gravity acceleration")
    _, r_s_b = model.sensor_pose(q)
    ext_s = raw - ca.mtimes(regressor_sx(r_s_b, g0), gamma)
    f_b = ca.mtimes(r_s_b, ext_s[:3])
    mu_b = ca.mtimes(r_s_b, ext_s[3:])
    b.output("F_ext_B", ca.vertcat(f_b, mu_b), unit=WRENCH_UNITS,
             description="environment's wrench on the tool in {B}: force (N, 1-3), torque about "
                         "the sensor origin (N.m, 4-6)")
    return b.build()
