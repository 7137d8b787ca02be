"""The position_controller FMU: eqs. (2), (14)-(20) against numpy, USDE convergence, ST vs CTC.

The numpy side takes M, C, G, D, J from MuJoCo (tests/reference_arm.py), never
from CasADi. The closed-loop tests simulate the rigid MJCF arm with mujoco in Python, the FMU
driven through tests/fmu_driver.py.
"""

from __future__ import annotations

import numpy as np
import pytest
from fmpy import read_model_description
from reference_arm import ReferenceArm

from fmu_driver import FmuDriver

from controllers.position_controller import KP_JOINT, KV_JOINT, PAPER_K, PAPER_T1, PAPER_T2
from fmus.plant import model as plant_model

N = 6
CTC, CTC_USDE, CTC_USDE_ST, CTC_USDE_ST_IMPLICIT = 0, 1, 2, 3  # control_law's values
ERROR_KEYS = ("mass", "com", "inertia", "hydro", "buoyancy")
HOME = np.array([0.0, 0.7678, 1.4274, 0.0, 0.9463, 0.0])


def numpy_law(x: dict) -> dict:
    """The block's law from its documented equations, numpy + MuJoCo terms."""
    arm = ReferenceArm({k: x[f"{k}_error_pct"] for k in ERROR_KEYS})
    q, qd = x["q"], x["qd"]
    arm.set(q, qd)
    mass = arm.mass(added=True)
    n = arm.coriolis(added=True) + arm.drag() + arm.joint_damping() + arm.restoring()
    js = arm.site_jac("ft_site")
    p = mass @ qd
    h = -arm.mdot_qd(added=True) + n
    first = x["usde_init"] == 1 and x["started"] == 0
    pf, hf, fef = (p, h, x["F_ext_B"]) if first else (x["P_f"], x["H_f"], x["F_ef"])
    tauf = h - js.T @ x["F_ext_B"] if first else x["tau_f"]
    tau_dist = (p - pf) / x["k"] + hf - tauf - js.T @ fef                     # eq. (16)
    e, de = x["q_c"] - q, x["qd_c"] - qd
    s = de + x["eta"] * e                                                       # eq. (17)
    sign = np.sign(s)
    st = x["T1"] * np.sqrt(np.abs(s)) * sign + x["T2"] * x["z"]
    is_st = x["control_law"] in (CTC_USDE_ST, CTC_USDE_ST_IMPLICIT)
    if x["control_law"] == CTC_USDE_ST_IMPLICIT:
        m_eff = np.ones(N) if x["st_scale_by_M"] else np.diag(mass)
        st, sign = implicit_st_numpy(s, x["z"], x["T1"], x["T2"], m_eff, x["T_s"])
    common = n - js.T @ x["F_ext_B"]
    if is_st:
        xi_dot = x["qdd_c"] + x["eta"] * de
        if x["st_scale_by_M"]:
            tau_raw = mass @ (xi_dot + st) + common - tau_dist                 # eqs. (19), (2)
        else:
            tau_raw = st + mass @ xi_dot + common - tau_dist                   # eq. (20)
    else:
        accel = x["qdd_c"] + x["Kv_joint"] * de + x["Kp_joint"] * e + x["Ki_joint"] * x["e_int"]
        tau_raw = mass @ accel + common                                          # eq. (2)
        if x["control_law"] == CTC_USDE:
            tau_raw = tau_raw - tau_dist
    tau = np.clip(tau_raw, -x["tau_max"], x["tau_max"])
    a = np.exp(-x["T_s"] / x["k"])

    def pushes_saturated(direction):
        return (((tau_raw >= x["tau_max"]) & (direction > 0))
                | ((tau_raw <= -x["tau_max"]) & (direction < 0)))

    z = x["z"] + x["T_s"] * sign * ~pushes_saturated(sign)
    z = np.clip(z, -x["z_max"], x["z_max"]) if is_st else np.zeros(N)
    e_int = x["e_int"] + x["T_s"] * e * ~pushes_saturated(e)
    e_int = np.zeros(N) if is_st else np.clip(e_int, -x["e_int_max"], x["e_int_max"])
    nxt = {"P_f": a * pf + (1 - a) * p, "H_f": a * hf + (1 - a) * h,
           "F_ef": a * fef + (1 - a) * x["F_ext_B"], "tau_f": a * tauf + (1 - a) * tau, "z": z,
           "e_int": e_int}
    return {"tau": tau, "tau_dist_hat": tau_dist, "S": s, "e": e, "next": nxt}


