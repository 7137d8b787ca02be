"""One reference of the arm for the controllers' tests, from MuJoCo alone."""

from __future__ import annotations

import mujoco
import numpy as np

from fmus.plant import model as plant_model


class ReferenceArm:
    """The MJCF arm computed by MuJoCo itself, independent of controllers/robot_model.py: the
    tool tip's kinematics and Jacobians, eq. (1)'s nominal terms in numpy (mj_jac, mj_jacDot,
    mj_rne), and the rigid arm stepped in air.

    ``errors``: percent errors as RobotModel's perturbation (applied to a copy of the MjModel);
    ``frictionless``: no joint friction loss (the rigid arm of the closed-loop tests).
    """

    def __init__(self, errors: dict | None = None, frictionless: bool = False):
        e = {k: 0.0 for k in ("mass", "com", "inertia", "hydro", "buoyancy")}
        e.update(errors or {})
        self.m = plant_model.load_model()
        self.m.body_mass[:] *= 1 + e["mass"] / 100
        self.m.body_ipos[:] *= 1 + e["com"] / 100
        self.m.body_inertia[:] *= 1 + e["inertia"] / 100
        self.kh, self.kb = 1 + e["hydro"] / 100, 1 + e["buoyancy"] / 100
        if frictionless:
            self.m.dof_frictionloss[:] = 0.0
        self.d = mujoco.MjData(self.m)
        self.site = self.m.site(plant_model.TOOL_SITE).id
        self.body = self.m.site_bodyid[self.site]
        self.q_min, self.q_max = self.m.jnt_range[:, 0].copy(), self.m.jnt_range[:, 1].copy()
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

    # ---- the tool tip's kinematics
    def kin(self, q, qd=None):
        """Tool-tip position and rotation in {B}, its Jacobian, and (with qd) dJ/dt."""
        d = self.d
        d.qpos[:] = q
        d.qvel[:] = 0 if qd is None else qd
        mujoco.mj_kinematics(self.m, d)
        mujoco.mj_comPos(self.m, d)
        jp, jr = np.zeros((3, 6)), np.zeros((3, 6))
        mujoco.mj_jacSite(self.m, d, jp, jr, self.site)
        p, r = d.site_xpos[self.site].copy(), d.site_xmat[self.site].reshape(3, 3).copy()
        jdot = None
        if qd is not None:
            mujoco.mj_comVel(self.m, d)
            dp, dr = np.zeros((3, 6)), np.zeros((3, 6))
            mujoco.mj_jacDot(self.m, d, dp, dr, p, self.body)
            jdot = np.vstack([dp, dr])
        return p, r, np.vstack([jp, jr]), jdot

    # ---- the rigid arm in air, stepped
    def start(self, q0, tau_dist) -> None:
        """At rest at q0, with a constant injected joint torque tau_dist (N.m) from now on."""
        self.d.qpos[:] = q0
        mujoco.mj_forward(self.m, self.d)
        self.tau_dist = np.asarray(tau_dist, float)
        self.substeps = int(round(1e-3 / self.m.opt.timestep))

    def step(self, tau):
        """One 1 ms sample with the joint torque command tau."""
        self.d.ctrl[:] = tau
        self.d.qfrc_applied[:] = self.tau_dist
        for _ in range(self.substeps):
            mujoco.mj_step(self.m, self.d)
