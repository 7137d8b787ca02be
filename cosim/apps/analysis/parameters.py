"""Every number the loop models need, read from a resolved scenario: the components' values,
else their FMUs' start values; the arm at its contact pose from the plant's MJCF (MuJoCo).
SI units; frames as the plant declares them (z of {B} is the surface normal)."""

from __future__ import annotations


import numpy as np


class AnalysisError(Exception):
    """A scenario the loop models cannot describe (the workbench reports it in one line)."""


def _number(v) -> float:
    """A value as a float; Boolean start values come as the text 'true' / 'false'."""
    if isinstance(v, str) and v.lower() in ("true", "false"):
        return 1.0 if v.lower() == "true" else 0.0
    return float(v)


class _Values:
    """A component's parameter values: the scenario's, else the FMU's start values."""

    def __init__(self, resolved, comp: str | None):
        self.comp = comp
        self.values = resolved.values.get(comp, {}) if comp else {}
        self.model = resolved.models.get(comp) if comp else None

    def has(self, name: str) -> bool:
        return self.model is not None and (name in self.model.variables or
                                           f"{name}[1]" in self.model.variables)

    def get(self, name: str, default=None):
        if self.model is None:
            return default
        if name in self.model.variables:
            v = self.values.get(name, self.model.variables[name].start)
            return default if v is None else _number(v)
        vec = self.model.vectors().get(name)
        if vec:
            return [_number(self.values.get(n, self.model.variables[n].start)) for n in vec]
        return default

    def first(self, names, default=0.0):
        for n in names:
            if self.has(n):
                return self.get(n)
        return default


def _component(resolved, fmu_name: str) -> str | None:
    for name, spec in resolved.scenario.components.items():
        if spec.project_fmu == fmu_name:
            return name
    return None


def contact_pose(pipe_top_z: float | None = None):
    """Joint angles with the tool tip on the pipe's top below the home pose (probe down, home
    orientation), by Newton steps on MuJoCo's site Jacobian; returns (model, data, q)."""
    import mujoco

    from fmus.plant import model as pm

    m, d, site = pm.at_home()
    target = d.site_xpos[site].copy()
    if pipe_top_z is not None:
        target[2] = pipe_top_z
    r_goal = d.site_xmat[site].reshape(3, 3).copy()
    jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    for _ in range(30):
        mujoco.mj_kinematics(m, d)
        mujoco.mj_comPos(m, d)
        r = d.site_xmat[site].reshape(3, 3)
        e_o = 0.5 * sum(np.cross(r[:, i], r_goal[:, i]) for i in range(3))
        err = np.concatenate([target - d.site_xpos[site], e_o])
        if np.linalg.norm(err) < 1e-10:
            break
        mujoco.mj_jacSite(m, d, jp, jr, site)
        d.qpos[:] += np.linalg.solve(np.vstack([jp, jr]), err)
    mujoco.mj_forward(m, d)
    return m, d, d.qpos.copy()


def _arm_at_contact(plant: _Values):
    """Weights w_j, joint inertias M_jj and the tip's operational-space mass along z."""
    import mujoco

    from fmus.plant import model as pm

    pipe_pos = plant.get("pipe_pos_B", [0.6, 0.0, -0.3])
    m, d, _ = contact_pose(pipe_pos[2] + pm.PIPE_RADIUS)
    jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    mujoco.mj_jacSite(m, d, jp, jr, m.site(pm.TOOL_SITE).id)
    jac = np.vstack([jp, jr])
    jinv = np.linalg.inv(jac)
    weights = jac[2, :] * jinv[:, 2]
    mm = np.zeros((m.nv, m.nv))
    mujoco.mj_fullM(m, d, mm)
    lam = jac @ np.linalg.solve(mm, jac.T)
    return weights, np.diag(mm).copy(), 1.0 / lam[2, 2], jac, mm, m.dof_armature.copy()