def implicit_st_numpy(s, z, t1, t2, m, h):
    """Implicit Euler of m S' = -(T1 |S|^1/2 v + T2 z), z' = v, v in sign(S), per joint: the
    inclusion solved numerically (bisection on |S+|), not by the block's closed form.
    Returns (T1 |S+|^1/2 v + T2 (z + h v), v)."""
    terms, signs = np.zeros(len(s)), np.zeros(len(s))
    for i in range(len(s)):
        def residual(sp, v):  # S+ - (S - h/m (T1 |S+|^1/2 v + T2 (z + h v)))
            return sp - (s[i] - h / m[i] * (t1[i] * np.sqrt(abs(sp)) * v + t2[i] * (z[i] + h * v)))

        w = s[i] - h * t2[i] * z[i] / m[i]  # S+ if v were 0
        c2 = h * h * t2[i] / m[i]
        if abs(w) <= c2:  # S+ = 0 with v = w / c2 in [-1, 1]
            v, sp = w / c2, 0.0
        else:  # S+ has the sign of w; |S+| in (0, |w|) where residual changes sign
            v, lo, hi = float(np.sign(w)), 0.0, abs(w)
            for _ in range(200):
                mid = 0.5 * (lo + hi)
                lo, hi = (mid, hi) if v * residual(v * mid, v) < 0 else (lo, mid)
            sp = v * 0.5 * (lo + hi)
        assert abs(residual(sp, v)) < 1e-12
        terms[i] = t1[i] * np.sqrt(abs(sp)) * v + t2[i] * (z[i] + h * v)
        signs[i] = v
    return terms, signs


def random_case(rng, law, scale_m=0, usde_init=0, started=1, tau_max=None):
    rm_lo = np.array([-2.9, -2.0, -2.5, -2.9, -2.0, -3.0])
    x = {"control_law": law, "st_scale_by_M": scale_m, "usde_init": usde_init,
         "started": started,
         "q": rng.uniform(rm_lo, -rm_lo), "qd": rng.uniform(-1, 1, N)}
    x["q_c"] = x["q"] + rng.normal(0, 0.05, N)
    x["qd_c"] = x["qd"] + rng.normal(0, 0.1, N)
    x["qdd_c"] = rng.normal(0, 1, N)
    x["F_ext_B"] = rng.normal(0, [10, 10, 10, 1, 1, 1])
    x["Kp_joint"], x["Kv_joint"] = rng.uniform(20, 100, N), rng.uniform(5, 20, N)
    x["eta"], x["T1"], x["T2"] = rng.uniform(4, 10, N), rng.uniform(1, 3, N), rng.uniform(2, 8, N)
    x["k"] = rng.uniform(0.02, 0.1)
    x["tau_max"] = np.full(N, 1e3) if tau_max is None else tau_max
    x["z_max"] = rng.uniform(0.5, 2, N)
    x["T_s"] = 1e-3
    for key in ERROR_KEYS:
        x[f"{key}_error_pct"] = rng.uniform(-30, 30)
    x["P_f"], x["H_f"], x["tau_f"] = rng.normal(0, 1, N), rng.normal(0, 5, N), rng.normal(0, 5, N)
    x["F_ef"] = rng.normal(0, 5, N)
    x["z"] = rng.uniform(-0.5, 0.5, N)
    # drawn last, so that the draws above are those the cases were chosen with
    x["Ki_joint"], x["e_int_max"] = rng.uniform(0, 300, N), rng.uniform(0.05, 0.2, N)
    x["e_int"] = rng.uniform(-0.1, 0.1, N)
    return x


def run_case(path, x) -> tuple[dict, dict]:
    """Set every port of ``x`` on a fresh instance, read the outputs, step once, read states."""
    fmu = FmuDriver(path, initialize=False)
    for name, val in x.items():
        if name != "T_s":
            fmu.set(name, val)
    fmu.start()
    out = {k: fmu.get(k) for k in ("tau", "tau_dist_hat", "S", "e")}
    fmu.step(1e-3)
    nxt = {k: fmu.get(k) for k in ("P_f", "H_f", "F_ef", "tau_f", "z", "e_int")}
    fmu.close()
    return out, nxt


@pytest.mark.parametrize("law,scale_m,usde_init,started", [
    (0, 0, 0, 1), (1, 0, 0, 1), (2, 0, 0, 1), (2, 1, 0, 1), (1, 0, 1, 0), (2, 0, 1, 0),
    (2, 0, 1, 1), (3, 0, 0, 1), (3, 1, 0, 1)])
