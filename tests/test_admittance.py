"""build/fmus/admittance.fmu against an independent numpy implementation and on a 1-D wall.

Signs (docs/controllers_outer.md): F_ext_B = environment on tool, F_e = -F_ext_B, F_d_B of the
same kind as F_e (pressing down 10 N: F_d_z = -10), E_X = X_d - X_c, E_f = F_d - F_e.
"""

from __future__ import annotations

import numpy as np
import pytest
from fmpy import read_model_description
from scipy.linalg import expm

from fmu_driver import FmuDriver

T_S = 1e-3
IN = {"p_d_B": 3, "R_d_B": 9, "v_d_B": 6, "a_d_B": 6, "F_d_B": 6, "F_ext_B": 6, "p_ee_B": 3,
      "v_ee_B": 6}
OUT = {"p_c_B": 3, "R_c_B": 9, "v_c_B": 6, "a_c_B": 6, "lambda": 6, "delta_F": 6, "retract": 1,
       "f_c_B": 3}
DEFAULTS = dict(law="traditional", force_axis=3, Md=[10, 10, 10, 1, 1, 1],
                Bd=[400, 400, 400, 40, 40, 40],
                Kd=[1000, 1000, 1000, 100, 100, 100], Kp=120.0, Kv=10.0, beta=40.0,
                tau_f=0.005, F_max=50.0, F_release=25.0, v_retract=0.05,
                E_max=[0.1, 0.1, 0.1, 0.3, 0.3, 0.3], dE_max=[0.1, 0.1, 0.1, 0.5, 0.5, 0.5],
                p_S_T=[0.0, 0.0, -0.16], F_gate=0.5, accel_ff_force=0,
                m_tool_T=[1.0, 1.0, 0.9], f_accel=50.0)


# ------------------------------------------------------------------ independent reference
def rot_exp(w):
    w = np.asarray(w, float)
    th = np.linalg.norm(w)
    k = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    if th < 1e-12:
        return np.eye(3) + k
    return np.eye(3) + np.sin(th) / th * k + (1 - np.cos(th)) / th**2 * k @ k


