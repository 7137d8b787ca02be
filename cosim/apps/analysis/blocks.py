"""The loops' linear time-invariant blocks, discrete at the controllers' period T_s
(python-control state-space systems): the controllers' laws, the drives and their delays, the
sensors, the joints' and the tip's plant (rigid or the harmonic drive's two-mass)."""

from __future__ import annotations

import math

import numpy as np


DF_SQRT = 1.1128  # describing-function gain of |x|^1/2 sign x at amplitude A is DF_SQRT/sqrt(A)


def python_control():
    import control

    return control


def _delay(n: int, T_s: float):
    ct = python_control()
    return ct.tf([1.0], [1.0] + [0.0] * n, T_s) if n > 0 else ct.tf([1.0], [1.0], T_s)


def joint_terms(p: dict, j: int, amplitude: float) -> tuple[float, float, float, float]:
    """Joint j's linearised law a = P_e e + P_de de + xi, xi[k+1] = xi[k] + T_s (I_e e +
    I_de de) (e = q_c - q, de = qd_c - qd): returns (P_e, P_de, I_e, I_de), already times
    the computed-torque gain M_hat / M."""
    gain = 1.0 + p["mass_error_pct"] / 100.0
    if p["pos_mode"] in (0, 1):
        return gain * p["Kp_joint"][j], gain * p["Kv_joint"][j], 0.0, 0.0
    eta = p["eta"][j]
    scale = 1.0 if p["st_scale_by_M"] else 1.0 / p["inertias"][j]
    k1 = DF_SQRT * p["T1"][j] / math.sqrt(amplitude) * scale
    k2 = 4.0 / (math.pi * amplitude) * p["T2"][j] * scale
    # a = eta de + k1 S + k2 int(S), S = de + eta e (the ST integral is forward Euler)
    return gain * k1 * eta, gain * (eta + k1), gain * k2 * eta, gain * k2


def controller_block(terms, T_s: float, name: str):
    """The law of joint_terms as a discrete state-space block: inputs e, de; output a."""
    ct = python_control()
    pe, pde, ie, ide = terms
    if ie == 0.0 and ide == 0.0:
        return ct.ss(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((1, 0)), [[pe, pde]], T_s,
                     inputs=["e", "de"], outputs=["a"], name=name)
    return ct.ss([[1.0]], [[T_s * ie, T_s * ide]], [[1.0]], [[pe, pde]], T_s,
                 inputs=["e", "de"], outputs=["a"], name=name)


def tip_controller(p: dict, amplitude: float, name: str = "ctrl"):
    """The joints' laws seen at the tip along z: sum_j w_j (law of joint j)."""
    terms = np.zeros(4)
    for j in range(6):
        terms += p["weights"][j] * np.array(joint_terms(p, j, amplitude))
    return controller_block(tuple(terms), p["T_s"], name)


def _semi_implicit(acc_x: np.ndarray, acc_u: np.ndarray, p: dict):
    """One communication step of the plant's integrator, as the MuJoCo plant does it:
    T_s / physics_dt steps of semi-implicit Euler (v+ = v + dt a(x, v, u), x+ = x + dt v+)
    with the input held. Unlike an exact ZOH discretisation this has no zero at z = -1, which
    decides the loops near the Nyquist frequency. Returns (A, B) over states [x, v]."""
    dt = p["physics_dt"]
    n = max(1, int(round(p["T_s"] / dt)))
    a1 = np.array([[1.0, 0.0], [0.0, 1.0]]) + dt * np.vstack([np.zeros((1, 2)), acc_x])
    b1 = dt * np.vstack([np.zeros((1, acc_u.shape[1])), acc_u])
    # x+ = x + dt v+: fold the updated velocity into the position row
    a1[0] += dt * a1[1]
    b1[0] += dt * b1[1]
    a, b = np.eye(2), np.zeros_like(b1)
    for _ in range(n):
        a, b = a1 @ a, a1 @ b + b1
    return a, b