def _along_z(jac: np.ndarray, joint_matrix: np.ndarray) -> float:
    """A joint-space inertia, stiffness or damping seen at the tip along z of {B}:
    1 / (J X^-1 J^T)_zz (the operational-space reflection, the other five directions free)."""
    return 1.0 / float((jac @ np.linalg.solve(joint_matrix, jac.T))[2, 2])


def _elastic_tip(jac, mm, armature, motor_inertia, stiffness, damping) -> dict:
    """The two-mass tip along z: motor side m_m (the rotors behind the harmonic drives), link
    side m_l (the links with the tool, no rotor), coupled by k_s and d_s (the drives' springs
    and dampers reflected to the tip)."""
    m_link = mm - np.diag(armature)
    return {"m_link": _along_z(jac, m_link), "m_motor": _along_z(jac, np.diag(motor_inertia)),
            "k_drive": _along_z(jac, np.diag(stiffness)),
            "d_drive": _along_z(jac, np.diag(np.maximum(damping, 1e-12)))}  # 0: none


def scenario_parameters(resolved) -> dict:
    """Every number the loop models need, read from the resolved scenario."""
    from fmus.plant import model as pm
    from fmus.plant.realism_variables import PRESETS

    sc = resolved.scenario
    adm = _Values(resolved, _component(resolved, "admittance"))
    pos = _Values(resolved, _component(resolved, "position_controller"))
    plant = _Values(resolved, _component(resolved, "plant"))
    task = _Values(resolved, _component(resolved, "task"))
    if pos.model is None:
        raise AnalysisError(f"{sc.path}: loop analysis needs a position_controller component "
                            "(and an admittance for the force loop)")
    ts_comp = _component(resolved, "position_controller")
    T_s = resolved.steps[ts_comp]
    axis = int(adm.get("force_axis", 3)) if adm.model else 3
    material = int(plant.get("pipe_material", 1))
    mat = pm.pipe_materials()[material]
    weights, inertias, m_tip, jac, mm, armature = _arm_at_contact(plant)
    tool = pm.tool_params()
    probe = pm.hydro_params()[pm.TOOL_BODY]
    # the probe's mass and its added mass along its axis (the probe is along z of {B} here)
    m_tool = tool.mass + plant.get("hydro_added_mass_scale", 1.0) * float(probe.m_added[2])
    f_d = abs(task.get("F_d", 10.0)) if task.model else 10.0
    mode_adm = int(adm.get("law", 1)) if adm.model else None
    # the realism terms act in the presets realistic (servo drives) and torque_source (drives
    # as torque sources), not in ideal
    preset = int(plant.get("preset", PRESETS["ideal"])) if plant.model is not None \
        else PRESETS["ideal"]
    realistic = preset != PRESETS["ideal"]

    def on(term: str) -> bool:
        return realistic and bool(plant.get(term, 1.0))
    gate = adm.get("F_gate", 0.5) if adm.model else 0.0
    ax = axis - 1
    k_contact, c_contact, contact_parts = mat.stiffness, mat.damping, {}
    if on("realism_shell_contact"):
        k_contact, c_contact, contact_parts = _shell_contact(plant, material, mat)
    p = {
        "T_s": T_s, "physics_dt": plant.get("physics_dt", T_s),
        "n_substeps": T_s / plant.get("physics_dt", T_s),
        "pipe_material": material, "pipe_name": mat.name,
        "k_contact": k_contact, "c_contact": c_contact, **contact_parts,
        "ft_cutoff_hz": plant.get("ft_cutoff", 0.0),
        "ft_order": 2 if on("realism_ft_sampling") else 1,
        "joint_sample_delay_s": plant.get("joint_sample_period", 0.0)
        if on("realism_joint_sampling") else 0.0,
        "velocity_filter_hz": plant.get("velocity_filter_cutoff", 0.0)
        if on("realism_joint_sampling") else 0.0,
        "torque_loop_order": int(plant.get("torque_loop_order", 1)),
        "torque_loop_damping": plant.get("torque_loop_damping", 0.7),
        # the plant's realism terms count only with its realistic preset and their switch on
        "torque_delay_s": plant.get("command_delay", 0.0) if on("realism_command_delay") else 0.0,
        "sensor_delay_s": plant.get("ft_sample_period", 0.0) if on("realism_ft_sampling")
        else 0.0,
        "torque_bandwidth_hz": plant.get("torque_bandwidth", [0.0] * 6)
        if on("realism_torque_loop") else [0.0] * 6,
        "m_tip": float(m_tip), "m_tool": float(m_tool), "weights": [float(w) for w in weights],
        "inertias": [float(x) for x in inertias],
        "pos_mode": int(pos.get("control_law", 2)), "mass_error_pct": pos.get("mass_error_pct", 0.0),
        "Kp_joint": pos.get("Kp_joint"), "Kv_joint": pos.get("Kv_joint"), "eta": pos.get("eta"),
        "T1": pos.get("T1"), "T2": pos.get("T2"), "st_scale_by_M": int(pos.get("st_scale_by_M", 0)),
        "adm_mode": (1 if mode_adm == 1 and f_d > gate else 0) if adm.model else None,
        "F_d": f_d,
    }
    p["elastic"] = on("realism_elasticity")
    p["servo_sensing"] = _servo_sensing(resolved, ts_comp, _component(resolved, "plant"))
    p["drive"] = _drive_loops(plant, preset, on) if preset == PRESETS["realistic"] else None
    if p["elastic"]:
        jm = np.asarray(plant.get("motor_inertia"), float)
        if preset == PRESETS["realistic"]:  # the catalogue gear's slope at the holding torque
            q_contact = contact_pose(plant.get("pipe_pos_B", [0.6, 0.0, -0.3])[2]
                                     + pm.PIPE_RADIUS)[2]
            ks = _gear_slopes(plant, q_contact)
            ds = np.asarray(plant.get("gear_damping"), float)
        else:
            ks, ds = (np.asarray(plant.get(n), float) for n in
                      ("joint_stiffness", "transmission_damping"))
        # the joints' viscous friction acts on the links: Stribeck's viscous term, or the
        # MJCF's joint damping
        from fmus.plant import model as pm

        visc = np.asarray(plant.get("friction_viscous"), float) if on("realism_friction") \
            else pm.load_model().dof_damping.copy()
        p.update(motor_inertia=jm.tolist(), joint_stiffness=ks.tolist(),
                 transmission_damping=ds.tolist(), link_damping=visc.tolist(),
                 link_inertias=[float(x) for x in np.diag(mm) - armature],
                 d_link=_along_z(jac, np.diag(visc)),
                 **_elastic_tip(jac, mm, armature, jm, ks, ds))
        if p["drive"] is not None:
            d = p["drive"]
            p["drive_tip"] = {"kv": _along_z(jac, np.diag(np.maximum(d["kv"], 1e-12))),
                              "ki": _along_z(jac, np.diag(np.maximum(d["ki"], 1e-12))),
                              "b": _along_z(jac, np.diag(np.maximum(d["b"], 1e-12))),
                              "kp": d["kp"]}
    ik = _Values(resolved, _component(resolved, "ik"))
    p["K_ik"] = ik.get("K_ik")[ax] if ik.model else 1.0 / T_s
    if adm.model:
        p.update(Md=adm.get("Md")[ax], Bd=adm.get("Bd")[ax], Kd=adm.get("Kd")[ax],
                 Kp=adm.get("Kp"), Kv=adm.get("Kv"), beta=adm.get("beta"),
                 tau_f=max(adm.get("tau_f"), 1e-6), force_axis=axis)
    p["scenario_name"] = sc.name
    return p