def test_law_equals_numpy(built_fmus, law, scale_m, usde_init, started):
    rng = np.random.default_rng(100 + 10 * law + 3 * scale_m + usde_init)
    for _ in range(3):
        x = random_case(rng, law, scale_m, usde_init, started)
        out, nxt = run_case(built_fmus["position_controller"], x)
        ref = numpy_law(x)
        for k in out:
            np.testing.assert_allclose(out[k], ref[k], atol=1e-9, rtol=0, err_msg=k)
        for k in nxt:
            np.testing.assert_allclose(nxt[k], ref["next"][k], atol=1e-9, rtol=0, err_msg=k)


def test_saturation_and_anti_windup_equal_numpy(built_fmus):
    rng = np.random.default_rng(5)
    for _ in range(3):
        x = random_case(rng, 2, tau_max=np.full(N, 0.5))
        x["q_c"] = x["q"] + rng.choice([-0.5, 0.5], N)  # large errors: saturates every joint
        out, nxt = run_case(built_fmus["position_controller"], x)
        ref = numpy_law(x)
        assert np.all(np.abs(out["tau"]) == 0.5)
        np.testing.assert_allclose(out["tau"], ref["tau"], atol=1e-12)
        np.testing.assert_allclose(nxt["z"], ref["next"]["z"], atol=1e-12)
        # some joints were pushed further into saturation: their integral did not move
        frozen = np.sign(ref["S"]) == np.sign(out["tau"])
        assert frozen.any()
        held = np.clip(x["z"], -x["z_max"], x["z_max"])
        np.testing.assert_allclose(nxt["z"][frozen], held[frozen])


def test_defaults_are_the_papers(built_fmus):
    md = read_model_description(str(built_fmus["position_controller"]))
    start = {v.name: v.start for v in md.modelVariables}
    assert int(start["control_law"]) == CTC_USDE_ST and float(start["k"]) == PAPER_K == 0.05
    items = {v.name: v for v in md.modelVariables}["control_law"].declaredType.items
    assert [(i.name, int(i.value)) for i in items] == [
        ("ctc", CTC), ("ctc_usde", CTC_USDE), ("ctc_usde_st", CTC_USDE_ST),
        ("ctc_usde_st_implicit", CTC_USDE_ST_IMPLICIT)]
    assert [float(start[f"Ki_joint[{i}]"]) for i in range(1, 7)] == [0.0] * 6  # eq. (2): PD
    assert [float(start[f"eta[{i}]"]) for i in range(1, 7)] == [8.0] * 6
    assert [float(start[f"T1[{i}]"]) for i in range(1, 7)] == PAPER_T1
    assert [float(start[f"T2[{i}]"]) for i in range(1, 7)] == PAPER_T2
    assert float(start["Kp_joint[1]"]) == KP_JOINT and float(start["Kv_joint[1]"]) == KV_JOINT
    assert float(start["T_s"]) == 1e-3
    m = plant_model.load_model()
    assert [float(start[f"tau_max[{i}]"]) for i in range(1, 7)] == list(m.actuator_ctrlrange[:, 1])


def test_feedthrough_declared(built_fmus):
    md = read_model_description(str(built_fmus["position_controller"]))
    deps = {o.variable.name: {d.name for d in o.dependencies} for o in md.outputs}
    tau2 = deps["tau[2]"]
    for name in ("q_c[2]", "qd_c[2]", "qdd_c[3]", "q[3]", "qd[1]", "F_ext_B[3]"):
        assert name in tau2, name
    assert "q_c[3]" in deps["tau[3]"] and "F_ext_B[1]" in deps["tau[6]"]
    assert deps["e[4]"] == {"q_c[4]", "q[4]"}
    assert deps["S[1]"] == {"q_c[1]", "qd_c[1]", "q[1]", "qd[1]"}
    # the USDE estimate uses the measured state and the filter states, not the reference
    assert not any(n.startswith(("q_c", "qd_c", "qdd_c")) for n in deps["tau_dist_hat[2]"])
    assert {"q[2]", "qd[2]"} <= deps["tau_dist_hat[2]"]


# ------------------------------------------------------------------------- closed loop
TAU_D = np.array([4.0, -6.0, 3.0, 0.8, -0.8, 0.4])  # N.m, constant joint disturbance


