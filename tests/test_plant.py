"""plant.fmu: the MuJoCo underwater manipulator.

The expectations are computed independently in Python from the MJCF (fmus.plant.model + mujoco):
eq. (5) of the paper for the static F/T reading, 1/2 rho Cd A v^2 for the drag, F / k for the
contact penetration.  The arm is held with torques computed here from mujoco. The FMI contract
(validation, determinism, FMU state, Reset, non-finite inputs, step multiples, a run in plain
fmpy loading the bundled libmujoco) is tests/test_fmu_contract.py's.
"""

from __future__ import annotations

import re

import mujoco
import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from fmu_driver import FmuDriver
from plant_driver import press_controller

from fmus.plant import model as pm

NOISE_OFF = {**{f"ft_noise_std[{i}]": 0.0 for i in range(1, 7)},
             **{f"ft_bias_S[{i}]": 0.0 for i in range(1, 7)},
             **{f"ft_drift_rate[{i}]": 0.0 for i in range(1, 7)}}
H = 0.001  # communication step (s)


class PlantRun(FmuDriver):
    """One plant.fmu instance, every log message collected; ``push`` sets the torques and the
    current and makes one communication step."""

    def __init__(self, path, reals=None, ints=None):
        super().__init__(path, {**(reals or {}), **(ints or {})}, logging_on=True, min_status=0)

    def push(self, tau, current=(0.0, 0.0, 0.0), h=H):
        self.set("tau", [float(x) for x in tau])
        self.set("v_current_B", [float(x) for x in current])
        self.step(h)


@pytest.fixture(scope="module")
def plant_fmu(built_fmus):
    return built_fmus["plant"]


@pytest.fixture(scope="module")
def mj():
    m = pm.load_model()
    return m, mujoco.MjData(m)


def pose_of(m, d, q):
    d.qpos[:] = q
    mujoco.mj_kinematics(m, d)
    s = m.site(pm.SENSOR_SITE).id
    return d.site_xmat[s].reshape(3, 3).copy()


def eq5_wrench(R_S, rho=pm.RHO_WATER, tool=None):
    """F_tool^S of eq. (5), with the plant's sign contract (the tool's pull on the flange)."""
    tool = tool or pm.tool_params()
    g_S = R_S.T @ np.array([0.0, 0.0, -pm.GRAVITY])
    f = (tool.mass - rho * tool.volume) * g_S
    mu = np.cross(tool.mass * tool.r_g_S - rho * tool.volume * tool.r_b_S, g_S)
    return np.r_[f, mu]


Q_OTHER = pm.home_q0() + np.array([0.4, -0.2, 0.3, 0.9, -0.5, 1.2])


# --------------------------------------------------------------------------- interface
def test_outputs_are_the_contract_and_depend_on_state_only(plant_fmu):
    md = FmuDriver(plant_fmu, initialize=False).md
    outs = [v.name for v in md.modelVariables if v.causality == "output"]
    base = sorted({re.sub(r"\[\d+\]$", "", n) for n in outs})
    assert base == sorted(["q", "qd", "ft_raw_S", "p_ee_B", "R_ee_B", "v_ee_B", "F_contact_B",
                           "contact_normal_force", "probe_tilt", "in_contact", "tau_motor",
                           "echo_time", "echo_amplitude", "q_motor", "qd_motor", "tau_joint",
                           "p_ee_true_B"])
    assert len(outs) == 6 + 6 + 6 + 3 + 9 + 6 + 6 + 3 + 6 + 2 + 6 + 6 + 6 + 3
    assert all(not u.dependencies for u in md.outputs)
    ins = sorted(v.name for v in md.modelVariables if v.causality == "input")
    assert ins == sorted([f"tau[{i}]" for i in range(1, 7)] + [f"v_current_B[{i}]" for i in (1, 2, 3)]
                         + [f"v_turbulence_B[{i}]" for i in (1, 2, 3)]
                         + ["brake", "turbulence_std", "turbulence_correlation_time",
                            "turbulence_length_scale"]
                         + [f"qd_ref[{i}]" for i in range(1, 7)] + [f"q_ref[{i}]" for i in range(1, 7)])