def actuator(p: dict, name: str, joint: int | None = None):
    """Commanded -> applied acceleration: torque delay (samples) and torque bandwidth (of
    ``joint``; for the tip, of the slowest joint that moves it along the force axis)."""
    ct = python_control()
    T_s = p["T_s"]
    blocks = []
    n = int(round(p["torque_delay_s"] / T_s))
    if n > 0:
        blocks.append(ct.ss(_delay(n, T_s)))
    bandwidths = p["torque_bandwidth_hz"]
    if joint is not None:
        fb = bandwidths[joint]
    else:
        moving = [b for b, w in zip(bandwidths, p["weights"]) if abs(w) > 0.05 and b > 0]
        fb = min(moving) if moving else 0.0
    wb = 2 * math.pi * fb
    if wb > 0:
        if p.get("torque_loop_order", 1) == 2:
            z = p.get("torque_loop_damping", 0.7)
            lag = ct.tf([wb * wb], [1.0, 2 * z * wb, wb * wb])
        else:
            lag = ct.tf([wb], [1.0, wb])
        blocks.append(ct.c2d(ct.ss(lag), T_s, "zoh"))
    sys = ct.ss(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[1.0]], T_s)
    for b in blocks:
        sys = b * sys
    return ct.ss(sys, inputs=["a_cmd"], outputs=["a_act"], name=name)


def ik_difference(T_s: float, inp: str, out: str, name: str):
    """qd_c[k] = (q_c[k] - q_c[k-1]) / T_s, as the IK outputs its velocity."""
    ct = python_control()
    return ct.ss([[0.0]], [[1.0]], [[-1.0 / T_s]], [[1.0 / T_s]], T_s, inputs=[inp],
                 outputs=[out], name=name)


