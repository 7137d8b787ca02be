"""The CasADi arm model (controllers/robot_model.py) against MuJoCo and an independent numpy model.

Rigid part: M (armature included, as mj_fullM), C qd + weight (mj_rne's qfrc_bias; MuJoCo keeps
joint damping in qfrc_passive, so it is excluded there and checked separately), the tool-tip
Jacobian (mj_jacSite), FK. Hydrodynamic part (buoyancy, drag, added mass incl. its Coriolis
terms in Kirchhoff's form) against :class:`NumpyArm`, written from mujoco Jacobians only.
"""

from __future__ import annotations

import casadi as ca
import mujoco
import numpy as np
import pytest

from controllers.robot_model import RobotModel
from fmus.plant import model as plant_model

TOL = 1e-9


class NumpyArm:
    """Eq. (1)'s nominal terms in numpy from MuJoCo kinematics (mj_jac, mj_jacDot, mj_rne).

    ``errors``: percent errors as RobotModel's perturbation (applied to a copy of the MjModel).
    """

    def __init__(self, errors: dict | None = None):
        e = {k: 0.0 for k in ("mass", "com", "inertia", "hydro", "buoyancy")}
        e.update(errors or {})
        self.m = plant_model.load_model()
        self.m.body_mass[:] *= 1 + e["mass"] / 100
        self.m.body_ipos[:] *= 1 + e["com"] / 100
        self.m.body_inertia[:] *= 1 + e["inertia"] / 100
        self.kh, self.kb = 1 + e["hydro"] / 100, 1 + e["buoyancy"] / 100
        self.d = mujoco.MjData(self.m)
        self.hydro = plant_model.hydro_params(self.m)
        self.rho, self.g0 = plant_model.RHO_WATER, -self.m.opt.gravity[2]
        self.nv = self.m.nv

    def set(self, q, qd):
        self.d.qpos[:], self.d.qvel[:] = q, qd
        mujoco.mj_forward(self.m, self.d)
        self.qd = np.asarray(qd, float)

    def _jac(self, point, body, dot=False):
        jp, jr = np.zeros((3, self.nv)), np.zeros((3, self.nv))
        (mujoco.mj_jacDot if dot else mujoco.mj_jac)(self.m, self.d, jp, jr, point, body)
        return jp, jr

    def site_jac(self, site):
        sid = self.m.site(site).id
        jp, jr = np.zeros((3, self.nv)), np.zeros((3, self.nv))
        mujoco.mj_jacSite(self.m, self.d, jp, jr, sid)
        return np.vstack([jp, jr])

    def mass_rigid(self):
        out = np.zeros((self.nv, self.nv))
        mujoco.mj_fullM(self.m, self.d, out)
        return out

    def bias_rigid(self):
        """C qd + weight (qfrc_bias)."""
        out = np.zeros(self.nv)
        mujoco.mj_rne(self.m, self.d, 0, out)
        return out

    def weight(self):
        q, qd = self.d.qpos.copy(), self.qd.copy()
        self.set(q, np.zeros(self.nv))
        g = self.bias_rigid()
        self.set(q, qd)
        return g

    def _hydro_bodies(self):
        for name, h in self.hydro.items():
            b = self.m.body(name).id
            r = self.d.xmat[b].reshape(3, 3)
            cob = self.d.xpos[b] + r @ h.r_b
            yield h, b, r, cob

    def buoyancy(self):
        """Generalised force of buoyancy (on the right-hand side), N.m."""
        out = np.zeros(self.nv)
        for h, b, r, cob in self._hydro_bodies():
            jp, _ = self._jac(cob, b)
            out += jp.T @ np.array([0, 0, self.rho * h.volume * self.kb * self.g0])
        return out

    def restoring(self):
        return self.weight() - self.buoyancy()

    def drag(self):
        """D(q, qd) qd (left-hand side), N.m."""
        out = np.zeros(self.nv)
        for h, b, r, cob in self._hydro_bodies():
            jp, jr = self._jac(cob, b)
            v_body, w_body = r.T @ (jp @ self.qd), r.T @ (jr @ self.qd)
            f_body = -(0.5 * self.rho * h.cd * h.area * np.abs(v_body) * v_body
                       + h.b_lin * v_body) * self.kh
            t_body = -(h.c_ang * np.abs(w_body) * w_body) * self.kh
            out -= jp.T @ (r @ f_body) + jr.T @ (r @ t_body)
        return out

    def _inertias(self, added: bool):
        """(point, body, R, 3x3 linear inertia in body axes, 3x3 angular) per inertia."""
        for b in range(1, self.m.nbody):
            if self.m.body_weldid[b] == 0 or self.m.body_mass[b] == 0:
                continue
            ri = self.d.ximat[b].reshape(3, 3)
            yield (self.d.xipos[b], b, ri, self.m.body_mass[b] * np.eye(3),
                   np.diag(self.m.body_inertia[b]))
        if added:
            for h, b, r, cob in self._hydro_bodies():
                yield cob, b, r, np.diag(h.m_added) * self.kh, np.diag(h.i_added) * self.kh

    def mass(self, added=True):
        out = np.diag(self.m.dof_armature).astype(float)
        for pt, b, r, lin, ang in self._inertias(added):
            jp, jr = self._jac(pt, b)
            out += jp.T @ r @ lin @ r.T @ jp + jr.T @ r @ ang @ r.T @ jr
        return out

    def mdot_qd(self, added=True):
        """d/dt(M) qd from J, dJ/dt and dR/dt = [w] R of every inertia."""
        out = np.zeros(self.nv)
        qd = self.qd
        for pt, b, r, lin, ang in self._inertias(added):
            jp, jr = self._jac(pt, b)
            jpd, jrd = self._jac(pt, b, dot=True)
            w = jr @ qd
            wx = np.array([[0, -w[2], w[1]], [w[2], 0, -w[0]], [-w[1], w[0], 0]])
            ml, ma = r @ lin @ r.T, r @ ang @ r.T
            mld, mad = wx @ ml - ml @ wx, wx @ ma - ma @ wx
            out += (jpd.T @ ml @ jp + jp.T @ mld @ jp + jp.T @ ml @ jpd) @ qd
            out += (jrd.T @ ma @ jr + jr.T @ mad @ jr + jr.T @ ma @ jrd) @ qd
        return out

    def coriolis_added(self):
        """C_A qd of the added mass, Kirchhoff's equations in body axes at the CoB:
        f = Ma (dv_b/dt) + w_b x Ma v_b,  t = Ia dw_b/dt + w_b x Ia w_b + v_b x Ma v_b,
        at qdd = 0 (dv_b/dt = R^T a_cob - w_b x v_b, dw_b/dt = R^T alpha)."""
        out = np.zeros(self.nv)
        for h, b, r, cob in self._hydro_bodies():
            ma, ia = np.diag(h.m_added) * self.kh, np.diag(h.i_added) * self.kh
            jp, jr = self._jac(cob, b)
            jpd, jrd = self._jac(cob, b, dot=True)
            v_b, w_b = r.T @ (jp @ self.qd), r.T @ (jr @ self.qd)
            vdot_b = r.T @ (jpd @ self.qd) - np.cross(w_b, v_b)
            wdot_b = r.T @ (jrd @ self.qd)
            f = ma @ vdot_b + np.cross(w_b, ma @ v_b)
            t = ia @ wdot_b + np.cross(w_b, ia @ w_b) + np.cross(v_b, ma @ v_b)
            out += jp.T @ (r @ f) + jr.T @ (r @ t)
        return out

    def coriolis(self, added=True):
        c = self.bias_rigid() - self.weight()
        return c + self.coriolis_added() if added else c

    def joint_damping(self):
        return self.m.dof_damping * self.qd


