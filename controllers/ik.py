"""Differential inverse kinematics: compliant tool pose X_c -> joint reference q_c, qd_c, qdd_c.

Closed-loop damped least squares (CLIK-DLS) on the tool-tip Jacobian of controllers/robot_model.py
(rows [v; w] in {B}); one call = one sample period T_s:

  e     = [p_c - p(q);  1/2 sum_i r_i(q) x r_c,i]     (r_i: columns of R; e_o = sin(theta) axis)
  xd    = v_c + K_ik (.) sat(e)        (m/s, rad/s; sat: position and orientation parts
                                          clamped in norm to e_max, for far targets)
  J#    = (J^T J + mu^2 I)^-1 J^T,  mu^2 = mu_min^2 + mu_max^2 (1 - (w/w0)^2) if w < w0,
          w = |det J| (manipulability of the square Jacobian)
  qd    = J# xd, then joint-limit clamping loop: every joint that would leave
          [q_min + margin, q_max - margin] in this step (speed-limited), moving outward, is
          locked (its column
          of J removed) and J# xd is solved again, so that the other joints take over its task;
          the result is scaled down uniformly if any |qd_i| > qd_max (direction kept);
  q_ik  <- clamp(q_ik + T_s qd, q_min + margin, q_max - margin)
  qd_c  = (q_ik[k+1] - q_ik[k]) / T_s    (the velocity that was integrated)
  qdd_c = s J#_m (a_c + K_ik (.) (v_c - J qd_c) - Jdot qd_c), masked like qd,
          s = the same speed scale: the derivative of xd with J# held constant.

q_c = q_ik[k+1] is output at once (direct feedthrough from X_c, no sample of delay). The
measured q is used only on the first sample when init_from_q = 1 (q_ik := q); otherwise q_ik
starts at the parameter q0 (the plant's home pose from the MJCF).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from .block import TWIST_RATE_UNITS, TWIST_UNITS, Block, BlockBuilder
from .robot_model import RobotModel
from .linalg import from_row_major

K_IK = 100.0        # 1/s, pose-error feedback gain (K_IK T_s = 0.1 per sample)
W0 = 0.01           # manipulability threshold (home pose: 0.077)
MU_MAX = 0.1        # maximum damping, mixed units (m, rad)
MU_MIN = 1e-3       # damping floor: keeps J^T J + mu^2 I invertible at any configuration
QD_MAX = 2.0        # rad/s
E_MAX_P, E_MAX_O = 0.05, 0.2   # m, sin(angle): error norms fed back at most
Q_MARGIN = 0.02     # rad, kept inside the mechanical limits


def dls(jac, rhs, mu2):
    """(J^T J + mu^2 I)^-1 J^T rhs, equal to J^T (J J^T + mu^2 I)^-1 rhs; the joint-space form
    decouples a locked (zeroed) column exactly instead of dividing by mu^2 in task space."""
    n = jac.shape[1]
    return ca.solve(ca.mtimes(jac.T, jac) + mu2 * ca.SX.eye(n), ca.mtimes(jac.T, rhs))


def orientation_error(r, r_c):
    """1/2 sum_i r_i x r_c,i: sin(theta) times the axis of R_c R^T, in {B}."""
    return 0.5 * sum(ca.cross(r[:, i], r_c[:, i]) for i in range(3))


def home_pose() -> list[float]:
    from .plant_data import plant_model
    pm = plant_model()
    return [float(v) for v in pm.home_q0()]


def ik(robot: RobotModel | None = None, q0=None) -> Block:
    robot = robot or RobotModel.from_mjcf()
    n = robot.n
    q0 = home_pose() if q0 is None else list(q0)
    b = BlockBuilder("ik", "Closed-loop damped least-squares differential IK of the tool tip "
                     "(frames {B}); joint-limit clamping loop; manipulability-based damping")
    qs = ca.SX.sym("q", n)
    p_home, r_home = (np.asarray(x) for x in ca.Function("fk", [qs], list(robot.fk(qs)))(q0))
    p_c = b.input("p_c_B", 3, start=list(p_home.ravel()), unit="m",
                  description="compliant tool-tip position in {B}")
    r_c_in = b.input("R_c_B", 9, start=list(r_home.ravel()),
                     description="compliant tool orientation R_T_B, row-major")
    v_c = b.input("v_c_B", 6, unit=TWIST_UNITS,
                  description="compliant tool twist in {B} (1..3 m/s, 4..6 rad/s)")
    a_c = b.input("a_c_B", 6, unit=TWIST_RATE_UNITS,
                  description="compliant tool acceleration in {B} (1..3 m/s2, 4..6 rad/s2)")
    q_meas = b.input("q", n, start=q0, unit="rad", description="measured joint angles "
                     "(used only on the first sample when init_from_q = 1)")

    q0p = b.parameter("q0", n, start=q0, unit="rad", description="initial IK joint state "
                      "(the plant's home pose)")
    init_q = b.parameter("init_from_q", type="Integer", start=0, min=0, max=1,
                         description="1: start from the measured q instead of q0")
    k_ik = b.parameter("K_ik", 6, start=[K_IK] * 6, unit="1/s",
                       description="pose-error feedback gain per task axis (1/s)")
    e_max = b.parameter("e_max", 2, start=[E_MAX_P, E_MAX_O], unit=["m", "1"],
                        description="norm limits of the position error (m) and of the "
                        "orientation error (sin of angle) fed back")
    w0 = b.parameter("w0", start=W0, unit="1", description="manipulability |det J| below "
                     "which damping is added (units m^3 rad^3)")
    mu_max = b.parameter("mu_max", start=MU_MAX, unit="1",
                         description="damping at a singularity (mixed m/rad units)")
    mu_min = b.parameter("mu_min", start=MU_MIN, unit="1", description="damping floor")
    qd_max = b.parameter("qd_max", start=QD_MAX, unit="rad/s",
                         description="joint speed limit (uniform scaling)")
    q_lo = b.parameter("q_min", n, start=list(robot.q_min), unit="rad",
                       description="lower joint limits (from the MJCF)")
    q_hi = b.parameter("q_max", n, start=list(robot.q_max), unit="rad",
                       description="upper joint limits (from the MJCF)")
    margin = b.parameter("q_margin", start=Q_MARGIN, unit="rad",
                         description="IK keeps q inside [q_min + margin, q_max - margin]")

    q_ik = b.state("q_ik", n, start=q0, unit="rad", description="integrated IK joint angles")
    started = b.state("started", description="0 before the first sample, then 1")
    ts = b.T_s

    q_base = ca.if_else(started > 0.5, q_ik, ca.if_else(init_q == 1, q_meas, q0p))
    p, r = robot.fk(q_base)
    jac = robot.jacobian(q_base)
    r_c = from_row_major(r_c_in)
    err = ca.vertcat(p_c - p, orientation_error(r, r_c))
    # the feedback acts on a norm-clamped error: a far (or unreachable) target must not ask for
    # a huge task velocity, which at a singularity would flip the damped solution every sample
    e_p, e_o = err[:3], err[3:]
    e_p = e_p * ca.fmin(1.0, e_max[0] / ca.fmax(ca.norm_2(e_p), 1e-12))
    e_o = e_o * ca.fmin(1.0, e_max[1] / ca.fmax(ca.norm_2(e_o), 1e-12))
    xd = v_c + k_ik * ca.vertcat(e_p, e_o)

    w = ca.fabs(ca.det(jac))
    ratio = w / w0
    mu2 = mu_min**2 + ca.if_else(ratio < 1, mu_max**2 * (1 - ratio**2), 0.0)
    qd1 = dls(jac, xd, mu2)

    lo, hi = q_lo + margin, q_hi - margin
    # predict with the speed-limited step, so that a far target does not lock joints early
    scale1 = ca.fmin(1.0, qd_max / ca.fmax(ca.mmax(ca.fabs(qd1)), 1e-12))
    q_pred = q_base + ts * scale1 * qd1
    locked = ca.logic_or(ca.logic_and(q_pred > hi, qd1 > 0), ca.logic_and(q_pred < lo, qd1 < 0))
    free = 1 - locked
    jac_m = ca.mtimes(jac, ca.diag(free))
    qd2 = free * dls(jac_m, xd, mu2)
    peak = ca.mmax(ca.fabs(qd2))
    scale = ca.fmin(1.0, qd_max / ca.fmax(peak, 1e-12))
    q_next = ca.fmin(ca.fmax(q_base + ts * scale * qd2, lo), hi)
    qd_c = (q_next - q_base) / ts

    # Jdot qd = (d/dq (J(q) v)) v at v = qd_c, with v held constant while differentiating
    qq, v = ca.SX.sym("qq", n), ca.SX.sym("v", n)
    jdot_v = ca.jtimes(ca.mtimes(robot.jacobian(qq), v), qq, v)
    jdot_qd = ca.substitute(jdot_v, ca.vertcat(qq, v), ca.vertcat(q_base, qd_c))
    acc = a_c + k_ik * (v_c - ca.mtimes(jac, qd_c)) - jdot_qd
    qdd_c = scale * free * dls(jac_m, acc, mu2)

    # one node for each repeated subexpression (the Jacobian, its derivative and the kinematics
    # rebuild the same sines, cosines and products): same values, a third fewer instructions
    q_next, qd_c, qdd_c, err, w, locked = ca.cse([q_next, qd_c, qdd_c, err, w, locked])
    b.next("q_ik", q_next)
    b.next("started", 1.0)
    b.output("q_c", q_next, unit="rad", description="joint position reference")
    b.output("qd_c", qd_c, unit="rad/s", description="joint velocity reference")
    b.output("qdd_c", qdd_c, unit="rad/s2", description="joint acceleration reference")
    b.output("e_pose", err, unit=["m"] * 3 + ["1"] * 3,
             description="pose error X_c - X(q_ik) before the update "
             "(1..3 m, 4..6 sin(angle) axis)")
    b.output("manipulability", w, unit="1", description="|det J(q_ik)|")
    b.output("joint_locked", locked, unit="1", description="1 where the joint-limit clamping "
             "loop locked the joint in this sample")
    return b.build()
