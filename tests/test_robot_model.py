"""The CasADi arm model (controllers/robot_model.py) against MuJoCo and an independent numpy model.

Rigid part: M (armature included, as mj_fullM), C qd + weight (mj_rne's qfrc_bias; MuJoCo keeps
joint damping in qfrc_passive, so it is excluded there and checked separately), the tool-tip
Jacobian (mj_jacSite), FK. Hydrodynamic part (buoyancy, drag, added mass incl. its Coriolis
terms in Kirchhoff's form) against :class:`reference_arm.ReferenceArm`, written from mujoco Jacobians only.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from reference_arm import ReferenceArm

from controllers.robot_model import RobotModel
from fmus.plant import model as plant_model

TOL = 1e-9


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
    arm = ReferenceArm()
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
    arm = ReferenceArm()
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
    arm = ReferenceArm(errors)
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
    arm = ReferenceArm()
    q, w = ca.SX.sym("q", 6), ca.SX.sym("w", 6)
    f = ca.Function("f", [q, w], [rm.wrench_torque(q, w)])
    rng = np.random.default_rng(4)
    q0, _ = random_state(rng, rm)
    w0 = rng.normal(size=6) * 10
    arm.set(q0, np.zeros(6))
    np.testing.assert_allclose(np.array(f(q0, w0)).ravel(), arm.site_jac("ft_site").T @ w0,
                               atol=TOL, rtol=0)


def test_every_soft_constraint_time_constant_holds_at_the_largest_physics_step():
    """MuJoCo raises a solref time constant below two physics steps to two steps (refsafe):
    such a constraint would be a different model at each physics_dt. The joints' dry friction
    (and any other positive solref) is at least 2 x 1 ms, the largest step the scenarios use."""
    m = plant_model.load_model()
    largest_dt = 0.001
    for name, refs in (("joint friction/limits", m.dof_solref), ("joint limits", m.jnt_solref),
                       ("geoms", m.geom_solref), ("contact pairs", m.pair_solref),
                       ("contact pair friction", m.pair_solreffriction)):
        timeconsts = refs[:, 0][refs[:, 0] > 0]  # negative: direct stiffness, never raised
        assert (timeconsts >= 2 * largest_dt - 1e-12).all(), (name, timeconsts)
