"""The arm's kinematics and nominal dynamics (eq. 1) as CasADi SX expressions, read from the MJCF.

The MJCF of the plant (``fmus/plant/manipulator.xml``) is the single source of truth: body frames,
joint axes and anchors, masses, centres of mass, inertias, armature and joint damping are read
through mujoco's Python API at build time and become numeric constants (or, for the perturbable
ones, constants times ``1 + error/100`` where the error may be an SX symbol) of the expressions.

Frames and conventions
- {B} = MuJoCo's world frame: z up, gravity (0, 0, -g0). All vectors below are in {B} unless a name
  says otherwise. Rotations R_X_B map coordinates in {X} to {B} (columns = axes of {X} in {B}).
- Joint angles are MuJoCo's hinge angles (q = 0 at ``qpos0``), rad; joint torques in N.m.
- Eq. (1) with our sign for the contact wrench (see docs/controllers_inner.md):
      M(q) qdd + C(q,qd) qd + D(q,qd) qd + G(q) = tau + tau_dist + J_S(q)^T F_ext_B
  where F_ext_B is the environment's wrench on the tool (force; torque about the sensor origin).

Dynamics are computed by a recursive Newton-Euler pass with spatial vectors written in {B} at the
world origin (angular part first), so that M u + C qd costs one pass and no mass matrix is formed
inside the controllers.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca
import numpy as np

from .linalg import skew_np

PERTURBATION_KEYS = ("mass", "com", "inertia", "hydro", "buoyancy")


def _quat_to_mat(qw_xyz) -> np.ndarray:
    w, x, y, z = (float(v) for v in qw_xyz)
    n = np.sqrt(w * w + x * x + y * y + z * z)
    w, x, y, z = w / n, x / n, y / n, z / n
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def _axis_rotation(axis: np.ndarray, angle) -> ca.SX:
    """Rodrigues' formula for a numeric unit axis (zeros of the axis fold away in SX)."""
    k = ca.SX(skew_np(axis))
    return ca.SX.eye(3) + ca.sin(angle) * k + (1 - ca.cos(angle)) * ca.mtimes(k, k)


def _scale(pert: dict, key: str):
    """1 + error/100 for a perturbation key (a float or an SX symbol), 1 if absent."""
    e = pert.get(key, 0.0)
    if isinstance(e, (int, float)) and e == 0.0:
        return 1.0
    return 1.0 + e / 100.0


@dataclass
class Body:
    """One MuJoCo body, constants in its own frame."""

    name: str
    parent: int                      # index in RobotModel.bodies, -1 = world {B}
    pos: np.ndarray                  # body origin in the parent frame, m
    rot: np.ndarray                  # parent-to-body rotation (3x3)
    dof: int | None                  # hinge joint's dof index, None for a welded body
    jnt_pos: np.ndarray = field(default_factory=lambda: np.zeros(3))  # joint anchor, body frame
    jnt_axis: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, 1.0]))
    qpos0: float = 0.0
    mass: float = 0.0                # kg
    com: np.ndarray = field(default_factory=lambda: np.zeros(3))      # body frame, m
    inertia: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))  # about CoM, body axes
    hydro: object | None = None      # HydroParams of the plant (fmus/plant/model.py) or None


