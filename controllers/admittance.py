"""Outer loop: admittance control, traditional (eq. 3) or variable with adaptive feedback (21-24).

Frames and signs (see docs/controllers_outer.md for the derivation and the 1-D wall check)
- Every vector is in the base frame {B} (z up). Twists and wrenches are [linear; angular]:
  v = (m/s, m/s, m/s, rad/s, rad/s, rad/s), F = (N, N, N, N.m, N.m, N.m).
- ``F_ext_B`` (input, from the F/T estimator) is the environment's wrench ON the tool, its
  torque about the sensor origin; the law first refers that torque to the tool tip (the point
  the orientation correction turns about) with the lever p_S_T and R_d. Inside the law we
  use the paper's F_e = -F_ext_B (tip-referred), the wrench the tool applies to the
  environment (pressing down gives F_e,z < 0), and ``F_d_B`` is of the same kind:
  pressing down with 10 N is F_d_B = (0, 0, -10, 0, 0, 0).
- E_X = X_d - X_c (position part in m; orientation part a rotation vector e with
  R_d = Exp(e) R_c, i.e. R_c = Exp(-e) R_d), E_f = F_d - F_e.
- law = traditional (eq. 3), every axis:   Md ddE + Bd dE + Kd E = -E_f
  law = variable (eqs. 21-24) on the force axis i (division-free eq. 22, no stiffness):
                                   Md ddE + Bd dE + Kp E_f + Kv dE_f - lambda Xdot = F_e,
                                   lambda = beta |F_e| (eq. 24), Xdot = measured tool twist;
  the minus in front of lambda Xdot makes eq. (23) dissipative with E_X = X_d - X_c (the
  printed sign would be negative damping, see the docs); conventional eq. 3 on the other axes,
  and on the force axis too while |F_d| <= F_gate (force-free approach). There a_c_B leaves
  out the correction's acceleration unless accel_ff_force = 1 (docs: inertial-force loop).

Discretisation (one call = one sample period T_s, inputs held over it)
- Each axis of the linear part (Md, Bd, K = Kd or 0) is discretised exactly (zero-order hold on
  its forcing u), so any positive Md, Bd, Kd is stable on its own. Both cases are discretised
  (they depend on parameters only) and the sample selects the one that applies.
- dE_f comes from a first-order filter: dE_f = (E_f - z) / tau_f with z' = (E_f - z) / tau_f,
  z updated exactly (exp(-T_s/tau_f)); on the first sample z = E_f (no derivative kick).
- Bounds: |E_X[k+1] - E_X[k]| <= dE_max T_s, |dE_X| <= dE_max, |E_X| <= E_max (where E_X is
  saturated its rate and acceleration are zeroed: anti-windup).
- Safety: when the contact force exceeds F_max the correction moves the tool along
  n = -f_c / |f_c| (out of the surface) at v_retract and ``retract`` = 1, until |f_c| < F_release
  (hysteresis); the rotational correction is held meanwhile. f_c is the estimate less the tool's
  own inertial force: the sensor reads the environment's force minus m_tool a (the tool behind
  it accelerating with the tip), so f_c = -(F_ext + m_tool a), a the tip's acceleration from the
  measured twist (difference over a sample, first-order filter at f_accel). A probe swinging in
  free space then does not trip the retraction; a contact does (f_c_B output).

Outputs are the post-update values (X_c[k] = X_d[k] - E_X[k+1]): they depend directly on the
inputs of the same sample (declared from the CasADi sparsity), which keeps the force loop free of
an extra sample of delay. The loop is broken at the plant, whose outputs are state-only.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from fmus.model_description import EnumerationType

from .block import TWIST_RATE_UNITS, TWIST_UNITS, WRENCH_UNITS, Block, BlockBuilder
from .linalg import expm_zoh, from_row_major, rodrigues, row_major

MD = [10.0, 10.0, 10.0, 1.0, 1.0, 1.0]
BD = [400.0, 400.0, 400.0, 40.0, 40.0, 40.0]
KD = [1000.0, 1000.0, 1000.0, 100.0, 100.0, 100.0]
KP, KV = 120.0, 10.0
# lambda = beta |F_e|: with beta = Bd_z / |F_d| = 400 / 10 s/m the adaptive damping equals the
# nominal damping at the desired 10 N and exceeds it during an impact overshoot.
BETA = 40.0
F_GATE = 0.5          # N, |F_d| above which the force law runs on the force axis (law variable)
TAU_F = 0.005          # s, dE_f filter time constant (cut-off 1/(2 pi tau_f) = 32 Hz)
F_MAX, F_RELEASE = 50.0, 25.0   # N; above the paper's worst measured peak (34.7 N)
V_RETRACT = 0.05       # m/s
#: cut-off of the tip acceleration estimate for the retraction's inertia correction: a first-
#: order filter of the measured twist's difference; 50 Hz keeps a 23-26 Hz swing of the tool
#: (what a lightly damped drive makes) within 25 degrees of phase (assumed)
F_ACCEL = 50.0         # Hz
E_MAX = [0.1, 0.1, 0.1, 0.3, 0.3, 0.3]      # m, rad
DE_MAX = [0.1, 0.1, 0.1, 0.5, 0.5, 0.5]     # m/s, rad/s

P_S_T = [0.0, 0.0, -0.16]   # m, sensor origin seen from the tool tip (MJCF: tip 0.16 m out)


def tool_inertia_in_tool() -> list[float]:
    """The tool's inertia behind the sensor along the axes of {T} (kg): its mass plus its added
    mass (the MJCF's probe and hydro:probe, whose body axes are those of {T}); 0 without the
    plant's model."""
    try:
        from .plant_data import plant_model
        pm = plant_model()
        tool, hydro = pm.tool_params(), pm.hydro_params()[pm.TOOL_BODY]
    except (ImportError, OSError):
        return [0.0, 0.0, 0.0]
    return [float(tool.mass + m) for m in hydro.m_added]


def sensor_origin_in_tool() -> list[float]:
    """p_S_T from the plant's MJCF (the tool tip in {S} and R_T^S), else the constant above."""
    try:
        from .plant_data import plant_model
        pm = plant_model()
        tool = pm.tool_params()
    except (ImportError, OSError):
        return P_S_T
    return [float(v) for v in -np.asarray(tool.R_T_S).T @ np.asarray(tool.p_tip_S)]

TWIST = "1..3 m/s, 4..6 rad/s"
ACCEL = "1..3 m/s2, 4..6 rad/s2"
WRENCH = "1..3 N, 4..6 N.m"
#: per-element units of the 6-vector parameters [translational; rotational]
MASS_UNITS = ["kg"] * 3 + ["kg.m2"] * 3
DAMPING_UNITS = ["N.s/m"] * 3 + ["N.m.s/rad"] * 3
STIFFNESS_UNITS = ["N/m"] * 3 + ["N.m/rad"] * 3
POSE_UNITS = ["m"] * 3 + ["rad"] * 3

#: which admittance law runs; the values are the FMU's former integer ``mode``
ADMITTANCE_LAW = EnumerationType.of("AdmittanceLaw", [
    ("traditional", "traditional admittance, eq. (3), on every axis"),
    ("variable", "variable damping with adaptive feedback, eqs. (21-24), on force_axis")])


def clamp(x, lo, hi):
    return ca.fmin(ca.fmax(x, lo), hi)


def admittance() -> Block:
    b = BlockBuilder("admittance", "Outer-loop admittance: law traditional (eq. 3) or variable "
                     "damping with adaptive feedback (eqs. 21-24) on force_axis; "
                     "frames {B}, E_X = X_d - X_c, F_e = -F_ext_B (tool on environment)")
    p_d = b.input("p_d_B", 3, unit="m", description="desired tool-tip position in {B}")
    r_d_in = b.input("R_d_B", 9, start=[1, 0, 0, 0, 1, 0, 0, 0, 1],
                     description="desired tool orientation R_T_B in {B}, row-major")
    v_d = b.input("v_d_B", 6, unit=TWIST_UNITS,
                  description=f"desired tool twist in {{B}} ({TWIST})")
    a_d = b.input("a_d_B", 6, unit=TWIST_RATE_UNITS,
                  description=f"desired tool acceleration in {{B}} ({ACCEL})")
    f_d = b.input("F_d_B", 6, unit=WRENCH_UNITS, description="desired wrench of the tool ON the "
                  f"environment in {{B}} ({WRENCH}); pressing down 10 N = (0,0,-10,0,0,0)")
    f_ext = b.input("F_ext_B", 6, unit=WRENCH_UNITS, description="estimated wrench of the "
                    f"environment ON the tool in {{B}} ({WRENCH}), from the F/T estimator")
    b.input("p_ee_B", 3, unit="m", description="measured tool-tip position in {B} "
            "(not used by the law; kept for logging and interface symmetry)")
    v_ee = b.input("v_ee_B", 6, unit=TWIST_UNITS,
                   description=f"measured tool twist in {{B}} ({TWIST}), "
                   "the Xdot of eq. (23)")

    law = b.enumeration("law", ADMITTANCE_LAW, start="traditional",
                        description="traditional admittance (eq. 3) or variable damping with "
                        "adaptive feedback (eqs. 21-24) on force_axis", specialise=True)
    axis = b.parameter("force_axis", type="Integer", start=3, min=1, max=6,
                       description="force-tracked axis of {B} under law variable (1..3 = x,y,z "
                       "force, 4..6 = torques)")
    md = b.parameter("Md", 6, start=MD, unit=MASS_UNITS,
                     description="desired inertia of eq. (3) (1..3 kg, 4..6 kg.m2)")
    bd = b.parameter("Bd", 6, start=BD, unit=DAMPING_UNITS,
                     description="desired damping of eq. (3) (1..3 N.s/m, 4..6 N.m.s/rad)")
    kd = b.parameter("Kd", 6, start=KD, unit=STIFFNESS_UNITS,
                     description="desired stiffness of eq. (3) (1..3 N/m, 4..6 N.m/rad), not "
                     "used on the force axis under law variable")
    f_gate = b.parameter("F_gate", start=F_GATE, unit="N", description="law variable: the force "
                         "law runs on force_axis while |F_d_B[force_axis]| > F_gate, eq. (3) "
                         "otherwise")
    accel_ff = b.parameter("accel_ff_force", type="Integer", start=0, min=0, max=1,
                           description="1: a_c_B includes the force-tracked axis' correction "
                           "acceleration (0: a_c = a_d there, see docs)")
    kp = b.parameter("Kp", start=KP, unit="1", description="force-error gain of eq. (22)")
    kv = b.parameter("Kv", start=KV, unit="s", description="force-error-rate gain of eq. (22)")
    beta = b.parameter("beta", start=BETA, unit="s/m", description="adaptive gain of eq. (24): "
                       "lambda = beta |F_e| (s/m on force axes, s/rad on torque axes)")
    tau_f = b.parameter("tau_f", start=TAU_F, unit="s",
                        description="time constant of the first-order filter giving dE_f")
    f_max = b.parameter("F_max", start=F_MAX, unit="N",
                        description="contact-force limit |f_e| that starts the retraction")
    f_rel = b.parameter("F_release", start=F_RELEASE, unit="N",
                        description="|f_e| below which the retraction ends (hysteresis)")
    v_ret = b.parameter("v_retract", start=V_RETRACT, unit="m/s",
                        description="retraction speed along the surface normal")
    e_max = b.parameter("E_max", 6, start=E_MAX, unit=POSE_UNITS,
                        description="saturation of |E_X| (1..3 m, 4..6 rad)")
    de_max = b.parameter("dE_max", 6, start=DE_MAX, unit=TWIST_UNITS,
                         description=f"saturation of |dE_X| ({TWIST})")

    p_s_t = b.parameter("p_S_T", 3, start=sensor_origin_in_tool(), unit="m",
                        description="sensor-frame origin in the tool frame {T} (the torque of "
                        "F_ext_B is about it; the law refers it to the tool tip)")
    m_tool = b.parameter("m_tool_T", 3, start=tool_inertia_in_tool(), unit="kg",
                         description="the tool's inertia behind the sensor along the axes of "
                         "{T} (mass and added mass): the safety retraction removes its inertial "
                         "force from the estimate (0: none)")
    f_accel = b.parameter("f_accel", start=F_ACCEL, unit="Hz",
                          description="cut-off of the tip-acceleration estimate (first order) "
                          "of the retraction's inertia correction")

    e = b.state("E_X", 6, unit=POSE_UNITS,
                description="correction X_d - X_c (1..3 m, 4..6 rotation vector rad)")
    de = b.state("dE_X", 6, unit=TWIST_UNITS, description=f"rate of the correction ({TWIST})")
    z = b.state("E_f_filt", 6, unit=WRENCH_UNITS,
                description=f"low-passed force error E_f ({WRENCH})")
    r = b.state("retract_state", description="1 while the safety retraction is active")
    v_prev = b.state("v_tip_prev", 3, unit="m/s", description="last measured tip velocity")
    a_tip = b.state("a_tip_B", 3, unit="m/s2", description="filtered tip acceleration in {B}")
    started = b.state("started", description="0 before the first sample, then 1")
    ts = b.T_s

    # the estimator's torque is about the sensor origin; the orientation correction turns the
    # tool about its tip, so refer the torque to the tip: mu_tip = mu_S + (p_S - p_tip) x f
    lever = ca.mtimes(from_row_major(r_d_in), p_s_t)
    f_ext_tip = ca.vertcat(f_ext[:3], f_ext[3:] + ca.cross(lever, f_ext[:3]))
    f_e = -f_ext_tip
    e_f = f_d - f_e
    z_eff = ca.if_else(started > 0.5, z, e_f)
    tau_f = ca.fmax(tau_f, 1e-6)          # tau_f = 0 would divide by zero
    de_f = (e_f - z_eff) / tau_f
    b.next("E_f_filt", z_eff + (1 - ca.exp(-ts / tau_f)) * (e_f - z_eff))
    b.next("started", 1.0)

    # the force law runs on the force axis while the task asks for a force there; during a
    # force-free approach that axis keeps eq. (3), which follows X_d despite sensor bias or drag
    # (eq. 21 has no stiffness and would integrate any residual force into a drift)
    variable = law == ADMITTANCE_LAW.value_of("variable")
    tracked = ca.vertcat(*[variable * (axis == i + 1) * (ca.fabs(f_d[i]) > f_gate)
                           for i in range(6)])
    lam = tracked * beta * ca.fabs(f_e)
    delta_f = lam * v_ee                                   # eq. (23) as printed
    u_prop = f_e - kp * e_f - kv * de_f + delta_f          # enters with -lambda Xdot on the left
    u = ca.if_else(tracked, u_prop, -e_f)
    k_eff = (1 - tracked) * kd

    # each axis' stiffness is Kd, or 0 where the force law runs: both discretisations depend on
    # parameters only (computed when a parameter changes, not every sample), the sample picks one
    def zoh_step(i, stiffness):
        a = ca.vertcat(ca.horzcat(0, 1), ca.horzcat(-stiffness / md[i], -bd[i] / md[i]))
        ad, bz = expm_zoh(a, ca.vertcat(0, 1 / md[i]), ts, order=14, squarings=10)
        return ca.mtimes(ad, ca.vertcat(e[i], de[i])) + bz * u[i]

    e_new, de_new = [], []
    for i in range(6):
        x = ca.if_else(tracked[i], zoh_step(i, 0.0), zoh_step(i, kd[i]))
        e_new.append(x[0])
        de_new.append(x[1])
    e_new, de_new = ca.vertcat(*e_new), ca.vertcat(*de_new)
    e_new = e + clamp(e_new - e, -de_max * ts, de_max * ts)
    de_new = clamp(de_new, -de_max, de_max)
    dde = (u - bd * de_new - k_eff * e_new) / md

    # safety retraction with hysteresis, on the contact force: the estimate less the tool's
    # inertial force (the tip's acceleration from the measured twist, first sample: at rest)
    v_tip = v_ee[:3]
    a_raw = ca.if_else(started > 0.5, (v_tip - v_prev) / ts, ca.SX.zeros(3))
    a_new = a_tip + (1 - ca.exp(-2 * np.pi * ca.fmax(f_accel, 1e-6) * ts)) * (a_raw - a_tip)
    b.next("v_tip_prev", v_tip)
    b.next("a_tip_B", a_new)
    r_d = from_row_major(r_d_in)
    inertial = ca.mtimes(r_d, m_tool * ca.mtimes(r_d.T, a_new))
    f_c = -(f_ext[:3] + inertial)
    f_norm = ca.norm_2(f_c)
    r_new = ca.if_else(f_norm > f_max, 1.0, ca.if_else(f_norm < f_rel, 0.0, r))
    n_out = -f_c / ca.fmax(f_norm, 1e-9)
    e_ret = ca.vertcat(e[:3] - n_out * v_ret * ts, e[3:])
    de_ret = ca.vertcat(-n_out * v_ret, ca.SX.zeros(3))
    retracting = r_new > 0.5
    e_new = ca.if_else(retracting, e_ret, e_new)
    de_new = ca.if_else(retracting, de_ret, de_new)
    dde = ca.if_else(retracting, ca.SX.zeros(6), dde)

    saturated = ca.fabs(e_new) >= e_max
    e_new = clamp(e_new, -e_max, e_max)
    de_new = ca.if_else(saturated, 0.0, de_new)
    dde = ca.if_else(saturated, 0.0, dde)
    b.next("E_X", e_new)
    b.next("dE_X", de_new)
    b.next("retract_state", r_new)

    r_c = ca.mtimes(rodrigues(-e_new[3:]), from_row_major(r_d_in))
    b.output("p_c_B", p_d - e_new[:3], unit="m", description="compliant tool-tip position in {B}")
    b.output("R_c_B", row_major(r_c), description="compliant tool orientation R_T_B, row-major")
    b.output("v_c_B", v_d - de_new, unit=TWIST_UNITS,
             description=f"compliant tool twist in {{B}} ({TWIST})")
    # the acceleration feedforward leaves out the force-tracked axis' ddE (unless accel_ff_force):
    # there the apparent mass is Md/(1+Kp) = 0.08 kg, below the tool's mass behind the sensor,
    # and feeding ddE forward closes a sampled loop through the tool's inertial force on the
    # F/T sensor that diverges (period-2 chatter measured in the full co-simulation)
    ff = 1 - tracked * (1 - (accel_ff == 1))
    b.output("a_c_B", a_d - ff * dde, unit=TWIST_RATE_UNITS,
             description=f"compliant tool acceleration in {{B}} ({ACCEL})")
    b.output("lambda", lam, unit=DAMPING_UNITS, description="adaptive gain beta |F_e| applied "
             "on the force axis (eq. 24; 1..3 N.s/m, 4..6 N.m.s/rad), 0 elsewhere")
    b.output("delta_F", delta_f, unit=WRENCH_UNITS,
             description=f"adaptive term lambda (.) Xdot of eq. (23) ({WRENCH})")
    b.output("retract", r_new, unit="1", description="1 while the safety retraction is active")
    b.output("f_c_B", f_c, unit="N", description="the contact force the safety retraction "
             "watches (tool on environment, {B}): the estimate less the tool's inertial force")
    return b.build()