def random_state(rng, model):
    lo, hi = np.maximum(model.q_min, -3), np.minimum(model.q_max, 3)
    return rng.uniform(lo, hi), rng.uniform(-1.5, 1.5, model.n)


@pytest.fixture(scope="module")
def functions():
    rm = RobotModel.from_mjcf()
    q, qd, u = ca.SX.sym("q", 6), ca.SX.sym("qd", 6), ca.SX.sym("u", 6)
    fk = rm.fk(q)
    sp = rm.sensor_pose(q)
    f = ca.Function("f", [q, qd], [rm.mass_matrix(q), rm.coriolis(q, qd) + rm.gravity(q),
                                   rm.jacobian(q), fk[0], fk[1], sp[0], sp[1],
                                   rm.gravity(q), rm.restoring(q), rm.hydro_drag(q, qd),
                                   rm.joint_damping(qd), rm.mdot_qd(q, qd)])
    rm_a = RobotModel.from_mjcf(added_mass=True)
    ne = rm_a.newton_euler(q, qd, u)
    g = ca.Function("g", [q, qd, u], [rm_a.mass_matrix(q), ne["tau"], ne["P"],
                                      ne["mdot_minus_c"]])
    return rm, f, g


def test_rigid_terms_equal_mujoco(functions):
    rm, f, _ = functions
    arm = NumpyArm()
    rng = np.random.default_rng(1)
    site = {s: arm.m.site(s).id for s in ("tool_tip", "ft_site")}
    for _ in range(20):
        q, qd = random_state(rng, rm)
        arm.set(q, qd)
        out = [np.array(v) for v in f(q, qd)]
        mass, bias, jac, p_tip, r_tip, p_s, r_s = out[:7]
        np.testing.assert_allclose(mass, arm.mass_rigid(), atol=TOL, rtol=0)
        np.testing.assert_allclose(bias.ravel(), arm.bias_rigid(), atol=TOL, rtol=0)
        np.testing.assert_allclose(jac, arm.site_jac("tool_tip"), atol=TOL, rtol=0)
        np.testing.assert_allclose(p_tip.ravel(), arm.d.site_xpos[site["tool_tip"]], atol=TOL)
        np.testing.assert_allclose(r_tip.ravel(), arm.d.site_xmat[site["tool_tip"]], atol=TOL)
        np.testing.assert_allclose(p_s.ravel(), arm.d.site_xpos[site["ft_site"]], atol=TOL)
        np.testing.assert_allclose(r_s.ravel(), arm.d.site_xmat[site["ft_site"]], atol=TOL)