def closed_loop(path, law, t_end=1.5, tau_d=TAU_D, params=None, with_tau=False):
    """Hold HOME with the controller's model = the rigid MJCF (hydro and buoyancy errors of
    -100 % remove drag, added mass and buoyancy), under a constant disturbance from t = 0."""
    arm = ReferenceArm(frictionless=True)
    arm.start(HOME, tau_d)
    fmu = FmuDriver(path, name=f"law{law}", initialize=False)
    fmu.set("control_law", law)
    fmu.set("hydro_error_pct", -100.0)
    fmu.set("buoyancy_error_pct", -100.0)
    for name, value in (params or {}).items():
        fmu.set(name, value)
    fmu.start()
    fmu.set("q_c", HOME)
    vr_in = [fmu.vr[f"{k}[{i + 1}]"] for k in ("q", "qd") for i in range(N)]
    vr_tau = [fmu.vr[f"tau[{i + 1}]"] for i in range(N)]
    vr_est = [fmu.vr[f"tau_dist_hat[{i + 1}]"] for i in range(N)]
    steps = int(round(t_end / 1e-3))
    err, est, taus = np.zeros((steps, N)), np.zeros((steps, N)), np.zeros((steps, N))
    for k in range(steps):
        fmu.fmu.setReal(vr_in, list(arm.d.qpos) + list(arm.d.qvel))
        tau = np.array(fmu.fmu.getReal(vr_tau))
        est[k] = fmu.fmu.getReal(vr_est)
        err[k] = HOME - arm.d.qpos
        taus[k] = tau
        fmu.step(1e-3)
        arm.step(tau)
    fmu.close()
    return (err, est, taus) if with_tau else (err, est)


@pytest.fixture(scope="module")
def runs(built_fmus):
    return {law: closed_loop(built_fmus["position_controller"], law)
            for law in (CTC, CTC_USDE, CTC_USDE_ST)}


def test_usde_converges_to_a_constant_disturbance(runs):
    """tau_dist_hat reaches the injected torque within 5 filter constants (5 k = 0.25 s)."""
    _, est = runs[1]
    t = np.arange(len(est)) * 1e-3
    late = est[t >= 5 * PAPER_K]
    assert np.all(np.abs(late - TAU_D) <= 0.05 * np.abs(TAU_D) + 0.02), np.abs(late - TAU_D).max(0)
    # and not already at t = 0 (filters start at zero)
    assert np.abs(est[0]).max() < 1e-9


def test_st_has_smaller_steady_error_than_ctc(runs):
    steady = slice(1000, None)  # last 0.5 s
    rms = {law: np.sqrt(np.mean(runs[law][0][steady] ** 2, axis=0)) for law in runs}
    # CTC: a constant offset e = (M Kp_joint)^-1 tau_d; with USDE (+ ST) it is removed
    assert np.all(rms[2] < 0.1 * rms[0]), (rms[0], rms[2])
    assert np.all(rms[1] < 0.1 * rms[0])
    assert rms[0].max() > 1e-3


def test_hold_in_water_with_the_plant_fmu(built_fmus):
    """plant FMU (1 m/s current along -y_B as in the paper's Fig. 10, sensor noise, joint
    friction) -> ft_estimator -> position_controller with a 10 % mass error, holding the home
    pose: USDE and USDE-ST cut CTC's RMS joint error (0.5-1.5 s) to under a quarter, and the
    estimated wrench holds the sensor offsets and the probe's drag, not the tool's weight."""
    home = plant_model.home_q0()
    rms, f_mean = {}, {}
    for law in (CTC, CTC_USDE, CTC_USDE_ST):
        plant = FmuDriver(built_fmus["plant"], name="plant", initialize=False)
        ft = FmuDriver(built_fmus["ft_estimator"], name="ft", initialize=False)
        pc = FmuDriver(built_fmus["position_controller"], name="pc", initialize=False)
        plant.set("pipe_enabled", 0)
        pc.set("control_law", law)
        pc.set("mass_error_pct", 10.0)
        for s in (plant, ft, pc):
            s.start()
        pc.set("q_c", home)
        plant.set("v_current_B", [0.0, -1.0, 0.0])
        errs, forces = [], []
        for _ in range(1500):
            q, qd = plant.get("q"), plant.get("qd")
            ft.set("q", q)
            ft.set("ft_raw_S", plant.get("ft_raw_S"))
            f_ext = ft.get("F_ext_B")
            pc.set("q", q)
            pc.set("qd", qd)
            pc.set("F_ext_B", f_ext)
            plant.set("tau", pc.get("tau"))
            for s in (plant, ft, pc):
                s.step(1e-3)
            errs.append(home - q)
            forces.append(f_ext)
        for s in (plant, ft, pc):
            s.close()
        rms[law] = float(np.sqrt(np.mean(np.array(errs[500:]) ** 2)))
        f_mean[law] = np.mean(forces[500:], axis=0)
    assert rms[0] > 5e-3, rms  # CTC alone does show the current and the model error
    assert rms[1] < 0.25 * rms[0] and rms[2] < 0.25 * rms[0], rms
    # F_ext_B: the tool's 4.2 N net weight is removed (|f_z| is the offset only, |f_off| =
    # 1.8 N) and the probe's drag in the current (1/2 rho Cd A v^2 = 3 N, not calibrated out:
    # eq. 6 is static) shows along the flow
    assert abs(f_mean[2][2]) < 2.0 and f_mean[2][1] < -2.0, f_mean[2]