def test_pipe_material_items_are_the_mjcf_materials(plant_fmu):
    md = FmuDriver(plant_fmu, initialize=False).md
    v = next(v for v in md.modelVariables if v.name == "pipe_material")
    assert v.type == "Enumeration" and v.declaredType.name == "PipeMaterial"
    assert {int(i.value): i.name for i in v.declaredType.items} == pm.MATERIAL_ITEMS
    assert set(pm.MATERIAL_ITEMS) == set(pm.pipe_materials())


def test_material_table_follows_the_documented_formulas():
    for mat in pm.pipe_materials().values():
        k = pm.contact_stiffness(mat.youngs_modulus, mat.poisson, mat.thickness)
        zeta = pm.DAMPING_RATIO["steel" if mat.youngs_modulus > 1e11 else "pvc"]
        assert mat.stiffness == pytest.approx(k, rel=5e-3)
        assert mat.damping == pytest.approx(pm.contact_damping(k, zeta), rel=5e-3)
    m = pm.load_model()
    assert 1.0 / m.body_invweight0[m.body("probe").id, 0] == pytest.approx(pm.M_REF, rel=1e-3)


# --------------------------------------------------------------------------- statics: eq. (5)
@pytest.mark.parametrize("q", [pm.home_q0(), Q_OTHER], ids=["home", "other"])
@pytest.mark.parametrize("rho", [1000.0, 0.0], ids=["water", "air"])
def test_static_ft_reading_is_eq5(plant_fmu, mj, q, rho):
    m, d = mj
    tau = pm.static_hold_torque(q, rho=rho, model=m)
    p = PlantRun(plant_fmu, {**NOISE_OFF, "water_density": rho,
                             **{f"q0[{i + 1}]": q[i] for i in range(6)}}, {"pipe_enabled": 0})
    for _ in range(300):
        p.push(tau)
    ft, q_end = p.get("ft_raw_S"), p.get("q")
    p.close()
    assert np.abs(q_end - q).max() < 1e-9  # held still
    expected = eq5_wrench(pose_of(m, d, q), rho)
    scale = np.linalg.norm(expected[:3])
    assert np.abs(ft[:3] - expected[:3]).max() <= 1e-6 * scale
    assert np.abs(ft[3:] - expected[3:]).max() <= 1e-6 * np.linalg.norm(expected[3:])
    # eq. (5) needs a non-zero torque term: the CoG/CoB offset
    assert np.linalg.norm(expected[3:]) > 1e-3


def test_bias_and_drift_are_added_to_the_reading(plant_fmu, mj):
    m, d = mj
    q = pm.home_q0()
    bias = np.array([0.8, -0.6, 1.5, 0.03, -0.02, 0.01])
    drift = np.array([0.01, 0.0, -0.02, 0.0, 0.001, 0.0])
    reals = {**NOISE_OFF, **{f"ft_bias_S[{i + 1}]": bias[i] for i in range(6)},
             **{f"ft_drift_rate[{i + 1}]": drift[i] for i in range(6)}}
    p = PlantRun(plant_fmu, reals, {"pipe_enabled": 0})
    tau = pm.static_hold_torque(q, model=m)
    for _ in range(500):
        p.push(tau)
    ft = p.get("ft_raw_S")
    p.close()
    np.testing.assert_allclose(ft, eq5_wrench(pose_of(m, d, q)) + bias + drift * 0.5, atol=1e-9)


def test_pose_outputs_match_mujoco_forward_kinematics(plant_fmu, mj):
    m, d = mj
    p = PlantRun(plant_fmu, NOISE_OFF, {"pipe_enabled": 0})
    for _ in range(50):  # a free motion
        p.push([3.0, 20.0, 5.0, 1.0, -1.0, 0.5])
    q, qd = p.get("q"), p.get("qd")
    pos, Rm, v = p.get("p_ee_B"), p.get("R_ee_B").reshape(3, 3), p.get("v_ee_B")
    p.close()
    d.qpos[:], d.qvel[:] = q, qd
    mujoco.mj_forward(m, d)
    t = m.site(pm.TOOL_SITE).id
    np.testing.assert_allclose(pos, d.site_xpos[t], atol=1e-12)
    np.testing.assert_allclose(Rm, d.site_xmat[t].reshape(3, 3), atol=1e-12)
    jp, jr = np.zeros((3, 6)), np.zeros((3, 6))
    mujoco.mj_jacSite(m, d, jp, jr, t)
    np.testing.assert_allclose(v, np.r_[jp @ qd, jr @ qd], atol=1e-10)
    assert np.linalg.norm(v[:3]) > 1e-3