class AdmittanceRef:
    """The law of controllers/admittance.py re-derived in numpy (scipy expm for the ZOH)."""

    def __init__(self, **params):
        self.p = {k: np.asarray(v, float) if isinstance(v, list) else v
                  for k, v in {**DEFAULTS, **params}.items()}
        self.e, self.de, self.z = np.zeros(6), np.zeros(6), np.zeros(6)
        self.r, self.started = 0.0, False
        self.v_prev, self.a = np.zeros(3), np.zeros(3)

    def step(self, p_d_B, R_d_B, v_d_B, a_d_B, F_d_B, F_ext_B, p_ee_B, v_ee_B):
        P = self.p
        p_d, R_d, v_d, a_d, F_d, F_ext, v_ee = p_d_B, R_d_B, v_d_B, a_d_B, F_d_B, F_ext_B, v_ee_B
        F_ext = np.asarray(F_ext, float)
        lever = np.asarray(R_d, float).reshape(3, 3) @ P["p_S_T"]        # tip -> sensor origin
        f_e = -np.r_[F_ext[:3], F_ext[3:] + np.cross(lever, F_ext[:3])]  # torque about the tip
        e_f = np.asarray(F_d, float) - f_e
        z = self.z if self.started else e_f
        de_f = (e_f - z) / P["tau_f"]
        z_next = z + (1 - np.exp(-T_S / P["tau_f"])) * (e_f - z)
        tracked = np.zeros(6)
        i_f = P["force_axis"] - 1
        if P["law"] == "variable" and abs(F_d[i_f]) > P["F_gate"]:
            tracked[i_f] = 1.0
        lam = tracked * P["beta"] * np.abs(f_e)
        delta_f = lam * v_ee
        u = np.where(tracked > 0, f_e - P["Kp"] * e_f - P["Kv"] * de_f + delta_f, -e_f)
        k = (1 - tracked) * P["Kd"]
        e_new, de_new = np.zeros(6), np.zeros(6)
        for i in range(6):
            m, c = P["Md"][i], P["Bd"][i]
            a = np.array([[0, 1, 0], [-k[i] / m, -c / m, 1 / m], [0, 0, 0]])
            e_new[i], de_new[i], _ = expm(a * T_S) @ [self.e[i], self.de[i], u[i]]
        step = P["dE_max"] * T_S
        e_new = self.e + np.clip(e_new - self.e, -step, step)
        de_new = np.clip(de_new, -P["dE_max"], P["dE_max"])
        dde = (u - P["Bd"] * de_new - k * e_new) / P["Md"]
        # the contact force: the estimate plus the tool's inertia times the tip's acceleration
        v_tip = np.asarray(v_ee, float)[:3]
        a_raw = (v_tip - self.v_prev) / T_S if self.started else np.zeros(3)
        self.a = self.a + (1 - np.exp(-2 * np.pi * P["f_accel"] * T_S)) * (a_raw - self.a)
        self.v_prev = v_tip
        Rd = np.asarray(R_d, float).reshape(3, 3)
        f_c = -(F_ext[:3] + Rd @ (P["m_tool_T"] * (Rd.T @ self.a)))
        fn = np.linalg.norm(f_c)
        r = 1.0 if fn > P["F_max"] else (0.0 if fn < P["F_release"] else self.r)
        if r:
            n = -f_c / max(fn, 1e-9)
            e_new = np.r_[self.e[:3] - n * P["v_retract"] * T_S, self.e[3:]]
            de_new = np.r_[-n * P["v_retract"], np.zeros(3)]
            dde = np.zeros(6)
        sat = np.abs(e_new) >= P["E_max"]
        e_new = np.clip(e_new, -P["E_max"], P["E_max"])
        de_new[sat], dde[sat] = 0.0, 0.0
        self.e, self.de, self.z, self.r, self.started = e_new, de_new, z_next, r, True
        r_c = rot_exp(-e_new[3:]) @ np.asarray(R_d, float).reshape(3, 3)
        ff = 1 - tracked * (1 - P["accel_ff_force"])
        return {"p_c_B": p_d - e_new[:3], "R_c_B": r_c.ravel(), "v_c_B": v_d - de_new,
                "a_c_B": a_d - ff * dde, "lambda": lam, "delta_F": delta_f,
                "retract": np.array([r]), "f_c_B": f_c}


def random_rotation(rng):
    return rot_exp(rng.normal(size=3) * 1.0)


@pytest.fixture(scope="module")
def fmu(built_fmus):
    return built_fmus["admittance"]


@pytest.mark.parametrize("law", ["traditional", "variable"])
@pytest.mark.slow
def test_matches_numpy_reference(fmu, law):
    variable = int(law == "variable")
    rng = np.random.default_rng(10 + variable)
    params = dict(law=law, force_axis=int(rng.integers(1, 7)) if variable else 3,
                  Md=list(rng.uniform(0.5, 12, 6)), Bd=list(rng.uniform(20, 500, 6)),
                  Kd=list(rng.uniform(50, 1500, 6)), Kp=float(rng.uniform(50, 150)),
                  Kv=float(rng.uniform(1, 12)), beta=float(rng.uniform(5, 60)),
                  tau_f=float(rng.uniform(0.002, 0.03)), F_max=40.0, F_release=20.0,
                  p_S_T=list(rng.normal(size=3) * 0.1), F_gate=4.0, accel_ff_force=variable,
                  E_max=[0.02, 0.05, 0.05, 0.1, 0.2, 0.2],
                  # light: the random twists (0.2 m/s a sample) are 200 m/s2 of acceleration
                  m_tool_T=list(rng.uniform(0.002, 0.02, 3)), f_accel=float(rng.uniform(20, 200)))
    ref = AdmittanceRef(**params)
    sl = FmuDriver(fmu, params)
    worst = 0.0
    n_retract = 0
    for k in range(400):
        u = {"p_d_B": rng.normal(size=3), "R_d_B": random_rotation(rng).ravel(),
             "v_d_B": rng.normal(size=6), "a_d_B": rng.normal(size=6),
             "F_d_B": rng.normal(size=6) * 10, "F_ext_B": rng.normal(size=6) * 25,
             "p_ee_B": rng.normal(size=3), "v_ee_B": rng.normal(size=6) * 0.2}
        for name, val in u.items():
            sl.set(name, val)
        want = ref.step(**u)
        for name in OUT:
            worst = max(worst, np.max(np.abs(sl.get(name) - want[name])))
        n_retract += int(want["retract"][0])
        sl.step()
    sl.close()
    assert worst < 1e-9, worst
    assert 20 < n_retract < 380  # the hysteresis branch was exercised both ways