class RobotModel:
    """Nominal model of the arm from the MJCF. All methods return SX of the SX you pass."""

    def __init__(self, bodies: list[Body], n: int, q_min, q_max, tau_max, armature, damping,
                 sites: dict, g0: float, rho: float, perturbation: dict | None = None,
                 added_mass: bool = False):
        self.bodies = bodies
        self.n = n
        self.q_min, self.q_max = np.asarray(q_min, float), np.asarray(q_max, float)
        self.tau_max = np.asarray(tau_max, float)
        self.armature = np.asarray(armature, float)
        self.damping = np.asarray(damping, float)
        self.sites = sites          # name -> (body index, pos in body frame, rot body->site)
        self.g0, self.rho = g0, rho
        self.perturbation = dict(perturbation or {})
        bad = set(self.perturbation) - set(PERTURBATION_KEYS)
        if bad:
            raise ValueError(f"unknown perturbation keys {sorted(bad)}; use {PERTURBATION_KEYS}")
        self.added_mass = added_mass  # include M_A (hydrodynamic added mass) in M and P

    # ---------------------------------------------------------------- construction
    @classmethod
    def from_mjcf(cls, path: str | Path | None = None, perturbation: dict | None = None,
                  hydro: bool = True, added_mass: bool = False) -> "RobotModel":
        """Read the plant's MJCF (default: fmus.plant.model.MJCF_PATH).

        ``perturbation``: errors in percent of the nominal values, each a float or an SX symbol:
        ``mass`` (every body mass), ``com`` (every CoM offset from its body origin), ``inertia``
        (rotational inertia about the CoM), ``hydro`` (drag and added-mass coefficients), ``buoyancy``
        (displaced volumes). ``hydro=False`` ignores the hydrodynamic data (air); ``added_mass``
        adds the bodies' constant added mass to M (then M no longer equals MuJoCo's mj_fullM).
        """
        import mujoco

        hydro_params = None
        if path is None:
            from .plant_data import plant_model as read_plant_model
            plant_model = read_plant_model()
            path = plant_model.MJCF_PATH
        m = mujoco.MjModel.from_xml_path(str(path))
        if hydro:
            try:
                from .plant_data import plant_model as read_plant_model
                plant_model = read_plant_model()
                hydro_params = plant_model.hydro_params(m)
            except ImportError:
                hydro_params = None
        model = cls._from_model(m, perturbation, hydro_params)
        model.added_mass = added_mass
        return model

    @classmethod
    def _from_model(cls, m, perturbation, hydro_params) -> "RobotModel":
        import mujoco

        bodies: list[Body] = []
        index = {}  # MuJoCo body id -> index in bodies
        for b in range(1, m.nbody):
            if int(m.body_weldid[b]) == 0:
                continue  # welded to the world (e.g. the pipe): not part of the arm
            par_id = int(m.body_parentid[b])
            parent = index[par_id] if par_id in index else -1
            if par_id != 0 and par_id not in index:
                raise ValueError("a moving body hangs from a static body; unsupported")
            index[b] = len(bodies)
            nj = int(m.body_jntnum[b])
            name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, b)
            if nj > 1:
                raise ValueError(f"body {name}: {nj} joints; one hinge per body is supported")
            rot_i = _quat_to_mat(m.body_iquat[b])
            inertia = rot_i @ np.diag(m.body_inertia[b]) @ rot_i.T
            body = Body(name, parent, np.array(m.body_pos[b], float), _quat_to_mat(m.body_quat[b]),
                        None, mass=float(m.body_mass[b]), com=np.array(m.body_ipos[b], float),
                        inertia=inertia)
            if nj == 1:
                j = int(m.body_jntadr[b])
                if m.jnt_type[j] != mujoco.mjtJoint.mjJNT_HINGE:
                    raise ValueError(f"body {name}: only hinge joints are supported")
                body.dof = int(m.jnt_dofadr[j])
                body.jnt_pos = np.array(m.jnt_pos[j], float)
                body.jnt_axis = np.array(m.jnt_axis[j], float)
                body.qpos0 = float(m.qpos0[m.jnt_qposadr[j]])
            if hydro_params is not None:
                body.hydro = hydro_params.get(name)
            bodies.append(body)
        n = m.nv
        q_min = np.full(n, -np.inf)
        q_max = np.full(n, np.inf)
        for j in range(m.njnt):
            if m.jnt_limited[j]:
                q_min[m.jnt_dofadr[j]], q_max[m.jnt_dofadr[j]] = m.jnt_range[j]
        tau_max = np.full(n, np.inf)
        for a in range(m.nu):
            dof = int(m.jnt_dofadr[m.actuator_trnid[a, 0]])
            gear = abs(float(m.actuator_gear[a, 0]))
            lim = np.inf
            if m.actuator_ctrllimited[a]:
                lim = gear * float(np.max(np.abs(m.actuator_ctrlrange[a])))
            if m.actuator_forcelimited[a]:
                lim = min(lim, float(np.max(np.abs(m.actuator_forcerange[a]))))
            tau_max[dof] = lim
        sites = {}
        for s in range(m.nsite):
            name = mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_SITE, s)
            if int(m.site_bodyid[s]) not in index:
                continue
            sites[name] = (index[int(m.site_bodyid[s])], np.array(m.site_pos[s], float),
                           _quat_to_mat(m.site_quat[s]))
        g0 = float(-m.opt.gravity[2])
        if abs(m.opt.gravity[0]) + abs(m.opt.gravity[1]) > 0 or g0 <= 0:
            raise ValueError("the model's gravity must point along -z of the world frame")
        rho = _water_density() if hydro_params else 0.0
        return cls(bodies, n, q_min, q_max, tau_max, m.dof_armature.copy(), m.dof_damping.copy(),
                   sites, g0, rho, perturbation)

    # ---------------------------------------------------------------- kinematics
    def body_poses(self, q) -> list[tuple[ca.SX, ca.SX]]:
        """(p, R) in {B} of every body frame."""
        q = ca.SX(q)
        poses = []
        for b in self.bodies:
            if b.parent < 0:
                p_par, r_par = ca.SX.zeros(3), ca.SX.eye(3)
            else:
                p_par, r_par = poses[b.parent]
            r0 = ca.mtimes(r_par, ca.SX(b.rot))
            p0 = p_par + ca.mtimes(r_par, ca.SX(b.pos))
            if b.dof is None:
                poses.append((p0, r0))
                continue
            r = ca.mtimes(r0, _axis_rotation(b.jnt_axis, q[b.dof] - b.qpos0))
            # the joint rotates about its anchor, which stays put
            p = p0 + ca.mtimes(r0 - r, ca.SX(b.jnt_pos))
            poses.append((p, r))
        return poses

    def site_pose(self, q, site: str, poses=None):
        body, pos, rot = self.sites[site]
        p, r = (poses or self.body_poses(q))[body]
        return p + ca.mtimes(r, ca.SX(pos)), ca.mtimes(r, ca.SX(rot))

    def fk(self, q):
        """Tool-tip position p_tip_B (m) and rotation R_tip_B (columns: axes of {T} in {B})."""
        return self.site_pose(q, "tool_tip")

    def sensor_pose(self, q):
        """Sensor-frame origin p_S_B (m) and rotation R_S_B."""
        return self.site_pose(q, "ft_site")

    def _joint_frames(self, poses):
        """World axis z_j and anchor a_j of every dof, indexed by dof."""
        axes, anchors = [None] * self.n, [None] * self.n
        for i, b in enumerate(self.bodies):
            if b.dof is None:
                continue
            p, r = poses[i]
            axes[b.dof] = ca.mtimes(r, ca.SX(b.jnt_axis))
            anchors[b.dof] = p + ca.mtimes(r, ca.SX(b.jnt_pos))
        return axes, anchors

    def _ancestor_dofs(self, body: int) -> list[int]:
        dofs = []
        while body >= 0:
            if self.bodies[body].dof is not None:
                dofs.append(self.bodies[body].dof)
            body = self.bodies[body].parent
        return dofs

    def point_jacobian(self, q, body: int, point, poses=None) -> ca.SX:
        """6 x n Jacobian [linear; angular] in {B} of a point (in {B}) fixed to ``body``."""
        poses = poses or self.body_poses(q)
        axes, anchors = self._joint_frames(poses)
        jac = ca.SX.zeros(6, self.n)
        for d in self._ancestor_dofs(body):
            jac[:3, d] = ca.cross(axes[d], point - anchors[d])
            jac[3:, d] = axes[d]
        return jac

    def jacobian(self, q) -> ca.SX:
        """Tool-tip Jacobian, rows [v; w] in {B} (as mj_jacSite at 'tool_tip')."""
        poses = self.body_poses(q)
        p, _ = self.site_pose(q, "tool_tip", poses)
        return self.point_jacobian(q, self.sites["tool_tip"][0], p, poses)

    def sensor_jacobian(self, q) -> ca.SX:
        """Jacobian of the sensor origin: J_S^T maps a wrench with torque about it to joints."""
        poses = self.body_poses(q)
        p, _ = self.site_pose(q, "ft_site", poses)
        return self.point_jacobian(q, self.sites["ft_site"][0], p, poses)

    def wrench_torque(self, q, wrench_B, poses=None) -> ca.SX:
        """Joint torques of a wrench on the tool [f; torque about the sensor origin] in {B}."""
        poses = poses or self.body_poses(q)
        p, _ = self.site_pose(q, "ft_site", poses)
        jac = self.point_jacobian(q, self.sites["ft_site"][0], p, poses)
        return ca.mtimes(jac.T, wrench_B)

    # ---------------------------------------------------------------- inertial data
    def _inertial(self, poses):
        """Per body: (mass, CoM in {B}, inertia about CoM in {B}), perturbed."""
        pert = self.perturbation
        km, kc, ki = _scale(pert, "mass"), _scale(pert, "com"), _scale(pert, "inertia")
        out = []
        for b, (p, r) in zip(self.bodies, poses):
            c = p + ca.mtimes(r, ca.SX(b.com) * kc)
            inertia = ca.mtimes(ca.mtimes(r, ca.SX(b.inertia) * ki), r.T)
            out.append((b.mass * km, c, inertia))
        return out

    def _momentum_maps(self, poses):
        """Per body a function (w, v_O) -> (L_O, p): the body's spatial inertia applied to a
        spatial vector (angular momentum about the {B} origin, linear momentum), rigid body plus,
        if ``added_mass``, the added mass (at the CoB, body axes). None for an inert body."""
        inert = self._inertial(poses)
        kh = _scale(self.perturbation, "hydro")
        maps = []
        for i, b in enumerate(self.bodies):
            m, c, inertia = inert[i]
            h = b.hydro if self.added_mass else None
            rigid = not (isinstance(m, float) and m == 0.0)
            if not rigid and h is None:
                maps.append(None)
                continue
            p_b, r_b = poses[i]
            cob = p_b + ca.mtimes(r_b, ca.SX(h.r_b)) if h is not None else None

            def apply(w, v, m=m, c=c, inertia=inertia, h=h, r=r_b, cob=cob, rigid=rigid):
                ang, lin = ca.SX.zeros(3), ca.SX.zeros(3)
                if rigid:
                    lin = m * (v + ca.cross(w, c))
                    ang = ca.mtimes(inertia, w) + ca.cross(c, lin)
                if h is not None:
                    w_body = ca.mtimes(r.T, w)
                    v_body = ca.mtimes(r.T, v + ca.cross(w, cob))
                    lin_a = ca.mtimes(r, ca.SX(h.m_added) * v_body) * kh
                    ang = ang + ca.mtimes(r, ca.SX(h.i_added) * w_body) * kh + ca.cross(cob, lin_a)
                    lin = lin + lin_a
                return ang, lin
            maps.append(apply)
        return maps

    # ---------------------------------------------------------------- dynamics
    def newton_euler(self, q, qd, qdd, poses=None) -> dict:
        """One recursive Newton-Euler pass (no gravity) -> dict of SX n-vectors:

        ``tau`` = M qdd + C qd, ``P`` = M qd (generalised momentum), ``mdot_minus_c`` =
        (Mdot - C) qd; M includes the armature (and the added mass if ``added_mass``).

        Spatial velocity of a body: (w, v_O), v_O the velocity of the body point at the origin
        of {B}; a hinge's motion subspace is S = (z, a x z) for axis z through anchor a. With
        h_j the spatial momentum of the subtree of joint j, P_j = S_j . h_j and, because
        d/dt(I V) = I A + V x* I V, (Mdot qd)_j = (C qd)_j + (V_j x S_j) . h_j.
        ``qd`` None means zero velocity (then only tau = M qdd).
        """
        q, qdd = ca.SX(q), ca.SX(qdd)
        poses = poses or self.body_poses(q)
        axes, anchors = self._joint_frames(poses)
        maps = self._momentum_maps(poses)
        nb = len(self.bodies)
        moving = qd is not None
        vel, acc, cross_s = [None] * nb, [None] * nb, [None] * self.n
        force, mom = [None] * nb, [None] * nb
        for i, b in enumerate(self.bodies):
            zero = (ca.SX.zeros(3), ca.SX.zeros(3))
            (w, v), (wd, ad) = (zero, zero) if b.parent < 0 else (vel[b.parent], acc[b.parent])
            if b.dof is not None:
                z, s_lin = axes[b.dof], ca.cross(anchors[b.dof], axes[b.dof])
                if moving:
                    w = w + z * qd[b.dof]
                    v = v + s_lin * qd[b.dof]
                    # V x_m S (equal for the parent's and the body's own V)
                    cross_s[b.dof] = (ca.cross(w, z), ca.cross(w, s_lin) + ca.cross(v, z))
                    wd = wd + cross_s[b.dof][0] * qd[b.dof]
                    ad = ad + cross_s[b.dof][1] * qd[b.dof]
                wd = wd + z * qdd[b.dof]
                ad = ad + s_lin * qdd[b.dof]
            vel[i], acc[i] = (w, v), (wd, ad)
            if maps[i] is None:
                continue
            ang, lin = maps[i](wd, ad)
            if moving:
                mom_ang, mom_lin = maps[i](w, v)
                mom[i] = (mom_ang, mom_lin)
                # V x* (I V)
                ang = ang + ca.cross(w, mom_ang) + ca.cross(v, mom_lin)
                lin = lin + ca.cross(w, mom_lin)
            force[i] = (ang, lin)
        tau, p_gen, extra = [ca.SX(0)] * self.n, [ca.SX(0)] * self.n, [ca.SX(0)] * self.n
        for i in reversed(range(nb)):
            b = self.bodies[i]
            if b.dof is not None:
                z, a = axes[b.dof], anchors[b.dof]
                if force[i] is not None:
                    tau[b.dof] = ca.dot(z, force[i][0] - ca.cross(a, force[i][1]))
                if mom[i] is not None:
                    p_gen[b.dof] = ca.dot(z, mom[i][0] - ca.cross(a, mom[i][1]))
                    cw, cv = cross_s[b.dof]
                    extra[b.dof] = ca.dot(cw, mom[i][0]) + ca.dot(cv, mom[i][1])
            par = b.parent
            if par >= 0:
                for lst, val in ((force, force[i]), (mom, mom[i])):
                    if val is not None:
                        lst[par] = val if lst[par] is None else (lst[par][0] + val[0],
                                                                 lst[par][1] + val[1])
        arm = ca.SX(self.armature)
        out = {"tau": ca.vertcat(*tau) + arm * qdd}
        if moving:
            out["P"] = ca.vertcat(*p_gen) + arm * ca.SX(qd)
            out["mdot_minus_c"] = ca.vertcat(*extra)
        return out

    def mass_matrix(self, q) -> ca.SX:
        """M(q) including the rotor armature on the diagonal (as MuJoCo's mj_fullM)."""
        poses = self.body_poses(q)
        return ca.horzcat(*[self.inertia_times(q, ca.SX(np.eye(self.n)[:, j]), poses)
                            for j in range(self.n)])

    def inertia_times(self, q, u, poses=None) -> ca.SX:
        """M(q) u without forming M (one Newton-Euler pass at zero velocity)."""
        return self.newton_euler(q, None, u, poses)["tau"]

    def coriolis(self, q, qd, poses=None) -> ca.SX:
        """C(q, qd) qd, N.m."""
        return self.newton_euler(q, qd, ca.SX.zeros(self.n), poses)["tau"]

    def gravity(self, q, poses=None) -> ca.SX:
        """Generalised force of the rigid weight alone (as qfrc_bias at qd = 0), N.m."""
        return self._potential_force(q, buoyancy=False, poses=poses)

    def restoring(self, q, poses=None) -> ca.SX:
        """G(q) of eq. (1): weight minus buoyancy (at each body's centre of buoyancy), N.m."""
        return self._potential_force(q, buoyancy=True, poses=poses)

    def _potential_force(self, q, buoyancy: bool, poses=None) -> ca.SX:
        """d/dq of sum_i g0 (m_i z_ci - rho V_i z_bi), from the first moments of each subtree."""
        poses = poses or self.body_poses(q)
        axes, anchors = self._joint_frames(poses)
        inert = self._inertial(poses)
        kb = _scale(self.perturbation, "buoyancy")
        nb = len(self.bodies)
        net_mass = [ca.SX(0)] * nb     # sum of (m - rho V) of the subtree, kg
        moment = [ca.SX.zeros(3)] * nb  # sum of (m c - rho V b) of the subtree, kg.m
        for i, b in enumerate(self.bodies):
            m, c, _ = inert[i]
            net_mass[i] = net_mass[i] + m
            moment[i] = moment[i] + m * c
            h = b.hydro
            if buoyancy and h is not None and _volume(h) > 0:
                p, r = poses[i]
                cob = p + ca.mtimes(r, ca.SX(_cob(h)))
                vol = self.rho * _volume(h) * kb
                net_mass[i] = net_mass[i] - vol
                moment[i] = moment[i] - vol * cob
        for i in reversed(range(nb)):
            par = self.bodies[i].parent
            if par >= 0:
                net_mass[par] = net_mass[par] + net_mass[i]
                moment[par] = moment[par] + moment[i]
        tau = [ca.SX(0)] * self.n
        for i, b in enumerate(self.bodies):
            if b.dof is None:
                continue
            z, a = axes[b.dof], anchors[b.dof]
            # e_z . (z x (moment - net_mass a)) g0
            r_eff = moment[i] - net_mass[i] * a
            tau[b.dof] = self.g0 * (z[0] * r_eff[1] - z[1] * r_eff[0])
        return ca.vertcat(*tau)

    def joint_damping(self, qd) -> ca.SX:
        """Viscous joint damping of the MJCF, N.m (MuJoCo puts it in qfrc_passive, not bias)."""
        return ca.SX(self.damping) * ca.SX(qd)

    def body_twists(self, q, qd, poses=None):
        """Per body (w, v_O) in {B}: angular velocity, velocity of the body point at the origin."""
        poses = poses or self.body_poses(q)
        axes, anchors = self._joint_frames(poses)
        out = []
        for b in self.bodies:
            w, v = (ca.SX.zeros(3), ca.SX.zeros(3)) if b.parent < 0 else out[b.parent]
            if b.dof is not None:
                z = axes[b.dof]
                w = w + z * qd[b.dof]
                v = v + ca.cross(anchors[b.dof], z) * qd[b.dof]
            out.append((w, v))
        return out

    def generalised_force(self, q, wrenches, poses=None) -> ca.SX:
        """Joint torques of applied wrenches {body index: (force, torque about origin of {B})}."""
        poses = poses or self.body_poses(q)
        axes, anchors = self._joint_frames(poses)
        nb = len(self.bodies)
        acc = [None] * nb
        for i, w in wrenches.items():
            acc[i] = w
        tau = [ca.SX(0)] * self.n
        for i in reversed(range(nb)):
            if acc[i] is None:
                continue
            f, n = acc[i]
            b = self.bodies[i]
            if b.dof is not None:
                tau[b.dof] = ca.dot(axes[b.dof], n - ca.cross(anchors[b.dof], f))
            if b.parent >= 0:
                acc[b.parent] = (f, n) if acc[b.parent] is None else \
                    (acc[b.parent][0] + f, acc[b.parent][1] + n)
        return ca.vertcat(*tau)

    def hydro_drag(self, q, qd, poses=None) -> ca.SX:
        """Nominal D(q, qd) qd in still water (left-hand side of eq. 1), N.m.

        The plant's drag law (fmus.plant.model.HydroParams) per body, with the body's own
        velocity: force -(1/2 rho Cd A |v| v + b_lin v) per body axis for the velocity v of the
        centre of buoyancy, torque -c_ang |w| w per body axis. Coefficients x (1 + hydro/100).
        """
        poses = poses or self.body_poses(q)
        twists = self.body_twists(q, qd, poses)
        kh = _scale(self.perturbation, "hydro")
        wrenches = {}
        for i, b in enumerate(self.bodies):
            h = b.hydro
            if h is None:
                continue
            p, r = poses[i]
            w, v_o = twists[i]
            cob = p + ca.mtimes(r, ca.SX(h.r_b))
            v_body = ca.mtimes(r.T, v_o + ca.cross(w, cob))
            w_body = ca.mtimes(r.T, w)
            quad = ca.SX(0.5 * self.rho * np.asarray(h.cd) * np.asarray(h.area))
            f_body = -(quad * ca.fabs(v_body) * v_body + ca.SX(h.b_lin) * v_body) * kh
            t_body = -(ca.SX(h.c_ang) * ca.fabs(w_body) * w_body) * kh
            f, t = ca.mtimes(r, f_body), ca.mtimes(r, t_body)
            wrenches[i] = (f, t + ca.cross(cob, f))
        return -self.generalised_force(q, wrenches, poses)

    def damping_force(self, q, qd, poses=None) -> ca.SX:
        """D(q, qd) qd of the controllers: hydrodynamic drag plus the MJCF's joint damping."""
        return self.hydro_drag(q, qd, poses) + self.joint_damping(qd)

    def momentum(self, q, qd, poses=None) -> ca.SX:
        """P = M(q) qd, N.m.s (eq. 14's auxiliary variable)."""
        return self.inertia_times(q, qd, poses)

    def mdot_qd(self, q, qd) -> ca.SX:
        """Mdot(q, qd) qd = (d(M(q) v)/dq) qd at v = qd held constant (forward-mode AD).

        A reference for tests; the controllers use newton_euler()'s mdot_minus_c (cheaper)."""
        qs, v = ca.SX.sym("q_hold", self.n), ca.SX.sym("v_hold", self.n)
        expr = ca.jtimes(self.inertia_times(qs, v), qs, v)
        return ca.substitute(expr, ca.vertcat(qs, v), ca.vertcat(ca.SX(q), ca.SX(qd)))


def _water_density() -> float:
    from .plant_data import plant_model as read_plant_model
    plant_model = read_plant_model()

    return float(plant_model.RHO_WATER)


def _volume(h) -> float:
    return float(getattr(h, "volume", 0.0) or 0.0)


def _cob(h) -> np.ndarray:
    return np.asarray(h.r_b, float)
