"""build/fmus/ik.fmu: CLIK-DLS against a numpy + MuJoCo implementation, convergence, limits."""

from __future__ import annotations

import numpy as np
import pytest
from fmpy import read_model_description

from fmus.plant import model as pm
from fmu_driver import FmuDriver
from reference_arm import ReferenceArm

T_S = 1e-3
OUT = {"q_c": 6, "qd_c": 6, "qdd_c": 6, "e_pose": 6, "manipulability": 1, "joint_locked": 6}
P0 = dict(K_ik=np.full(6, 100.0), e_max=[0.05, 0.2], w0=0.01, mu_max=0.1, mu_min=1e-3,
          qd_max=2.0, q_margin=0.02)


def dls(j, rhs, mu2):
    return np.linalg.solve(j.T @ j + mu2 * np.eye(6), j.T @ rhs)


class IkRef:
    def __init__(self, arm, q0, **params):
        self.arm, self.p = arm, {**P0, **params}
        self.q, self.started = np.asarray(q0, float), False

    def step(self, p_c, R_c, v_c, a_c):
        P, arm = self.p, self.arm
        qb = self.q
        p, r, j, _ = arm.kin(qb)
        rc = np.asarray(R_c).reshape(3, 3)
        err = np.r_[p_c - p, 0.5 * sum(np.cross(r[:, i], rc[:, i]) for i in range(3))]
        ep, eo = err[:3], err[3:]
        ep = ep * min(1.0, P["e_max"][0] / max(np.linalg.norm(ep), 1e-12))
        eo = eo * min(1.0, P["e_max"][1] / max(np.linalg.norm(eo), 1e-12))
        xd = v_c + P["K_ik"] * np.r_[ep, eo]
        w = abs(np.linalg.det(j))
        mu2 = P["mu_min"] ** 2 + (P["mu_max"] ** 2 * (1 - (w / P["w0"]) ** 2) if w < P["w0"] else 0)
        qd1 = dls(j, xd, mu2)
        lo, hi = arm.q_min + P["q_margin"], arm.q_max - P["q_margin"]
        pred = qb + T_S * min(1.0, P["qd_max"] / max(np.abs(qd1).max(), 1e-12)) * qd1
        locked = ((pred > hi) & (qd1 > 0)) | ((pred < lo) & (qd1 < 0))
        free = (~locked).astype(float)
        jm = j * free
        qd2 = free * dls(jm, xd, mu2)
        scale = min(1.0, P["qd_max"] / max(np.abs(qd2).max(), 1e-12))
        q_next = np.clip(qb + T_S * scale * qd2, lo, hi)
        qd = (q_next - qb) / T_S
        jdot = arm.kin(qb, qd)[3]
        qdd = scale * free * dls(jm, a_c + P["K_ik"] * (v_c - j @ qd) - jdot @ qd, mu2)
        self.q = q_next
        return {"q_c": q_next, "qd_c": qd, "qdd_c": qdd, "e_pose": err,
                "manipulability": np.array([w]), "joint_locked": locked.astype(float)}


def rot_exp(w):
    th = np.linalg.norm(w)
    k = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
    return np.eye(3) + np.sin(th) / th * k + (1 - np.cos(th)) / th**2 * k @ k


@pytest.fixture(scope="module")
def fmu(built_fmus):
    return built_fmus["ik"]


@pytest.fixture(scope="module")
def arm():
    return ReferenceArm()


def test_declares_feedthrough(fmu):
    md = read_model_description(str(fmu))
    deps = {o.variable.name: {d.name for d in (o.dependencies or [])} for o in md.outputs}
    for i in range(1, 7):
        assert {"p_c_B[1]", "R_c_B[5]", f"v_c_B[{i}]", "q[1]"} <= deps[f"q_c[{i}]"]
        assert not any(d.startswith("a_c_B") for d in deps[f"q_c[{i}]"])
        assert {f"a_c_B[{k}]" for k in range(1, 7)} <= deps[f"qdd_c[{i}]"]


def test_default_q0_is_the_plant_home(fmu):
    md = read_model_description(str(fmu))
    q0 = [float(v.start) for v in md.modelVariables if v.name.startswith("q0[")]
    assert np.allclose(q0, pm.home_q0())


def test_matches_numpy_mujoco_reference(fmu, arm):
    rng = np.random.default_rng(7)
    q0 = rng.uniform(arm.q_min * 0.7, arm.q_max * 0.7)
    params = {"q0": q0, "K_ik": rng.uniform(20, 150, 6), "w0": 0.03, "qd_max": 1.5}
    ref = IkRef(arm, q0, **{k: v for k, v in params.items() if k != "q0"})
    sl = FmuDriver(fmu, params)
    p_goal, r_goal, _, _ = arm.kin(rng.uniform(arm.q_min * 0.8, arm.q_max * 0.8))
    worst, n_locked, n_scaled = 0.0, 0, 0
    for k in range(300):
        p_c = p_goal + rng.normal(size=3) * 0.01
        r_c = rot_exp(rng.normal(size=3) * 0.05) @ r_goal
        u = {"p_c_B": p_c, "R_c_B": r_c.ravel(), "v_c_B": rng.normal(size=6) * 0.1,
             "a_c_B": rng.normal(size=6)}
        for name, val in u.items():
            sl.set(name, val)
        sl.set("q", rng.normal(size=6))          # ignored (init_from_q = 0)
        want = ref.step(*u.values())
        for name in OUT:
            got = sl.get(name)
            scale = max(1.0, np.abs(want[name]).max())
            worst = max(worst, np.abs(got - want[name]).max() / scale)
        n_locked += int(want["joint_locked"].any())
        n_scaled += int(np.abs(want["qd_c"]).max() > 1.5 - 1e-9)
        sl.step()
    sl.close()
    assert worst < 1e-9, worst
    assert n_scaled > 0     # the speed limit was exercised