def test_implicit_super_twisting_does_not_chatter(built_fmus):
    """With ST gains 30x the paper's, the explicit law (eq. 20 with forward-Euler sign) chatters:
    the torque jumps by N.m every sample; the implicit discretisation of the same law holds the
    same pose with torque steps an order of magnitude smaller and no larger error."""
    gains = {"T1": list(30 * np.array(PAPER_T1)), "T2": list(30 * np.array(PAPER_T2))}
    late = slice(1000, None)  # last 0.5 s
    out = {}
    for law in (CTC_USDE_ST, CTC_USDE_ST_IMPLICIT):
        err, _, tau = closed_loop(built_fmus["position_controller"], law, params=gains,
                                  with_tau=True)
        out[law] = (np.sqrt(np.mean(err[late] ** 2, axis=0)),
                    np.mean(np.abs(np.diff(tau[late], axis=0)), axis=0))
    (rms_ex, dtau_ex), (rms_im, dtau_im) = out[CTC_USDE_ST], out[CTC_USDE_ST_IMPLICIT]
    assert dtau_ex.min() > 1.0, dtau_ex  # N.m per sample: chatter
    assert np.all(dtau_im < 0.1 * dtau_ex), (dtau_im, dtau_ex)
    assert np.all(rms_im <= rms_ex), (rms_im, rms_ex)


def test_implicit_step_lands_on_the_surface_near_zero(built_fmus):
    """Close to S = 0 (|S - h T2 z / m| <= h^2 T2 / m) the implicit step reaches S+ = 0 with a
    fractional sign: the integral z moves by less than T_s and the next S the nominal model
    predicts is 0."""
    rng = np.random.default_rng(7)
    x = random_case(rng, CTC_USDE_ST_IMPLICIT, scale_m=1)
    x["z"] = np.zeros(N)
    x["q_c"], x["qd_c"] = x["q"].copy(), x["qd"] + np.linspace(-1, 1, N) * 0.5 * 1e-6 * x["T2"]
    out, nxt = run_case(built_fmus["position_controller"], x)
    # S = de here; h^2 T2 = 1e-6 T2 > |S|: every joint is inside
    v = nxt["z"] / 1e-3
    np.testing.assert_allclose(v, out["S"] / (1e-6 * x["T2"]), rtol=1e-9)
    assert np.all(np.abs(v) < 1.0) and np.abs(v).max() > 0.3
    np.testing.assert_allclose(nxt["z"], numpy_law(x)["next"]["z"], atol=1e-12)


def test_ctc_integral_removes_the_steady_error(built_fmus):
    """CTC's PD leaves a constant offset (M Kp_joint)^-1 tau_d under a constant disturbance;
    the integral term Ki_joint (a triple pole at -8 rad/s: 192, 24, 512) removes it."""
    pid = {"Kp_joint": [192.0] * N, "Kv_joint": [24.0] * N, "Ki_joint": [512.0] * N}
    pd = {**pid, "Ki_joint": [0.0] * N}
    steady = slice(2500, None)  # last 0.5 s of 3 s
    rms = {}
    for name, params in (("pd", pd), ("pid", pid)):
        err, _ = closed_loop(built_fmus["position_controller"], CTC, t_end=3.0, params=params)
        rms[name] = np.sqrt(np.mean(err[steady] ** 2, axis=0))
    assert rms["pd"].max() > 1e-3, rms["pd"]
    assert np.all(rms["pid"] < 0.01 * rms["pd"]), (rms["pid"], rms["pd"])