def test_sensor_noise_has_the_configured_standard_deviation(plant_fmu, mj):
    m, d = mj
    q = pm.home_q0()
    std = np.array([0.05, 0.08, 0.03, 0.002, 0.004, 0.001])
    reals = {**NOISE_OFF, **{f"ft_noise_std[{i + 1}]": std[i] for i in range(6)}}
    p = PlantRun(plant_fmu, reals, {"pipe_enabled": 0, "seed": 3})
    tau = pm.static_hold_torque(q, model=m)
    rows = []
    for _ in range(3000):
        p.push(tau)
        rows.append(p.get("ft_raw_S"))
    p.close()
    rows = np.array(rows)
    np.testing.assert_allclose(rows.std(axis=0), std, rtol=0.06)
    error_of_mean = np.abs(rows.mean(axis=0) - eq5_wrench(pose_of(m, d, q)))
    assert np.all(error_of_mean < 4.0 * std / np.sqrt(len(rows)))  # zero-mean noise


def test_sensor_low_pass_has_the_configured_cut_off(plant_fmu, mj):
    """A current switched on at t = 0: the drag reading rises as 1 - (1 - alpha)^n per physics
    step with alpha = 1 - exp(-2 pi fc dt)."""
    m, d = mj
    q, fc, dt = pm.home_q0(), 20.0, 0.0005
    current = pose_of(m, d, q) @ np.array([0.0, 0.0, -1.0])  # 1 m/s along -z_S
    p = PlantRun(plant_fmu, {**NOISE_OFF, "ft_cutoff": fc}, {"pipe_enabled": 0})
    f0 = p.get("ft_raw_S")[2]
    tau = pm.static_hold_torque(q, current, model=m)
    rise = []
    for _ in range(40):
        p.push(tau, current)
        rise.append(p.get("ft_raw_S")[2] - f0)
    p.close()
    final = pm.hydro_params(m)["probe"].drag_force([0.0, 0.0, 1.0])[2]
    alpha = 1.0 - np.exp(-2.0 * np.pi * fc * dt)
    n = 2 * np.arange(1, 41)  # physics steps after each communication step
    np.testing.assert_allclose(rise, final * (1.0 - (1.0 - alpha) ** n), rtol=1e-6, atol=1e-9)


def test_mujoco_force_sensor_sees_the_xfrc_of_the_sensor_subtree_with_opposite_sign(mj):
    """Why plant.c negates MuJoCo's sensor and applies the water loads through xfrc_applied."""
    m, d = mj
    d.qpos[:] = pm.home_q0()
    d.qvel[:] = 0.0
    mujoco.mj_forward(m, d)
    R_S = d.site_xmat[m.site(pm.SENSOR_SITE).id].reshape(3, 3)
    force = lambda: d.sensordata[m.sensor_adr[m.sensor("ft_force").id]:][:3].copy()  # noqa: E731
    d.qacc[:] = 0.0
    d.xfrc_applied[:] = 0.0
    mujoco.mj_inverse(m, d)
    base = force()
    push = np.array([0.0, 0.0, 5.0])
    for body, seen in (("probe", True), ("ft_sensor", True), ("link6", False)):
        d.xfrc_applied[:] = 0.0
        d.xfrc_applied[m.body(body).id, :3] = push
        mujoco.mj_inverse(m, d)
        delta = force() - base
        if seen:  # MuJoCo: the wrench of the parent on the subtree (the plant flips it)
            np.testing.assert_allclose(delta, -R_S.T @ push, atol=1e-9)
        else:
            np.testing.assert_allclose(delta, 0.0, atol=1e-9)
    d.xfrc_applied[:] = 0.0