def test_joint_limit_lock_matches_reference(fmu, arm):
    """Start next to a limit and pull outward: the clamping loop locks the joint."""
    q0 = pm.home_q0().copy()
    q0[5] = arm.q_max[5] - 0.021
    ref = IkRef(arm, q0)
    sl = FmuDriver(fmu, {"q0": q0})
    p, r, _, _ = arm.kin(q0)
    r_c = rot_exp(np.array([0, 0, -0.3])) @ r         # needs j6 beyond its upper limit
    worst, locked = 0.0, 0
    for k in range(200):
        for name, val in (("p_c_B", p), ("R_c_B", r_c.ravel())):
            sl.set(name, val)
        want = ref.step(p, r_c.ravel(), np.zeros(6), np.zeros(6))
        got = {n: sl.get(n) for n in OUT}
        worst = max(worst, *(np.abs(got[n] - want[n]).max() / max(1.0, np.abs(want[n]).max())
                             for n in ("q_c", "qd_c", "qdd_c")))
        locked += int(got["joint_locked"][5])
        assert np.all(got["q_c"] <= arm.q_max - 0.02 + 1e-12)
        sl.step()
    sl.close()
    assert worst < 1e-9 and locked > 100


def test_converges_to_reachable_pose(fmu, arm):
    q_home = pm.home_q0()
    q_goal = q_home + np.array([0.3, -0.2, 0.25, 0.4, -0.3, 0.5])
    p_goal, r_goal, _, _ = arm.kin(q_goal)
    sl = FmuDriver(fmu)
    sl.set("p_c_B", p_goal)
    sl.set("R_c_B", r_goal.ravel())
    for _ in range(1500):
        sl.step()
    q = sl.get("q_c")
    qd = sl.get("qd_c")
    sl.close()
    p, r, _, _ = arm.kin(q)
    assert np.linalg.norm(p - p_goal) < 1e-6
    assert np.linalg.norm(r - r_goal) < 1e-6
    assert np.abs(qd).max() < 1e-4


@pytest.mark.parametrize("case", ["unreachable", "wrist_singular", "stretched"])
def test_stays_finite_and_within_limits(fmu, arm, case):
    q_home = pm.home_q0()
    p_home, r_home, _, _ = arm.kin(q_home)
    if case == "unreachable":
        targets = [np.array([2.5, 0.5, 0.3])] * 3000             # 2.5 m away, reach ~1.2 m
    elif case == "wrist_singular":                                # j5 through 0: j4, j6 aligned
        qs = [q_home + (np.array([0, 0, 0, 0, -q_home[4], 0]) * min(1.0, k / 1500) +
                        np.array([0, 0, 0, 0, 0.05, 0]) * max(0.0, (k - 1500) / 1500))
              for k in range(3000)]
        targets = [arm.kin(q)[:2] for q in qs]
    else:                                                          # straight up: elbow singular
        targets = [(np.array([0.05 * (1 - k / 3000), 0.0, 1.2 + 0.15 * k / 3000]), np.eye(3))
                   for k in range(3000)]
    sl = FmuDriver(fmu)
    qs, ws, qds = [], [], []
    for tgt in targets:
        p_t, r_t = (tgt, r_home) if case == "unreachable" else tgt
        sl.set("p_c_B", p_t)
        sl.set("R_c_B", np.asarray(r_t).ravel())
        sl.step()
        qs.append(sl.get("q_c"))
        ws.append(sl.get("manipulability"))
        qd = sl.get("qd_c")
        qds.append(qd)
        assert np.all(np.isfinite(qd)) and np.abs(qd).max() <= 2.0 + 1e-9
        assert np.all(np.isfinite(sl.get("qdd_c")))
    sl.close()
    qs = np.array(qs)
    assert np.all(qs >= arm.q_min + 0.02 - 1e-12) and np.all(qs <= arm.q_max - 0.02 + 1e-12)
    assert min(ws) < 0.01                                     # the singular region was visited
    assert np.abs(np.array(qds[-500:])).max() < 0.05           # settles, no chattering
    if case == "unreachable":                                 # it reaches out towards the target
        gap = np.linalg.norm(arm.kin(qs[-1])[0] - targets[0])
        assert gap < np.linalg.norm(p_home - targets[0]) - 0.1


@pytest.mark.slow
def test_chain_task_admittance_ik_free_space(built_fmus, arm):
    """task -> admittance (no contact) -> IK: the joint reference puts the tool on X_d(t)."""
    task = FmuDriver(built_fmus["task"], {"inspection": "path", "F_d": 0.0})  # no force wanted
    adm = FmuDriver(built_fmus["admittance"], {"law": "variable"})
    ik = FmuDriver(built_fmus["ik"])
    worst_p, worst_r = 0.0, 0.0
    for k in range(12000):
        for name in ("p_d_B", "R_d_B", "v_d_B", "a_d_B", "F_d_B"):
            adm.set(name, task.get(name))
        for name in ("p_c_B", "R_c_B", "v_c_B", "a_c_B"):
            ik.set(name, adm.get(name))
        if k % 50 == 0:
            p, r, _, _ = arm.kin(ik.get("q_c"))
            worst_p = max(worst_p, np.linalg.norm(p - task.get("p_d_B")))
            worst_r = max(worst_r, np.abs(r.ravel() - task.get("R_d_B")).max())
        for s in (task, adm, ik):
            s.step()
    for s in (task, adm, ik):
        s.close()
    # with F = F_d = 0 the admittance passes X_d through; the IK lags by ~ v/K_ik
    assert worst_p < 2e-4 and worst_r < 1e-4