def test_model_reads_the_mjcf_limits():
    rm = RobotModel.from_mjcf()
    m = plant_model.load_model()
    assert rm.n == 6
    np.testing.assert_array_equal(rm.q_min, m.jnt_range[:6, 0])
    np.testing.assert_array_equal(rm.q_max, m.jnt_range[:6, 1])
    np.testing.assert_array_equal(rm.tau_max, np.abs(m.actuator_ctrlrange[:, 1]))
    np.testing.assert_array_equal(rm.armature, m.dof_armature)


def test_hydrodynamic_terms_equal_numpy(functions):
    rm, f, g = functions
    arm = NumpyArm()
    rng = np.random.default_rng(2)
    for _ in range(10):
        q, qd = random_state(rng, rm)
        u = rng.normal(size=6)
        arm.set(q, qd)
        out = [np.array(v).squeeze() for v in f(q, qd)]
        weight, restoring, drag, damping, mdot = out[7:]
        np.testing.assert_allclose(weight, arm.weight(), atol=TOL, rtol=0)
        np.testing.assert_allclose(restoring, arm.restoring(), atol=TOL, rtol=0)
        assert np.abs(arm.buoyancy()).max() > 0.1  # buoyancy really is in there
        np.testing.assert_allclose(drag, arm.drag(), atol=TOL, rtol=0)
        np.testing.assert_allclose(damping, arm.joint_damping(), atol=TOL, rtol=0)
        np.testing.assert_allclose(mdot, arm.mdot_qd(added=False), atol=TOL, rtol=0)
        mass, tau, p, mdot_minus_c = [np.array(v).squeeze() for v in g(q, qd, u)]
        m_np = arm.mass(added=True)
        np.testing.assert_allclose(mass, m_np, atol=TOL, rtol=0)
        np.testing.assert_allclose(tau, m_np @ u + arm.coriolis(added=True), atol=TOL, rtol=0)
        np.testing.assert_allclose(p, m_np @ qd, atol=TOL, rtol=0)
        np.testing.assert_allclose(mdot_minus_c, arm.mdot_qd() - arm.coriolis(), atol=TOL,
                                   rtol=0)


def test_symbolic_perturbation_equals_a_perturbed_mjcf():
    keys = ("mass", "com", "inertia", "hydro", "buoyancy")
    syms = {k: ca.SX.sym(k) for k in keys}
    rm = RobotModel.from_mjcf(perturbation=syms, added_mass=True)
    q, qd, u = ca.SX.sym("q", 6), ca.SX.sym("qd", 6), ca.SX.sym("u", 6)
    ne = rm.newton_euler(q, qd, u)
    f = ca.Function("f", [q, qd, u, ca.vertcat(*syms.values())],
                    [ne["tau"], rm.restoring(q), rm.hydro_drag(q, qd)])
    errors = dict(zip(keys, [12.0, -8.0, 25.0, -30.0, 15.0]))
    arm = NumpyArm(errors)
    rng = np.random.default_rng(3)
    q0, qd0 = random_state(rng, rm)
    u0 = rng.normal(size=6)
    arm.set(q0, qd0)
    tau, g, d = [np.array(v).ravel() for v in f(q0, qd0, u0, list(errors.values()))]
    np.testing.assert_allclose(tau, arm.mass() @ u0 + arm.coriolis(), atol=TOL, rtol=0)
    np.testing.assert_allclose(g, arm.restoring(), atol=TOL, rtol=0)
    np.testing.assert_allclose(d, arm.drag(), atol=TOL, rtol=0)
    # and the nominal model differs from the perturbed one
    tau_nom = np.array(f(q0, qd0, u0, [0.0] * 5)[0]).ravel()
    assert np.abs(tau_nom - tau).max() > 1e-3


def test_wrench_torque_is_sensor_jacobian_transpose():
    rm = RobotModel.from_mjcf()
    arm = NumpyArm()
    q, w = ca.SX.sym("q", 6), ca.SX.sym("w", 6)
    f = ca.Function("f", [q, w], [rm.wrench_torque(q, w)])
    rng = np.random.default_rng(4)
    q0, _ = random_state(rng, rm)
    w0 = rng.normal(size=6) * 10
    arm.set(q0, np.zeros(6))
    np.testing.assert_allclose(np.array(f(q0, w0)).ravel(), arm.site_jac("ft_site").T @ w0,
                               atol=TOL, rtol=0)