def test_declared_feedthrough(fmu):
    md = read_model_description(str(fmu))
    names = {v.valueReference: v.name for v in md.modelVariables if v.type == "Real"}
    deps = {o.variable.name: {d.name for d in (o.dependencies or [])}
            for o in md.outputs}
    assert {"p_d_B[3]", "F_d_B[3]", "F_ext_B[3]", "v_ee_B[3]"} <= deps["p_c_B[3]"]
    assert "p_ee_B[3]" not in deps["p_c_B[3]"]            # unused input
    assert deps["lambda[3]"] == {"F_ext_B[3]", "F_d_B[3]"}     # F_d: the F_gate switch
    assert deps["retract"] == {"F_ext_B[1]", "F_ext_B[2]", "F_ext_B[3]", "v_ee_B[1]",
                               "v_ee_B[2]", "v_ee_B[3]"} | {f"R_d_B[{i}]" for i in range(1, 10)}
    assert not any("p_ee_B" in d for ds in deps.values() for d in ds)
    assert names  # Real variables exist
    # and the feedthrough is real: a new F_ext changes p_c without a step
    sl = FmuDriver(fmu, {"law": "variable"})
    before = sl.get("p_c_B")
    sl.set("F_ext_B", [0, 0, 5.0, 0, 0, 0])
    after = sl.get("p_c_B")
    sl.close()
    assert after[2] != before[2] and np.all(after[:2] == before[:2])


@pytest.mark.parametrize("law", ["traditional", "variable"])
def test_free_space_tracks_desired(fmu, law):
    sl = FmuDriver(fmu, {"law": law})
    worst = 0.0
    for k in range(1500):
        t = k * T_S
        p = np.array([0.5 + 0.1 * np.sin(2 * t), 0.05 * t, -0.1 + 0.02 * np.cos(3 * t)])
        rd = rot_exp([0.2 * np.sin(t), 0.1, np.pi / 2]).ravel()
        v = np.array([0.2 * np.cos(2 * t), 0.05, -0.06 * np.sin(3 * t), 0.1, 0, 0])
        a = np.array([-0.4 * np.sin(2 * t), 0, -0.18 * np.cos(3 * t), 0, 0, 0])
        for name, val in (("p_d_B", p), ("R_d_B", rd), ("v_d_B", v), ("a_d_B", a)):
            sl.set(name, val)
        out = {n: sl.get(n) for n in OUT}
        worst = max(worst, *np.abs(out["p_c_B"] - p), *np.abs(out["R_c_B"] - rd),
                    *np.abs(out["v_c_B"] - v), *np.abs(out["a_c_B"] - a))
        assert out["retract"] == 0.0 and not np.any(out["lambda"])
        sl.step()
    sl.close()
    assert worst < 1e-12


