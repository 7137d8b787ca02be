"""F/T calibration (eqs. 7-12) and the ft_estimator FMU (eq. 13).

Synthetic wrenches come from eq. (6) written here in numpy from the tool's physical parameters
(mass, volume, CoG, CoB, offsets), not from the calibration module's regressor.
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from fmpy import read_model_description

from controllers import calibration as cal
from controllers.robot_model import RobotModel
from fmus.plant import model as plant_model
from fmu_driver import FmuDriver

G0 = 9.81
RHO = 1000.0


def tool_wrench_numpy(r_s_b, mass, volume, r_g, r_b, f_off, mu_off, g0=G0, rho=RHO):
    """Eq. (6) in our z-up base: weight -m g0 e_z at r_g, buoyancy +rho V g0 e_z at r_b
    (r_g, r_b in {S}), both seen in {S}, plus the offsets."""
    down_s = r_s_b.T @ np.array([0.0, 0.0, -1.0])
    weight, buoy = mass * g0 * down_s, -rho * volume * g0 * down_s
    return np.concatenate([weight + buoy + f_off,
                           np.cross(r_g, weight) + np.cross(r_b, buoy) + mu_off])


TOOL = dict(mass=0.75, volume=3.24e-4, r_g=np.array([0.006, -0.002, 0.045]),
            r_b=np.array([-0.004, 0.002, 0.036]), f_off=np.array([0.8, -1.2, 2.5]),
            mu_off=np.array([0.03, -0.05, 0.01]))


def true_gamma(t=TOOL, g0=G0, rho=RHO):
    return np.concatenate([[t["mass"] - rho * t["volume"]], t["f_off"],
                           g0 * (t["mass"] * t["r_g"] - rho * t["volume"] * t["r_b"]),
                           t["mu_off"]])


@pytest.fixture(scope="module")
def model():
    return RobotModel.from_mjcf()


@pytest.fixture(scope="module")
def rotations(model):
    return cal.pose_rotations(model)


def test_default_poses_are_valid_and_well_conditioned(model, rotations):
    poses = cal.default_poses()
    assert len(poses) >= 8
    assert np.all(poses >= model.q_min) and np.all(poses <= model.q_max)
    assert cal.condition_number(rotations) < 3.0
    # the real sensor orientation: compare with MuJoCo's site frame
    m = plant_model.load_model()
    d = mujoco.MjData(m)
    for q, r in zip(poses, rotations):
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        np.testing.assert_allclose(r.ravel(), d.site_xmat[m.site("ft_site").id], atol=1e-12)


def test_calibration_recovers_gamma_without_noise(rotations):
    wrenches = [tool_wrench_numpy(r, **TOOL) for r in rotations]
    res = cal.calibrate(rotations, wrenches)
    np.testing.assert_allclose(res.gamma, true_gamma(), atol=1e-6, rtol=0)
    assert res.residual_force < 1e-9 and res.residual_torque < 1e-9
    assert res.n_poses == len(rotations) and res.condition < 3.0
    from_q = cal.calibrate_joint_poses(cal.default_poses(), wrenches)
    np.testing.assert_allclose(from_q.gamma, res.gamma, atol=1e-12)


def test_calibration_with_noise_within_bound(rotations):
    """12 poses x 50 samples, noise 0.05 N / 0.005 N.m (a few times the paper's sensor class).

    Bound: |error_i| <= 5 sigma_i with sigma_i = noise sqrt(((Phi^T Phi)^-1)_ii), the standard
    deviation of least squares; for these poses 5 sigma <= 1.5 g (m - rho V), 15 mN (f_off),
    2 mN.m (first moments and mu_off)."""
    rng = np.random.default_rng(7)
    sf, sm, reps = 0.05, 0.005, 50
    rots = [r for r in rotations for _ in range(reps)]
    clean = np.array([tool_wrench_numpy(r, **TOOL) for r in rots])
    noise = np.hstack([rng.normal(0, sf, (len(rots), 3)), rng.normal(0, sm, (len(rots), 3))])
    noisy = clean + noise
    res = cal.calibrate(rots, noisy)
    phi = np.stack([cal.regressor(r) for r in rots])
    cov_f = np.linalg.inv(np.einsum("nij,nik->jk", phi[:, :3, :4], phi[:, :3, :4])) * sf**2
    cov_m = np.linalg.inv(np.einsum("nij,nik->jk", phi[:, 3:, 4:], phi[:, 3:, 4:])) * sm**2
    sigma = np.sqrt(np.concatenate([np.diag(cov_f), np.diag(cov_m)]))
    err = np.abs(res.gamma - true_gamma())
    assert np.all(err <= 5 * sigma), (err, sigma)
    print("sigma of gamma:", sigma)
    assert sigma[0] < 0.0003 and np.all(sigma[1:4] < 0.003) and np.all(sigma[4:] < 0.0004)
    assert abs(res.residual_force - sf * np.sqrt(3)) < 0.2 * sf
    assert abs(res.residual_torque - sm * np.sqrt(3)) < 0.2 * sm


def test_ill_conditioned_pose_sets_are_refused(model):
    # only j1 changes: rotations about the vertical axis leave gravity in {S} unchanged
    poses = [[a, 0.3, 0.4, 0.0, 0.5, 0.0] for a in np.linspace(-2, 2, 10)]
    rots = cal.pose_rotations(model, poses)
    with pytest.raises(cal.IllConditionedPoses, match="ill-conditioned"):
        cal.calibrate(rots, [tool_wrench_numpy(r, **TOOL) for r in rots])
    # a nearly degenerate set: arm upright, gravity in {S} tilts by 1.1 degrees only
    poses = [[0.0, 0.0, 0.0, 0.0, d, j6] for d in (0.0, 0.02) for j6 in (0, 2.1, -2.1)]
    rots = cal.pose_rotations(model, poses)
    assert cal.condition_number(rots) > cal.MAX_CONDITION
    with pytest.raises(cal.IllConditionedPoses):
        cal.calibrate(rots, [tool_wrench_numpy(r, **TOOL) for r in rots])
    with pytest.raises(cal.IllConditionedPoses):
        cal.calibrate(rots[:2], np.zeros((2, 6)))


def test_parameter_file_round_trip(tmp_path, rotations):
    res = cal.calibrate(rotations, [tool_wrench_numpy(r, **TOOL) for r in rotations])
    path = cal.write_parameter_file(res, tmp_path / "ft_calibration.yaml")
    text = path.read_text()
    assert "residual" in text and "condition" in text
    np.testing.assert_array_equal(cal.read_parameter_file(path), res.gamma)
    from cosim.scenario import yamlpos

    doc = yamlpos.load(path)
    assert list(doc) == ["gamma"] and len(doc["gamma"]) == 10


# ---------------------------------------------------------------------------------- the FMU
def test_estimator_fmu_equals_numpy_eq13(built_fmus, model):
    m = plant_model.load_model()
    d = mujoco.MjData(m)
    rng = np.random.default_rng(11)
    fmu = FmuDriver(built_fmus["ft_estimator"])
    for _ in range(20):
        q = rng.uniform(model.q_min, model.q_max)
        raw = rng.normal(size=6) * [20, 20, 20, 2, 2, 2]
        gamma = rng.normal(size=10)
        g0 = rng.uniform(9.7, 9.9)
        d.qpos[:] = q
        mujoco.mj_kinematics(m, d)
        r = d.site_xmat[m.site("ft_site").id].reshape(3, 3)
        u = r.T @ [0, 0, 1]
        f_ext_s = raw[:3] - (-g0 * gamma[0] * u + gamma[1:4])
        mu_ext_s = raw[3:] - (np.cross(u, gamma[4:7]) + gamma[7:10])
        expected = np.concatenate([r @ f_ext_s, r @ mu_ext_s])
        fmu.set("gamma", gamma)
        fmu.set("g0", g0)
        fmu.set("q", q)
        fmu.set("ft_raw_S", raw)
        np.testing.assert_allclose(fmu.get("F_ext_B"), expected, atol=1e-9, rtol=0)
    fmu.close()


def test_estimator_removes_tool_load_and_keeps_contact(built_fmus, model, rotations):
    """Raw = tool load (eq. 6) + the environment pushing the probe up by 10 N along z_B at the
    tip: the estimator (with the calibrated gamma) returns [0, 0, 10] N in {B}."""
    res = cal.calibrate(rotations, [tool_wrench_numpy(r, **TOOL) for r in rotations])
    tip_s = plant_model.tool_params().p_tip_S
    fmu = FmuDriver(built_fmus["ft_estimator"], initialize=False)
    fmu.set("gamma", res.gamma)
    fmu.start()
    for q, r in zip(cal.default_poses(), rotations):
        f_env_s = r.T @ [0, 0, 10.0]
        raw = tool_wrench_numpy(r, **TOOL) + np.concatenate([f_env_s, np.cross(tip_s, f_env_s)])
        fmu.set("q", q)
        fmu.set("ft_raw_S", raw)
        out = fmu.get("F_ext_B")
        np.testing.assert_allclose(out[:3], [0, 0, 10.0], atol=1e-9)
        np.testing.assert_allclose(out[3:], r @ np.cross(tip_s, f_env_s), atol=1e-9)
    fmu.close()


def test_estimator_default_gamma_is_the_nominal_tool(built_fmus):
    md = read_model_description(str(built_fmus["ft_estimator"]))
    start = {v.name: float(v.start) for v in md.modelVariables if v.causality == "parameter"}
    tp = plant_model.tool_params()
    expected = np.concatenate([[tp.mass - RHO * tp.volume], np.zeros(3),
                               G0 * (tp.mass * tp.r_g_S - RHO * tp.volume * tp.r_b_S), np.zeros(3)])
    got = np.array([start[f"gamma[{i + 1}]"] for i in range(10)])
    np.testing.assert_allclose(got, expected, atol=1e-12)


def test_estimator_declares_feedthrough(built_fmus):
    md = read_model_description(str(built_fmus["ft_estimator"]))
    names = {v.valueReference: v.name for v in md.modelVariables}
    deps = {o.variable.name: {d.name for d in o.dependencies} for o in md.outputs}
    assert set(deps) == {f"F_ext_B[{i}]" for i in range(1, 7)}
    for i in range(1, 7):
        assert f"ft_raw_S[{i}]" in deps["F_ext_B[1]"] or i > 3
        assert "q[5]" in deps[f"F_ext_B[{i}]"]
    units = {v.name: v.unit for v in md.modelVariables}
    assert units["F_ext_B[1]"] == "N" and units["F_ext_B[4]"] == "N.m"
    assert names  # value references are there


@pytest.mark.slow
def test_calibration_through_the_plant_fmu(built_fmus):
    """The whole procedure on the real plant: the position controller FMU moves the plant FMU
    through the default poses (1 s cosine moves, 0.4 s settle, 0.3 s averaging), the raw wrist
    wrench is averaged, gamma is fitted. Sensor noise on (plant default), drift off. Bounds:
    10 g, 50 mN, 5 mN.m against the MJCF's tool and the plant's sensor bias."""
    plant = FmuDriver(built_fmus["plant"], name="plant", initialize=False)
    pc = FmuDriver(built_fmus["position_controller"], name="pc", initialize=False)
    plant.set("pipe_enabled", 0)
    plant.set("ft_drift_rate", [0.0] * 6)
    plant.start()
    pc.start()
    bias = np.array([float(v.start) for v in plant.md.modelVariables
                     if v.name.startswith("ft_bias_S")])
    q_from = plant.get("q")
    qs, wrenches = [], []
    move, settle, average = 1000, 400, 300
    for target in cal.default_poses():
        acc = []
        for k in range(move + settle + average):
            s = min(k / move, 1.0)
            w, wd = 0.5 - 0.5 * np.cos(np.pi * s), 0.5 * np.pi * np.sin(np.pi * s) * (s < 1)
            wdd = 0.5 * np.pi ** 2 * np.cos(np.pi * s) * (s < 1)
            pc.set("q_c", q_from + (target - q_from) * w)
            pc.set("qd_c", (target - q_from) * wd / (move * 1e-3))
            pc.set("qdd_c", (target - q_from) * wdd / (move * 1e-3) ** 2)
            q = plant.get("q")
            pc.set("q", q)
            pc.set("qd", plant.get("qd"))
            plant.set("tau", pc.get("tau"))
            if k >= move + settle:
                acc.append(plant.get("ft_raw_S"))
            plant.step(1e-3)
            pc.step(1e-3)
        qs.append(q)
        wrenches.append(np.mean(acc, axis=0))
        q_from = target
    plant.close()
    pc.close()
    res = cal.calibrate_joint_poses(qs, wrenches)
    tp = plant_model.tool_params()
    expected = np.concatenate([[tp.mass - RHO * tp.volume], bias[:3],
                               G0 * (tp.mass * tp.r_g_S - RHO * tp.volume * tp.r_b_S), bias[3:]])
    err = np.abs(res.gamma - expected)
    assert err[0] < 0.01 and np.all(err[1:4] < 0.05) and np.all(err[4:] < 0.005), err
    assert res.residual_force < 0.1 and res.condition < 3