def _zoh(a: np.ndarray, b: np.ndarray, T_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact discretisation of x' = a x + b u with u held over T_s."""
    from scipy.linalg import expm

    n, m = b.shape
    big = np.zeros((n + m, n + m))
    big[:n, :n], big[:n, n:] = a, b
    e = expm(big * T_s)
    return e[:n, :n], e[:n, n:]


def _two_mass(m_motor: float, m_link: float, k_s: float, d_s: float, k_env: float,
              c_env: float, force_gain: float, T_s: float, n_inputs: int = 1,
              d_link: float = 0.0, drive: dict | None = None):
    """Motor side and link side coupled by a spring k_s and damper d_s, the link against an
    environment (k_env, c_env), driven on the motor side by force_gain * u[0] - u[1] (the
    second input, if any, is the fed-forward force estimate): states [x_m, x_l, v_m, v_l],
    ZOH at T_s (the plant's elastic joint is implicit in the spring, so exact here); returns
    (A, B, acc_l) with acc_l the row that gives the link's acceleration from the states.
    d_link: the joint's viscous friction, on the link (as the plant applies it)."""
    if drive is not None:
        return _servo_two_mass(m_motor, m_link, k_s, d_s, k_env, c_env, force_gain, T_s,
                               n_inputs, d_link, drive)
    a = np.zeros((4, 4))
    a[0, 2] = a[1, 3] = 1.0
    a[2] = np.array([-k_s, k_s, -d_s, d_s]) / m_motor
    a[3] = np.array([k_s, -k_s - k_env, d_s, -d_s - c_env - d_link]) / m_link
    b = np.zeros((4, n_inputs))
    b[2, 0] = force_gain / m_motor
    if n_inputs > 1:
        b[2, 1] = -1.0 / m_motor
    ad, bd = _zoh(a, b, T_s)
    return ad, bd, a[3:4, :]


def _servo_two_mass(m_motor, m_link, k_s, d_s, k_env, c_env, force_gain, T_s, n_inputs, d_link,
                    drive):
    """The two-mass with the servo drive on the motor side (preset realistic): the drive adds
    Kv e + Ki I, e = qd_ref + Kp (q_ref - x_m) - v_m, I' = e, and the motor side's viscous
    friction -b v_m. States [x_m, x_l, v_m, v_l, I]; inputs [u, (F_est), qd_ref, q_ref]: the
    references after the command delay, as the drive gets them."""
    kv, ki, kp, bm = drive["kv"], drive["ki"], drive["kp"], drive["b"]
    a = np.zeros((5, 5))
    a[0, 2] = a[1, 3] = 1.0
    a[2] = np.array([-k_s - kv * kp, k_s, -d_s - kv - bm, d_s, ki]) / m_motor
    a[3] = np.array([k_s, -k_s - k_env, d_s, -d_s - c_env - d_link, 0.0]) / m_link
    a[4] = np.array([-kp, 0.0, -1.0, 0.0, 0.0])
    b = np.zeros((5, n_inputs + 2))
    b[2, 0] = force_gain / m_motor
    if n_inputs > 1:
        b[2, 1] = -1.0 / m_motor
    b[2, n_inputs] = kv / m_motor            # qd_ref
    b[2, n_inputs + 1] = kv * kp / m_motor   # q_ref
    b[4, n_inputs], b[4, n_inputs + 1] = 1.0, kp
    ad, bd = _zoh(a, b, T_s)
    return ad, bd, a[3:4, :]


def references(p: dict, name: str = "refs"):
    """q_c, qd_c -> q_ref, qd_ref: the drives' references behind the command delay."""
    ct = python_control()
    T_s = p["T_s"]
    n = int(round(p["torque_delay_s"] / T_s))
    if n <= 0:
        return ct.ss(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((2, 0)), np.eye(2), T_s,
                     inputs=["q_c", "qd_c"], outputs=["q_ref", "qd_ref"], name=name)
    return ct.ss(ct.append(ct.ss(_delay(n, T_s)), ct.ss(_delay(n, T_s))), inputs=["q_c", "qd_c"],
                 outputs=["q_ref", "qd_ref"], name=name)


def joint_sensor(p: dict, side: str = "link", outputs=("x", "v"), name: str = "jsense"):
    """What the arm's joint sensors report (realistic ``realism_joint_sampling``): the
    position sampled and published one sample later (and any further whole samples of
    delay), the velocity a first-order low-pass (``velocity_filter_hz``) of the backward
    difference of the samples, published with it. Inputs x_SIDE, v_SIDE (side "link": the
    output-side encoders, "motor": the motor-side ones, sampled alike); outputs x, v (ideal:
    the true values)."""
    ct = python_control()
    T_s = p["T_s"]
    inputs, outputs = [f"x_{side}", f"v_{side}"], list(outputs)
    n = int(round(p.get("joint_sample_delay_s", 0.0) / T_s))
    if n <= 0:
        return ct.ss(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((2, 0)), np.eye(2), T_s,
                     inputs=inputs, outputs=outputs, name=name)
    fc = p.get("velocity_filter_hz", 0.0)
    alpha = 1.0 - math.exp(-2 * math.pi * fc * T_s) if fc > 0 else 1.0
    # states [x[k-1], y[k-1]]: y[k] = (1 - alpha) y[k-1] + alpha (x[k] - x[k-1]) / T_s
    A = np.array([[0.0, 0.0], [-alpha / T_s, 1.0 - alpha]])
    B = np.array([[1.0, 0.0], [alpha / T_s, 0.0]])
    sys = ct.ss(A, B, np.eye(2), np.zeros((2, 2)), T_s)
    if n > 1:
        sys = ct.append(ct.ss(_delay(n - 1, T_s)), ct.ss(_delay(n - 1, T_s))) * sys
    return ct.ss(sys, inputs=inputs, outputs=outputs, name=name)


def joint_plant(p: dict, j: int):
    """Joint j under computed torque, a_act -> (q, qd) of the encoder the servo reads: a
    double integrator, or with ``elastic`` the motor/link two-mass of the harmonic drive (the
    torque M_jj a_act on the rotor, the encoder on the link, or on the rotor with
    ``servo_sensing`` = "motor"). Outputs x_link, v_link: the servo's encoder either way."""
    ct = python_control()
    T_s = p["T_s"]
    if not p.get("elastic"):
        ad, bd = _semi_implicit(np.zeros((1, 2)), np.ones((1, 1)), p)
        return ct.ss(ad, bd, np.eye(2), np.zeros((2, 1)), T_s, inputs=["a_act"],
                     outputs=["x_link", "v_link"], name="joint")
    drive = p.get("drive")
    joint_drive = None if drive is None else {"kv": drive["kv"][j], "ki": drive["ki"][j],
                                              "kp": drive["kp"], "b": drive["b"][j]}
    ad, bd, _ = _two_mass(p["motor_inertia"][j], p["link_inertias"][j],
                          p["joint_stiffness"][j], p["transmission_damping"][j], 0.0, 0.0,
                          p["inertias"][j], T_s, d_link=p["link_damping"][j], drive=joint_drive)
    c = np.zeros((2, ad.shape[0]))
    if p.get("servo_sensing", "link") == "motor":
        c[0, 0] = c[1, 2] = 1.0  # the rotor: collocated with the torque
    else:
        c[0, 1] = c[1, 3] = 1.0
    inputs = ["a_act"] + (["qd_ref", "q_ref"] if joint_drive else [])
    return ct.ss(ad, bd, c, np.zeros((2, len(inputs))), T_s, inputs=inputs,
                 outputs=["x_link", "v_link"], name="joint")


def tip_block(p: dict):
    """The tip along z of {B} in contact: inputs a_act (commanded acceleration) and F_est
    (the estimate, fed forward as -J^T F_est); outputs x_link, v_link, F_true = -k x - c v
    (the pipe on the probe, +z up) and F_meas (what the F/T sensor sees)."""
    ct = python_control()
    T_s = p["T_s"]
    k, c, m_t = p["k_contact"], p["c_contact"], p["m_tip"]
    # the F/T sensor sits between the arm and the tool: besides the contact it measures the
    # tool's own inertial force, -m_tool a; the estimator does not remove it (it compensates
    # the static weight and buoyancy only)
    m_tool = p["m_tool"]
    outputs = ["x_link", "v_link", "x_motor", "v_motor", "F_true", "F_meas"]
    if p.get("elastic"):
        # the drives' springs between the rotors (driven) and the links (on the pipe); with
        # the servo drives their loops on the rotors, references q_ref, qd_ref
        drive = p.get("drive_tip")
        ad, bd, acc_l = _two_mass(p["m_motor"], p["m_link"], p["k_drive"], p["d_drive"], k, c,
                                  m_t, T_s, n_inputs=2, d_link=p["d_link"], drive=drive)
        n = ad.shape[0]
        rows = np.zeros((4, n))
        rows[0, 1] = rows[1, 3] = rows[2, 0] = rows[3, 2] = 1.0
        true = np.zeros((1, n))
        true[0, 1], true[0, 3] = -k, -c
        cc = np.vstack([rows, true, true - m_tool * acc_l])
        inputs = ["a_act", "F_est"] + (["qd_ref", "q_ref"] if drive else [])
        return ct.ss(ad, bd, cc, np.zeros((6, len(inputs))), T_s, inputs=inputs,
                     outputs=outputs, name="tip")
    # rigid: m_t x'' + c x' + k x = m_t a_act - F_est (the estimate fed forward, held); the
    # sensor's inertial term with the acceleration of the same step (the plant's sensors are
    # evaluated in its acceleration stage)
    acc_x, acc_u = np.array([[-k / m_t, -c / m_t]]), np.array([[1.0, -1.0 / m_t]])
    ad, bd = _semi_implicit(acc_x, acc_u, p)
    c_meas = np.array([[-k, -c]]) - m_tool * acc_x
    d_meas = -m_tool * acc_u
    # a rigid joint: the rotor is the link
    return ct.ss(ad, bd, np.vstack([np.eye(2), np.eye(2), [[-k, -c]], c_meas]),
                 np.vstack([np.zeros((5, 2)), d_meas]), T_s, inputs=["a_act", "F_est"],
                 outputs=outputs, name="tip")


def ik_block(p: dict):
    """The IK along the force axis (closed-loop IK with exact kinematics, tip coordinates):
    qd_c = v_c + K_ik (x_c - x_ik), x_ik+ = x_ik + T_s qd_c, q_c = x_ik+ (the output is the
    post-update value), qdd_c = K_ik (v_c - qd_c) (its acceleration feedforward, a_c = a_d on
    the force axis). Inputs x_c, v_c; outputs q_c, qd_c, qdd_c."""
    ct = python_control()
    T_s, k = p["T_s"], p["K_ik"]
    # state x_ik; u = [x_c, v_c]
    A = [[1.0 - T_s * k]]
    B = [[T_s * k, T_s]]
    C = [[1.0 - T_s * k], [-k], [k * k]]
    D = [[T_s * k, T_s], [k, 1.0], [-k * k, 0.0]]
    return ct.ss(A, B, C, D, T_s, inputs=["x_c", "v_c"], outputs=["q_c", "qd_c", "qdd_c"],
                 name="ik")


def sensor_block(p: dict):
    """The plant's F/T low-pass (first order at its physics step, fed with the wrench at the
    step's start) and any sensor delay: F_meas -> F_est."""
    ct = python_control()
    T_s, dt, fc = p["T_s"], p["physics_dt"], p["ft_cutoff_hz"]
    if fc > 0 and p.get("ft_order", 1) == 2:
        # the realistic sensor: a second-order Butterworth (bilinear, pre-warped) every
        # physics step, read every sample
        wc = 2 * math.pi * fc
        butter = ct.ss(ct.tf([wc * wc], [1.0, math.sqrt(2.0) * wc, wc * wc]))
        step = ct.c2d(butter, dt, "tustin", prewarp_frequency=wc)
        n_sub = max(1, int(round(T_s / dt)))
        a_, b_ = np.asarray(step.A), np.asarray(step.B)
        a_n, b_n = np.eye(a_.shape[0]), np.zeros_like(b_)
        for _ in range(n_sub):  # the input held over the sample
            a_n, b_n = a_ @ a_n, a_ @ b_n + b_
        sys = ct.ss(a_n, b_n, step.C, step.D, T_s)
    elif fc > 0:
        alpha = 1.0 - math.exp(-2 * math.pi * fc * dt)
        if abs(dt - T_s) < 1e-12:
            sys = ct.ss([[1.0 - alpha]], [[alpha]], [[1.0]], [[0.0]], T_s)
        else:
            wf = -math.log(1.0 - alpha) / dt
            sys = ct.c2d(ct.ss([[-wf]], [[wf]], [[1.0]], [[0.0]]), T_s, "zoh")
    else:
        sys = ct.ss(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[1.0]], T_s)
    n = int(round(p["sensor_delay_s"] / T_s))
    if n > 0:
        sys = ct.ss(_delay(n, T_s)) * sys
    return ct.ss(sys, inputs=["F_meas"], outputs=["F_est"], name="sensor")