def wall_run(fmu, law, k_wall=1.55e4, c_wall=60.0, depth=0.01, t_end=6.0):
    """1-D point inspection on a wall at z = 0, pressing down with F_d = -10 N.

    The tool is a 2 kg mass held by a critically damped 40 rad/s position servo on X_c (a stand-in
    for inner loop + arm), integrated at 0.1 ms; X_d comes down from 5 cm above the wall to
    ``depth`` below its surface (a surface-position error) in 2 s (minimum jerk).
    """
    sl = FmuDriver(fmu, {"law": law})
    m_t, w_s = 2.0, 40.0
    k_s, c_s = m_t * w_s**2, 2 * m_t * w_s
    z, v = 0.05, 0.0
    fz = []
    for k in range(int(t_end / T_S)):
        t = k * T_S
        s = min(t / 2.0, 1.0)
        zd = 0.05 + (-depth - 0.05) * (10 * s**3 - 15 * s**4 + 6 * s**5)
        vd = (-depth - 0.05) * 30 * s**2 * (1 - s) ** 2 / 2.0
        pen = -z
        f_env = max(0.0, k_wall * pen - c_wall * v) if pen > 0 else 0.0   # on the tool, +z
        sl.set("p_d_B", [0, 0, zd])
        sl.set("v_d_B", [0, 0, vd, 0, 0, 0])
        sl.set("F_d_B", [0, 0, -10.0, 0, 0, 0])
        sl.set("F_ext_B", [0, 0, f_env, 0, 0, 0])
        sl.set("v_ee_B", [0, 0, v, 0, 0, 0])
        zc, vc = sl.get("p_c_B")[2], sl.get("v_c_B")[2]
        fz.append(-f_env)          # F_e,z: the paper's sign (negative while pressing)
        for _ in range(10):
            pen = -z
            f_w = max(0.0, k_wall * pen - c_wall * v) if pen > 0 else 0.0
            v += 1e-4 * (k_s * (zc - z) + c_s * (vc - v) + f_w) / m_t
            z += 1e-4 * v
        sl.step()
    sl.close()
    return np.array(fz)


def test_wall_proposed_has_smaller_peak_and_settles(fmu):
    trad, prop = wall_run(fmu, "traditional"), wall_run(fmu, "variable")
    f_d = -10.0
    assert prop.min() > trad.min() + 3.0            # smaller peak |f_z| (Fig. 12a)
    assert abs(prop.min()) < 1.1 * abs(f_d)         # hardly any overshoot
    # eq. (21) at rest: Kp E_f = F_e, so F_e = Kp/(1+Kp) F_d (0.8 % short of F_d with Kp = 120)
    assert abs(prop[-1000:].mean() - 120 / 121 * f_d) < 0.05
    assert prop[-1000:].std() < 0.05
    # the traditional law regulates a position: the 1 cm surface error adds ~Kd-spring force
    assert abs(trad[-1] - f_d) > 2.0


def test_torque_is_referred_to_the_tool_tip(fmu):
    """A pure force at the tip (torque about the sensor = lever x f) turns nothing."""
    r_d = rot_exp([np.pi, 0, 0])                       # probe pointing down
    f = np.array([3.0, -2.0, 8.0])
    mu_s = np.cross(r_d @ np.array([0, 0, 0.16]), f)  # p_tip - p_S = R_d (0, 0, 0.16)
    for law in ("traditional", "variable"):
        sl = FmuDriver(fmu, {"law": law})
        sl.set("R_d_B", r_d.ravel())
        for _ in range(100):
            sl.set("F_ext_B", np.r_[f, mu_s])
            sl.step()
        assert np.allclose(sl.get("R_c_B"), r_d.ravel(), atol=1e-14)
        assert np.allclose(sl.get("v_c_B")[3:], 0, atol=1e-14)
        assert np.abs(sl.get("p_c_B")).max() > 1e-4       # the force part does act
        sl.close()


def test_adaptive_term_is_dissipative(fmu):
    """With contact force on z, a tool velocity v_ee,z makes the compliant frame accelerate
    against that velocity (the adaptive term adds damping)."""
    acc = {}
    for beta in (0.0, 40.0):
        sl = FmuDriver(fmu, {"law": "variable", "beta": beta, "accel_ff_force": 1})
        sl.set("F_d_B", [0, 0, -10.0, 0, 0, 0])
        sl.set("F_ext_B", [0, 0, 10.0, 0, 0, 0])
        sl.set("v_ee_B", [0, 0, -0.01, 0, 0, 0])     # moving down into the surface
        acc[beta] = sl.get("a_c_B")[2]
        lam, df = sl.get("lambda"), sl.get("delta_F")
        sl.close()
    assert lam[2] == pytest.approx(400.0) and np.all(lam[[0, 1, 3, 4, 5]] == 0)
    assert df[2] == pytest.approx(-4.0)
    # end-of-sample acceleration of an exact ZOH step from rest: (du / Md) (1 - Bd T_s / Md)
    assert acc[40.0] - acc[0.0] == pytest.approx(4.0 / 10.0 * (1 - 400 * T_S / 10), rel=2e-3)