# --------------------------------------------------------------------------- hydrodynamics
@pytest.mark.parametrize("speed", [0.5, 1.0])
@pytest.mark.parametrize("axis", ["-z_S", "+x_S"])
def test_drag_on_held_tool_is_felt_by_the_sensor(plant_fmu, mj, speed, axis):
    m, d = mj
    q = pm.home_q0()
    R_S = pose_of(m, d, q)
    u_S = np.array([0, 0, -1.0]) if axis == "-z_S" else np.array([1.0, 0, 0])
    v_c = R_S @ (speed * u_S)  # current in {B}
    readings = []
    for current in (np.zeros(3), v_c):
        p = PlantRun(plant_fmu, NOISE_OFF, {"pipe_enabled": 0})
        tau = pm.static_hold_torque(q, current, model=m)
        for _ in range(200):
            p.push(tau, current)
        assert np.abs(p.get("q") - q).max() < 1e-9
        readings.append(p.get("ft_raw_S"))
        p.close()
    delta = readings[1] - readings[0]
    hp = pm.hydro_params(m)["probe"]
    tool = pm.tool_params(m)
    # the probe body frame has the orientation of {S}; the water moves past the resting probe
    f_S = hp.drag_force(-speed * u_S)
    # atol: the held joints' dry friction is a soft constraint (2 ms time constant), whose
    # regularisation leaves a few nN of the drag off its own axis
    np.testing.assert_allclose(delta[:3], f_S, rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(delta[3:], np.cross(tool.r_b_S, f_S), rtol=1e-6, atol=1e-8)
    i = 2 if axis == "-z_S" else 0
    quadratic = 0.5 * pm.RHO_WATER * hp.cd[i] * hp.area[i] * speed**2
    assert delta[i] * u_S[i] == pytest.approx(quadratic + hp.b_lin[i] * speed, rel=1e-6)
    assert quadratic > 0.9 * abs(delta[i])  # the Morison term dominates


def mechanical_energy(m, d, q, qd, rho=pm.RHO_WATER):
    """Kinetic + gravity - buoyancy potential of the arm (J)."""
    d.qpos[:], d.qvel[:] = q, qd
    mujoco.mj_forward(m, d)
    Mqd = np.zeros(m.nv)
    mujoco.mj_mulM(m, d, Mqd, np.asarray(qd, dtype=float))
    e = 0.5 * qd @ Mqd  # M includes the rotor inertia (armature)
    e += sum(m.body_mass[b] * pm.GRAVITY * d.xipos[b, 2] for b in range(m.nbody))
    for name, hp in pm.hydro_params(m).items():
        b = m.body(name).id
        cb = d.xpos[b] + d.xmat[b].reshape(3, 3) @ hp.r_b
        e -= rho * hp.volume * pm.GRAVITY * cb[2]
    return e


def test_unactuated_arm_in_still_water_loses_energy_and_stops(plant_fmu, mj):
    """tau = 0: the arm sinks onto its j2 limit and stops.  The soft joint limits store energy
    while penetrated, so the energy is compared only at samples with every joint in its range."""
    m, d = mj
    lo, hi = m.jnt_range[:, 0], m.jnt_range[:, 1]
    p = PlantRun(plant_fmu, NOISE_OFF, {"pipe_enabled": 0})
    energies, speeds = [], []
    for k in range(4000):
        p.push(np.zeros(6))
        if k % 10 == 0:
            q, qd = p.get("q"), p.get("qd")
            free = bool(np.all((q > lo) & (q < hi)))
            energies.append((mechanical_energy(m, d, q, qd), free))
            speeds.append(np.abs(qd).max())
    p.close()
    e = np.array([en for en, free in energies if free])
    assert max(speeds) > 0.5  # it did fall
    assert e[-1] < e[0] - 1.0  # lost energy to water drag, joint damping and friction
    assert np.all(np.diff(e) < 1e-6)  # and never gained any
    assert speeds[-1] < 1e-4  # it came to rest


def test_water_damps_a_fast_motion_more_than_air(plant_fmu):
    def swing(rho):
        p = PlantRun(plant_fmu, {**NOISE_OFF, "water_density": rho}, {"pipe_enabled": 0})
        for _ in range(300):
            p.push([60.0, 0, 0, 0, 0, 0])  # spin the base joint
        w = abs(p.get("qd")[0])
        p.close()
        return w

    assert swing(1000.0) < 0.97 * swing(0.0)


def test_added_mass_slows_an_acceleration_from_rest(plant_fmu):
    def speed_after(scale):
        p = PlantRun(plant_fmu, {**NOISE_OFF, "hydro_added_mass_scale": scale},
                     {"pipe_enabled": 0})
        for _ in range(20):  # 20 ms from rest: drag is still negligible
            p.push([40.0, 0, 0, 0, 0, 0])
        w = p.get("qd")[0]
        p.close()
        return w

    assert speed_after(1.0) < 0.995 * speed_after(0.0)


@pytest.fixture(scope="module")
def neutral_plant_fmu(tmp_path_factory):
    """A plant variant whose every body is neutrally buoyant with CoB = CoG (test only)."""
    from fmus.packing import pack_fmu
    from fmus.plant.build import fmu_sources

    m = pm.load_model()
    xml = pm.MJCF_PATH.read_text()
    for name, hp in pm.hydro_params(m).items():
        b = m.body(name).id
        data = np.r_[m.body_mass[b] / pm.RHO_WATER, m.body_ipos[b], hp.cd, hp.area, hp.b_lin,
                     hp.c_ang, hp.m_added, hp.i_added]
        xml = re.sub(rf'(name="hydro:{name}" data=")[^"]*', lambda mt: mt.group(1) + " ".join(
            repr(float(x)) for x in data), xml)
    tmp = tmp_path_factory.mktemp("neutral")
    (tmp / "manipulator.xml").write_text(xml)
    sources, _ = fmu_sources(tmp / "src")
    sources.resources = {"manipulator.xml": tmp / "manipulator.xml"}
    return pack_fmu(sources, tmp / "plant_neutral.fmu")


def test_neutrally_buoyant_arm_floats_still(neutral_plant_fmu, plant_fmu):
    q0 = pm.home_q0()
    p = PlantRun(neutral_plant_fmu, NOISE_OFF, {"pipe_enabled": 0})
    for _ in range(2000):
        p.push(np.zeros(6))
    assert np.abs(p.get("q") - q0).max() < 1e-9
    assert np.abs(p.get("qd")).max() < 1e-9
    p.close()
    p = PlantRun(plant_fmu, NOISE_OFF, {"pipe_enabled": 0})  # the real arm sinks
    for _ in range(200):
        p.push(np.zeros(6))
    assert np.abs(p.get("q") - q0).max() > 1e-2
    p.close()


# --------------------------------------------------------------------------- contact with the pipe
@pytest.mark.parametrize("material", [1, 2, 3, 4, 5])
def test_pressing_on_each_pipe_gives_a_consistent_force_balance(plant_fmu, mj, material):
    m, d = mj
    mat = pm.pipe_materials(m)[material]
    q0 = pm.home_q0()
    d.qpos[:] = q0
    mujoco.mj_kinematics(m, d)
    tip0 = d.site_xpos[m.site(pm.TOOL_SITE).id].copy()
    top = tip0[2] - 0.002  # pipe top 2 mm below the tip
    pipe = {"pipe_pos_B[1]": tip0[0], "pipe_pos_B[2]": 0.0, "pipe_pos_B[3]": top - pm.PIPE_RADIUS}
    p = PlantRun(plant_fmu, {**NOISE_OFF, **pipe}, {"pipe_material": pm.MATERIAL_ITEMS[material]})
    f_press = 10.0
    ctrl = press_controller(m, d, tip0, f_press)
    q, qd = q0, np.zeros(6)
    for _ in range(1500):
        p.push(ctrl(q, qd))
        q, qd = p.get("q"), p.get("qd")
    fc, fn = p.get("F_contact_B"), p.get("contact_normal_force")
    ft, tip = p.get("ft_raw_S"), p.get("p_ee_B")
    in_contact, tilt = p.get("in_contact"), p.get("probe_tilt")
    p.close()
    assert in_contact == 1.0
    # the joints' dry friction (frictionloss) takes a little of the commanded force
    assert fn == pytest.approx(f_press, rel=0.2)
    np.testing.assert_allclose(fc[:2], [0.0, 0.0], atol=0.05 * fn)  # on the apex: normal = +z_B
    assert fc[2] == pytest.approx(fn, rel=1e-3)
    assert tilt < 0.01
    # the wall gives way by F / k (spherical tip on the pipe's apex): the material's stiffness
    assert fn / (top - tip[2]) == pytest.approx(mat.stiffness, rel=0.03)
    # the sensor feels the tool (eq. 5) plus the contact force, rotated into {S}
    R_S = pose_of(m, d, q)
    f_ext_S = ft[:3] - eq5_wrench(R_S)[:3]
    np.testing.assert_allclose(f_ext_S, R_S.T @ fc[:3], atol=0.02)


def test_probe_tilt_without_contact_is_the_angle_to_the_pipe_normal(plant_fmu, mj):
    m, d = mj
    q = pm.home_q0() + np.array([0, 0, 0, 0, 0.2, 0])  # pitch the wrist by 0.2 rad
    p = PlantRun(plant_fmu, {**NOISE_OFF, **{f"q0[{i + 1}]": q[i] for i in range(6)}})
    tilt, in_contact = p.get("probe_tilt"), p.get("in_contact")
    p.close()
    d.qpos[:] = q
    mujoco.mj_kinematics(m, d)
    t = m.site(pm.TOOL_SITE).id
    tip, z_T = d.site_xpos[t], d.site_xmat[t].reshape(3, 3)[:, 2]
    r = tip - np.array([0.6, 0.0, -0.3])
    n = r - r[1] * np.array([0.0, 1.0, 0.0])  # default pipe axis along y_B
    n /= np.linalg.norm(n)
    assert in_contact == 0.0
    assert tilt == pytest.approx(np.arccos(-z_T @ n), abs=1e-9)
    assert 0.1 < tilt < 0.6


# --------------------------------------------------------------------------- FMI behaviour
def run_outputs(path, seed, steps=200, ints=None):
    p = PlantRun(path, {}, {"seed": seed, **(ints or {})})
    rows = []
    for k in range(steps):
        p.push([0.0, 25.0, 10.0, 0.0, 1.0, 0.0], [0.0, -0.5 * (k > 50), 0.0])
        rows.append(p.outputs())
    p.close()
    return np.array(rows)


def test_the_seed_changes_the_sensor_noise_only(plant_fmu):
    a, c = run_outputs(plant_fmu, 7), run_outputs(plant_fmu, 8)
    assert not np.array_equal(a[:, 12:18], c[:, 12:18])  # ft_raw_S noise differs
    assert np.array_equal(a[:, :12], c[:, :12])  # the noise does not touch the dynamics


def test_instability_is_an_error_naming_the_time(plant_fmu):
    # an absurd added mass makes the one-step-lagged added-mass force diverge
    p = PlantRun(plant_fmu, {"hydro_added_mass_scale": 2000.0}, {"pipe_enabled": 0})
    with pytest.raises(FMICallException):
        for _ in range(2000):
            p.push([0.0, 40.0, 20.0, 5.0, 5.0, 5.0])
    assert any(re.search(r"unstable at t = [0-9.e-]+ s", msg) for msg in p.messages)


def test_torque_is_saturated_at_the_motor_limit(plant_fmu):
    limit = pm.load_model().actuator_ctrlrange[5, 1]

    def end_q6(tau6):
        p = PlantRun(plant_fmu, {}, {"pipe_enabled": 0})
        for _ in range(50):
            p.push([0, 0, 0, 0, 0, tau6])
        q = p.get("q")[5]
        p.close()
        return q

    assert end_q6(limit) == end_q6(100 * limit)


def test_pipe_pose_parameters_move_the_pipe(plant_fmu):
    """A vertical pipe (rpy = 0: its axis is z_B) beside the tip: the downward probe is at 90 deg
    to its surface normal; the default horizontal pipe below the tip is square to the probe."""
    vertical = {"pipe_rpy_B[1]": 0.0, "pipe_pos_B[1]": 0.6, "pipe_pos_B[2]": 0.25,
                "pipe_pos_B[3]": 0.0}
    p = PlantRun(plant_fmu, vertical)
    assert p.get("probe_tilt") == pytest.approx(np.pi / 2, abs=1e-3)
    p.close()
    p = PlantRun(plant_fmu)
    assert p.get("probe_tilt") < 1e-3
    p.close()
