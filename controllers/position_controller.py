"""Inner-loop joint position controller (eqs. 2, 14-20): CTC, CTC-USDE, CTC-USDE-ST in one block,
the last with the printed (explicit) super-twisting or its implicit discretisation.

Arm dynamics with our contact sign (F_ext_B = environment's wrench on the tool, the paper's
F_e = -F_ext_B):

    M qdd + C qd + D qd + G = tau + tau_dist + J^T F_ext_B                     (eq. 1)

where J^T F_ext_B is evaluated exactly as J_S^T F_ext_B, J_S the Jacobian of the sensor origin
(F_ext_B's torque is about that point). With e = q_c - q, de = qd_c - qd and n = C qd + D qd + G:

  ctc          tau = M (qdd_c + Kv_joint de + Kp_joint e + Ki_joint e_int) + n - J^T F_ext_B   (eq. 2)
  ctc_usde     tau = (the same) - tau_dist_hat                                          (eq. 2)
  ctc_usde_st  tau = T1 |S|^1/2 sign(S) + T2 z + M xi_dot + n - J^T F_ext_B - tau_dist_hat
               S = de + eta e, xi_dot = qdd_c + eta de, z = int sign(S) dt             (eqs. 17-20)
               (``st_scale_by_M`` = 1 multiplies the two ST terms by M, i.e. eq. 19 in eq. 2)
  ctc_usde_st_implicit
               the same law with S, sign(S) and z taken at the end of the sample by implicit
               Euler (see :func:`implicit_super_twisting`): no numerical chattering

``control_law`` (an FMI Enumeration, values 0..3 in the order above) selects the law. The PID
gains of the joint error are ``Kp_joint`` (1/s2), ``Kv_joint`` (1/s) and ``Ki_joint`` (1/s3):
accelerations per rad, per rad/s and per rad.s, named apart from the admittance's stiffness
``Kd`` (N/m) and force gains. ``Ki_joint`` = 0 (the default) is the paper's PD form of eq. (2);
e_int = int e dt is the integral a real joint servo has, with conditional integration (no
integration while the torque saturates in the direction e pushes) and a clamp ``e_int_max``.

USDE (eqs. 14-16): P = M qd, H = -Mdot qd + C qd + D qd + G,
    tau_dist_hat = (P - P_f)/k + H_f - tau_f - J^T F_ef
with first-order filters k x_f' + x_f = x discretised exactly under a zero-order hold:
x_f[k+1] = a x_f[k] + (1 - a) x[k], a = exp(-T_s/k). tau_f filters the *saturated* torque (what
the plant receives). All filter states start at 0 as in eq. (15); ``usde_init`` = 1 instead loads
them with their inputs at the first sample (tau_dist_hat = 0 there) for a start in motion.

The nominal model (M, C, D, G, J) is the MJCF's, perturbed by the tunable parameters
mass/com/inertia/hydro/buoyancy_error_pct inside the CasADi graph. Output tau is saturated at
tau_max. See docs/controllers_inner.md.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from fmus.model_description import EnumerationType

from .block import WRENCH_UNITS, Block, BlockBuilder
from .robot_model import RobotModel

PAPER_ETA = [8.0] * 6
PAPER_T1 = [2.0, 2.0, 2.0, 1.0, 1.0, 1.0]
PAPER_T2 = [6.0, 6.0, 6.0, 2.0, 2.0, 2.0]
PAPER_K = 0.05  # s, USDE filter time constant
K_MIN = 1e-6  # s, lower clamp of k
KP_JOINT = 64.0  # 1/s2: PD of CTC with a double pole at -8 rad/s, the paper's eta
KV_JOINT = 16.0  # 1/s

#: which joint control law runs; the values are the FMU's former integer ``mode``
CONTROL_LAW = EnumerationType.of("JointControlLaw", [
    ("ctc", "computed-torque control, eq. (2)"),
    ("ctc_usde", "CTC with the USDE disturbance estimate, eqs. (2), (14-16)"),
    ("ctc_usde_st", "CTC-USDE with super-twisting sliding mode, eqs. (14-20)"),
    ("ctc_usde_st_implicit", "CTC-USDE-ST with the super-twisting terms discretised by "
                             "implicit Euler (chattering-free)")])
E_INT_MAX = 0.1  # rad.s: clamp of the CTC integral (Ki_joint 512 1/s3 -> 51 rad/s2 at most)
SIGN_EPS = 1e-12  # guards the division by h^2 T2 / m when T2 = 0


def implicit_super_twisting(s, z, t1, t2, m, h):
    """The super-twisting terms of eq. (20) at the end of the sample, by implicit Euler.

    With the disturbance compensated (USDE), eq. (20) leaves the sliding dynamics
    ``m S' = -(T1 |S|^1/2 sign(S) + T2 z)``, ``z' = sign(S)`` per joint, m the joint's effective
    mass (M_ii for the printed torque-level gains, 1 when the ST terms are scaled by M). Implicit
    Euler over one sample h with a set-valued sign v in [-1, 1]:

        S+ = S - (h/m) (T1 |S+|^1/2 v + T2 z+),   z+ = z + h v,   v in sign(S+)

    has one solution in closed form. With w = S - (h/m) T2 z (where S would go without this
    sample's sign terms), c1 = h T1 / m and c2 = h^2 T2 / m:

        |w| <= c2:  S+ = 0, v = w / c2           (the sliding surface is reached in this sample)
        else:       v = sign(w), |S+|^1/2 = (-c1 + sqrt(c1^2 + 4 (|w| - c2))) / 2

    This is the implicit discretisation of the super-twisting algorithm of Brogliato, Polyakov
    and Efimov (IEEE TAC 65(8), 2020; tutorial: Brogliato and Polyakov, Int. J. Robust Nonlinear
    Control 31(9), 2021), applied to the sliding variable of eq. (17). Near S = 0 the sign is a
    fraction, so neither the torque nor the integral z flips sign every sample as the explicit
    law does.

    Returns (the ST terms T1 |S+|^1/2 v + T2 z+ (units of T1, T2), v, z+ before anti-windup).
    """
    c1 = h * t1 / m
    c2 = h * h * t2 / m
    w = s - h * t2 * z / m
    inside = ca.fabs(w) <= c2
    v = ca.if_else(inside, w / ca.fmax(c2, SIGN_EPS), ca.sign(w))
    root = ca.sqrt(c1 * c1 + 4.0 * ca.fmax(ca.fabs(w) - c2, 0.0))
    sqrt_abs_s = ca.if_else(inside, 0.0, 0.5 * (root - c1))
    z_next = z + h * v
    return t1 * sqrt_abs_s * v + t2 * z_next, v, z_next


def controller_law(model: RobotModel, x: dict) -> dict:
    """The control law as SX of the symbols in ``x`` (the block's ports; see the block below).

    Returns tau (saturated), tau_raw, tau_dist_hat, S, e and the next values of the states.
    """
    q, qd, f_ext = x["q"], x["qd"], x["F_ext_B"]
    k = ca.fmax(x["k"], K_MIN)  # a zero or negative time constant would divide by zero
    poses = model.body_poses(q)
    e = x["q_c"] - q
    de = x["qd_c"] - qd
    law = x["control_law"]
    is_implicit = law == CONTROL_LAW.value_of("ctc_usde_st_implicit")
    is_st = ca.logic_or(law == CONTROL_LAW.value_of("ctc_usde_st"), is_implicit)
    use_usde = law != CONTROL_LAW.value_of("ctc")

    # one Newton-Euler pass gives M accel + C qd, P = M qd and (Mdot - C) qd (accel below);
    # n = D qd + G is added separately
    accel = ca.SX.sym("accel_placeholder", model.n)
    ne = model.newton_euler(q, qd, accel, poses)
    dg = model.damping_force(q, qd, poses) + model.restoring(q, poses)
    jtf = model.wrench_torque(q, f_ext, poses)
    p = ne["P"]
    h = -ne["mdot_minus_c"] + dg

    # USDE (eq. 16). With usde_init at the first sample the filters take the values that make
    # tau_dist_hat = 0 (P_f = P, H_f = H, F_ef = F_ext_B, tau_f = H - J^T F_ext_B).
    first = ca.logic_and(x["usde_init"] > 0.5, x["started"] < 0.5)
    pf = ca.if_else(first, p, x["P_f"])
    hf = ca.if_else(first, h, x["H_f"])
    fef = ca.if_else(first, f_ext, x["F_ef"])
    tauf = ca.if_else(first, h - jtf, x["tau_f"])
    tau_dist = (p - pf) / k + hf - tauf - model.wrench_torque(q, fef, poses)

    # position law: PID (ctc, ctc_usde) or xi_dot plus the super-twisting terms (ctc_usde_st,
    # explicit as printed or implicit)
    s = de + x["eta"] * e
    xi_dot = x["qdd_c"] + x["eta"] * de
    scale_m = x["st_scale_by_M"] > 0.5
    zero = ca.SX.zeros(model.n)
    ts = x["T_s"]
    st_explicit = x["T1"] * ca.sqrt(ca.fabs(s)) * ca.sign(s) + x["T2"] * x["z"]
    # the joint's effective mass for the implicit step: M_ii for torque-level gains
    unit = ca.SX.eye(model.n)
    m_diag = ca.vertcat(*[model.newton_euler(q, None, unit[:, i], poses)["tau"][i]
                          for i in range(model.n)])
    m_eff = ca.if_else(scale_m, ca.SX.ones(model.n), m_diag)
    st_implicit, v_implicit, _ = implicit_super_twisting(
        s, x["z"], x["T1"], x["T2"], m_eff, ts)
    st = ca.if_else(is_implicit, st_implicit, st_explicit)
    pd = (x["qdd_c"] + x["Kv_joint"] * de + x["Kp_joint"] * e
          + x["Ki_joint"] * x["e_int"])
    accel_cmd = ca.if_else(is_st, xi_dot + ca.if_else(scale_m, st, zero), pd)
    torque_st = ca.if_else(ca.logic_and(is_st, ca.logic_not(scale_m)), st, zero)
    m_accel_cqd = ca.substitute(ne["tau"], accel, accel_cmd)
    tau_raw = m_accel_cqd + torque_st + dg - jtf - ca.if_else(use_usde, tau_dist, zero)
    tau_max = x["tau_max"]
    tau = ca.fmin(ca.fmax(tau_raw, -tau_max), tau_max)

    # filters (eq. 15) under a zero-order hold: x_f+ = a x_f + (1 - a) x, a = exp(-T_s/k);
    # tau_f filters the saturated torque
    a = ca.exp(-x["T_s"] / k)
    nxt = {"P_f": a * pf + (1 - a) * p, "H_f": a * hf + (1 - a) * h,
           "F_ef": a * fef + (1 - a) * f_ext, "tau_f": a * tauf + (1 - a) * tau,
           "started": ca.SX(1.0)}
    # ST integral (forward Euler) with anti-windup: no integration on a joint whose torque is
    # saturated in the direction sign(S) pushes it, and a clamp to +-z_max; held at 0 under
    # the other laws so that switching to ctc_usde_st starts clean
    # (implicit: the set-valued sign v of the implicit step)
    sg = ca.if_else(is_implicit, v_implicit, ca.sign(s))
    push_sat = ca.logic_or(ca.logic_and(tau_raw >= tau_max, sg > 0),
                           ca.logic_and(tau_raw <= -tau_max, sg < 0))
    z_new = x["z"] + ts * ca.if_else(push_sat, zero, sg)
    z_new = ca.fmin(ca.fmax(z_new, -x["z_max"]), x["z_max"])
    nxt["z"] = ca.if_else(is_st, z_new, zero)
    # CTC integral of e (forward Euler), the same conditional integration and a clamp; held
    # at 0 under the ST laws
    se = ca.sign(e)
    e_sat = ca.logic_or(ca.logic_and(tau_raw >= tau_max, se > 0),
                        ca.logic_and(tau_raw <= -tau_max, se < 0))
    e_int = x["e_int"] + ts * ca.if_else(e_sat, zero, e)
    e_int = ca.fmin(ca.fmax(e_int, -x["e_int_max"]), x["e_int_max"])
    nxt["e_int"] = ca.if_else(is_st, zero, e_int)
    return {"tau": tau, "tau_raw": tau_raw, "tau_dist_hat": tau_dist, "S": s, "e": e,
            "next": nxt}


OUTPUTS = {"tau": ("N.m", "joint torque command, saturated at tau_max"),
           "tau_dist_hat": ("N.m", "USDE disturbance estimate, eq. (16)"),
           "S": ("rad/s", "sliding variable S = de + eta e, eq. (17)"),
           "e": ("rad", "tracking error q_c - q")}

ERROR_PARAMETERS = (("mass", "every body mass"), ("com", "every CoM offset from its body origin"),
                    ("inertia", "rotational inertias about the CoMs"),
                    ("hydro", "drag and added-mass coefficients"),
                    ("buoyancy", "displaced volumes"))


def position_controller(mjcf_path=None, sample_period: float = 1e-3) -> Block:
    b = BlockBuilder("position_controller",
                     "Inner-loop joint position controller of the paper: control_law ctc "
                     "(eq. 2), ctc_usde (eqs. 2, 14-16), ctc_usde_st (eqs. 14-20) or "
                     "ctc_usde_st_implicit; tau saturated",
                     sample_period)
    # the nominal model's errors are tunable parameters inside the graph
    errors = {key: b.parameter(f"{key}_error_pct", start=0.0,
                               description=f"controller-model error of {what}, percent")
              for key, what in ERROR_PARAMETERS}
    model = RobotModel.from_mjcf(mjcf_path, perturbation=errors, added_mass=True)
    n = model.n
    x = {}
    x["q_c"] = b.input("q_c", n, unit="rad", description="joint position reference")
    x["qd_c"] = b.input("qd_c", n, unit="rad/s", description="joint velocity reference")
    x["qdd_c"] = b.input("qdd_c", n, unit="rad/s2", description="joint acceleration reference")
    x["q"] = b.input("q", n, unit="rad", description="measured joint position")
    x["qd"] = b.input("qd", n, unit="rad/s", description="measured joint velocity")
    x["F_ext_B"] = b.input("F_ext_B", 6, unit=WRENCH_UNITS,
                           description="environment's wrench on the tool in {B} (N; N.m about "
                                       "the sensor origin), from the F/T estimator")
    # specialised: the FMU holds each law compiled alone (the implicit step's M_ii alone is six
    # Newton-Euler passes, a third of the whole, which the other laws would compute and drop)
    x["control_law"] = b.enumeration("control_law", CONTROL_LAW, start="ctc_usde_st",
                                     description="CTC (eq. 2), CTC-USDE (eqs. 2, 14-16), "
                                     "CTC-USDE-ST (eqs. 14-20) or CTC-USDE-ST with implicit "
                                     "super-twisting", specialise=True)
    x["Kp_joint"] = b.parameter("Kp_joint", n, start=KP_JOINT, unit="1/s2",
                                description="PD gain on the joint position error e, an "
                                "acceleration per rad (ctc, ctc_usde)")
    x["Kv_joint"] = b.parameter("Kv_joint", n, start=KV_JOINT, unit="1/s",
                                description="PD gain on the joint velocity error de, an "
                                "acceleration per rad/s (ctc, ctc_usde)")
    # (1/s3 and rad.s are not among the project's declared units: stated in the descriptions)
    x["Ki_joint"] = b.parameter("Ki_joint", n, start=0.0,
                                description="integral gain on int e dt, 1/s3: an acceleration "
                                "per rad.s (ctc, ctc_usde); 0: the PD of eq. (2)")
    x["e_int_max"] = b.parameter("e_int_max", n, start=E_INT_MAX,
                                 description="clamp of the integral of e, rad.s (ctc, ctc_usde)")
    x["eta"] = b.parameter("eta", n, start=PAPER_ETA, unit="1/s",
                           description="sliding-surface slope, eq. (17)")
    x["T1"] = b.parameter("T1", n, start=PAPER_T1,
                          description="ST gain on |S|^1/2 sign(S), eq. (20), N.m (s/rad)^1/2")
    x["T2"] = b.parameter("T2", n, start=PAPER_T2, unit="N.m/s",
                          description="ST gain on the integral of sign(S), eq. (20)")
    x["st_scale_by_M"] = b.parameter("st_scale_by_M", start=0, type="Integer", min=0, max=1,
                                     description="0: ST terms as printed in eq. (20); 1: "
                                                 "multiplied by M (eq. 19 substituted in eq. 2)")
    x["k"] = b.parameter("k", start=PAPER_K, unit="s", description="USDE filter constant, eq. 15")
    x["usde_init"] = b.parameter("usde_init", start=0, type="Integer", min=0, max=1,
                                 description="0: USDE filters start at 0 (eq. 15); 1: loaded "
                                             "with their inputs at the first sample")
    tau_max = model.tau_max
    x["tau_max"] = b.parameter("tau_max", n, start=list(tau_max), unit="N.m",
                               description="torque saturation")
    x["z_max"] = b.parameter("z_max", n, start=list(tau_max / np.array(PAPER_T2)), unit="s",
                             description="anti-windup clamp of the ST integral of sign(S)")
    x["T_s"] = b.T_s
    x["P_f"] = b.state("P_f", n, unit="N.m.s", description="USDE filtered P = M qd")
    x["H_f"] = b.state("H_f", n, unit="N.m", description="USDE filtered H")
    x["tau_f"] = b.state("tau_f", n, unit="N.m", description="USDE filtered torque")
    x["F_ef"] = b.state("F_ef", 6, unit=WRENCH_UNITS, description="USDE filtered F_ext_B")
    x["z"] = b.state("z", n, unit="s", description="ST integral of sign(S)")
    x["e_int"] = b.state("e_int", n, description="CTC integral of e = q_c - q, rad.s")
    x["started"] = b.state("started", description="0 before the first sample, then 1")
    out = controller_law(model, x)
    # share common subexpressions (rotations etc. built in several terms) across all results
    states = list(out["next"])
    exprs = ca.cse([out["next"][k] for k in states] + [out[k] for k in OUTPUTS])
    for name, expr in zip(states, exprs):
        b.next(name, expr)
    for name, expr in zip(OUTPUTS, exprs[len(states):]):
        unit, desc = OUTPUTS[name]
        b.output(name, expr, unit=unit, description=desc)
    return b.build()