def _drive_loops(plant: _Values, preset: int, on) -> dict:
    """The servo drives' loops per joint (preset realistic; fmus/plant/README.md "Servo drives"):
    velocity gain Kv (N.m.s/rad), integral gain Ki = Kv / Tn (N.m/rad, 0 without an integral),
    position gain Kp (1/s, drive_mode position only), the motor side's viscous friction b. The
    drive's loops run at 16 kHz: continuous against the 1 kHz controller; the motor-side dry
    friction and the gear's hysteresis are left out (not linear)."""
    mode = int(plant.get("drive_mode", 2))
    kv = np.asarray(plant.get("drive_velocity_gain"), float)
    tn = np.asarray(plant.get("drive_velocity_integral_time"), float)
    ki = np.where(tn > 0, kv / np.where(tn > 0, tn, 1.0), 0.0)
    if mode == 1:  # torque: the current loop only
        kv, ki = np.zeros(6), np.zeros(6)
    kp = float(np.asarray(plant.get("drive_position_gain"), float)[0]) if mode == 3 else 0.0
    b = np.asarray(plant.get("motor_friction_viscous"), float) if on("realism_motor_friction") \
        else np.zeros(6)
    return {"mode": mode, "kv": kv.tolist(), "ki": ki.tolist(), "kp": kp, "b": b.tolist()}