def admittance_block(p: dict, v_input: str = "v"):
    """The admittance's force axis (perturbation model): inputs F_est (environment on tool,
    +z up), v (measured tool velocity; named ``v_input``), F_d (desired, tool on environment); output
    x_c_out = -E[k+1], v_c = -dE[k+1] (the compliant frame's rate, which the IK gets) and
    f_e = -F_est (tool on environment)."""
    ct = python_control()
    from scipy.linalg import expm

    T_s = p["T_s"]
    md, bd = p["Md"], p["Bd"]
    kd = p["Kd"] if p["adm_mode"] == 0 else 0.0
    a = np.array([[0.0, 1.0], [-kd / md, -bd / md]])
    big = np.zeros((3, 3))
    big[:2, :2], big[:2, 2] = a, [0.0, 1.0 / md]
    e = expm(big * T_s)
    ad, bz = e[:2, :2], e[:2, 2:3]
    if p["adm_mode"] == 1:
        kp, kv, tau = p["Kp"], p["Kv"], p["tau_f"]
        lam = p["beta"] * p["F_d"]
        alpha = 1.0 - math.exp(-T_s / tau)
        # states [E, dE, z_f]; e_f = F_d - f_e = F_d + F_est; de_f = (e_f - z_f) / tau
        # u = f_e - Kp e_f - Kv de_f + lam v = -F_est - Kp (F_d + F_est) - Kv (e_f - z_f)/tau + lam v
        # inputs [F_est, v, F_d]
        du = np.array([[-1.0 - kp - kv / tau, lam, -kp - kv / tau]])
        cu = np.array([[0.0, 0.0, kv / tau]])  # u's dependence on the states (z_f)
        A = np.zeros((3, 3))
        A[:2, :2] = ad
        A[:2, :] += bz @ cu
        A[2, 2] = 1.0 - alpha
        B = np.zeros((3, 3))
        B[:2, :] = bz @ du
        B[2, :] = alpha * np.array([1.0, 0.0, 1.0])
        # outputs: x_c_out = -E[k+1], v_c = -dE[k+1] (rows 0, 1 of A x + B u); f_e = -F_est
        C = np.vstack([-A[0:2, :], np.zeros((1, 3))])
        D = np.vstack([-B[0:2, :], [[-1.0, 0.0, 0.0]]])
    else:
        # eq. 3: u = -E_f = f_e - F_d = -F_est - F_d; states [E, dE]
        du = np.array([[-1.0, 0.0, -1.0]])
        A = ad
        B = bz @ du
        C = np.vstack([-A[0:2, :], np.zeros((1, 2))])
        D = np.vstack([-B[0:2, :], [[-1.0, 0.0, 0.0]]])
    return ct.ss(A, B, C, D, T_s, inputs=["F_est", v_input, "F_d"],
                 outputs=["x_c_out", "v_c", "f_e"], name="adm")