def test_force_gate_and_acceleration_feedforward(fmu):
    """Mode 1, no force wanted: eq. (3) on z (a sensor bias gives a bounded offset, no drift);
    force wanted: the force law runs and, by default, a_c_z = a_d_z."""
    sl = FmuDriver(fmu, {"law": "variable"})
    sl.set("F_ext_B", [0, 0, -1.5, 0, 0, 0])          # an uncalibrated offset, free space
    sl.set("a_d_B", [0, 0, 0.3, 0, 0, 0])
    for _ in range(3000):
        sl.step()
    # eq. (3) at rest: Kd E = -E_f = F_e = 1.5 N -> X_c 1.5 mm below X_d
    assert sl.get("p_c_B")[2] == pytest.approx(-1.5 / 1000, rel=1e-3)
    assert sl.get("a_c_B")[2] == pytest.approx(0.3, abs=1e-4)   # settled (slow pole 2.7 1/s)
    assert sl.get("lambda")[2] == 0.0
    sl.set("F_d_B", [0, 0, -10.0, 0, 0, 0])
    assert sl.get("lambda")[2] == pytest.approx(40 * 1.5)
    sl.step()
    assert sl.get("a_c_B")[2] == 0.3                    # correction not fed forward
    assert sl.get("v_c_B")[2] < 0                       # seeking the surface (down)
    sl.close()


def test_the_tool_s_own_inertial_force_does_not_retract_and_a_contact_does(fmu):
    """A tool swinging at 24 Hz in free space (what an undamped drive made): the sensor reads
    its inertial force, -m_tool a, 80 N peak, and no contact; the retraction watches the
    estimate less that force and stays off. The same reading at rest is a contact: it retracts."""
    m_axial = 0.9
    w, amp = 2 * np.pi * 24.0, 0.56  # m/s: 84 m/s2, 76 N on 0.9 kg
    sl = FmuDriver(fmu, {"law": "variable", "m_tool_T": [1.0, 1.0, m_axial],
                         "R_d_B": [1, 0, 0, 0, -1, 0, 0, 0, -1]})  # probe pointing down
    sl.set("R_d_B", [1, 0, 0, 0, -1, 0, 0, 0, -1])
    flags, seen = [], []
    for k in range(400):
        t = k * T_S
        ramp = min(1.0, t / 0.1)  # the swing builds up over 0.1 s, as a resonance does
        v = ramp * amp * np.sin(w * t)
        a = ramp * amp * w * np.cos(w * t) + (amp / 0.1 * np.sin(w * t) if t < 0.1 else 0.0)
        sl.set("v_ee_B", [0, 0, v, 0, 0, 0])
        sl.set("F_ext_B", [0, 0, -m_axial * a, 0, 0, 0])
        flags.append(sl.get("retract"))
        seen.append(m_axial * abs(a))
        sl.step()
    assert max(seen[50:]) > 60.0 and not any(flags)
    sl.close()
    still = FmuDriver(fmu, {"law": "variable"})
    still.set("F_ext_B", [0, 0, max(seen), 0, 0, 0])
    still.step()
    still.step()
    assert still.get("retract") == 1.0
    still.close()


def test_safety_retracts_with_hysteresis(fmu):
    sl = FmuDriver(fmu, {"law": "variable"})
    sl.set("F_d_B", [0, 0, -10.0, 0, 0, 0])
    z = []
    flags = []
    for f in [10.0] * 50 + [60.0] * 200 + [30.0] * 100 + [10.0] * 50:
        sl.set("F_ext_B", [0, 0, f, 0, 0, 0])      # environment pushes the tool up
        flags.append(sl.get("retract"))
        z.append(sl.get("p_c_B")[2])
        sl.step()
    sl.close()
    flags, z = np.array(flags), np.array(z)
    assert not flags[:50].any() and flags[50:350].all() and not flags[350:].any()
    # retracting: X_c goes up (away from the surface, -F_e direction) at v_retract
    assert np.allclose(np.diff(z[51:350]), 0.05 * T_S, atol=1e-12)