def _gear_slopes(plant: _Values, q) -> np.ndarray:
    """Each catalogue gear's slope (K1, K2 or K3) at the torque that holds the arm at q."""
    from fmus.plant import model as pm

    hold = np.abs(pm.static_hold_torque(q, (0.0, 0.0, 0.0)))
    k1, k2, k3, t1, t2 = (np.asarray(plant.get(n), float)
                          for n in ("gear_K1", "gear_K2", "gear_K3", "gear_T1", "gear_T2"))
    return np.where(hold <= t1, k1, np.where(hold <= t2, k2, k3))


def _servo_sensing(resolved, pos_comp: str, plant_comp: str | None) -> str:
    """Which encoders the joint servo reads: "link" (plant.q, qd: the output side) or "motor"
    (plant.q_motor, qd_motor: collocated with the drive's torque, the spring outside the loop)."""
    side = {}
    for c in resolved.connections:
        base = c.dst_var.split("[")[0]
        if c.dst == pos_comp and base in ("q", "qd") and c.src == plant_comp:
            side[base] = "motor" if c.src_var.split("[")[0].endswith("_motor") else "link"
    if len(set(side.values())) > 1:
        raise AnalysisError(f"{resolved.scenario.path}: {pos_comp}.q reads the {side['q']} "
                            f"encoders and {pos_comp}.qd the {side['qd']} ones; the loop "
                            "models need both from one side (q, qd or q_motor, qd_motor)")
    return next(iter(side.values()), "link")


def _shell_contact(plant: _Values, material: int, mat) -> tuple[float, float, dict]:
    """The realistic preset's contact (fmus/plant/contact_model.py, as plant.c computes it):
    the specimen's wall (thin shell), the Hertz tip and the probe holder in series."""
    from fmus.plant import contact_model as cm
    from fmus.plant import model as pm

    wall = plant.get("pipe_wall_thickness", 0.0) or mat.thickness
    k_holder = plant.get("probe_holder_stiffness", cm.holder_stiffness())
    loss_holder = plant.get("probe_holder_loss_factor", cm.HOLDER_LOSS_FACTOR)
    wall_loss = float(pm._numeric(pm.load_model(), f"pipe_physics:{material}")[2])
    k, c = cm.realistic_contact(mat.youngs_modulus, mat.poisson, wall, wall_loss, k_holder,
                                loss_holder, pm.M_REF)
    parts = {"k_wall": _shell_stiffness(mat.youngs_modulus, mat.poisson, wall),
             "k_hertz": pm.hertz_stiffness(mat.youngs_modulus, mat.poisson),
             "k_holder": k_holder, "wall_thickness": wall}
    return k, c, parts


_SHELL_CACHE: dict = {}


def _shell_stiffness(e: float, nu: float, t: float) -> float:
    from fmus.plant import contact_model as cm

    key = (e, nu, t)
    if key not in _SHELL_CACHE:
        _SHELL_CACHE[key] = cm.shell_point_stiffness(e, nu, t)
    return _SHELL_CACHE[key]
