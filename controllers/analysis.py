"""Linearised discrete loops of a scenario, for stability margins before simulating.

Both loops are sampled at the controllers' period T_s, with the master's Gauss-Seidel
schedule (the plant's outputs are state-only; est -> adm -> ik -> pos add no delay within a
sample) and the plant's own integrator: T_s / physics_dt steps of semi-implicit Euler with
the input held (which, unlike an exact ZOH discretisation, has no zero at z = -1: it decides
the loops near the Nyquist frequency, where this plant goes unstable first).

1. **Inner loop, per joint j** (``position_controller``). Computed torque cancels the arm's
   dynamics, so joint j is a double integrator in acceleration, times the controller's mass
   error (M_hat / M = 1 + mass_error_pct / 100); with the plant's ``realism_elasticity`` it is
   the harmonic drive's two-mass (rotor J_m, spring K, damper D, link J_link = M_jj - J_m): the
   torque M_hat a acts on the rotor, the link follows through the spring. The servo reads the
   encoders the scenario connects to ``pos.q``, ``pos.qd``: the output side (``plant.q``,
   ``plant.qd``: the link, the spring inside the loop) or the motor side (``plant.q_motor``,
   ``plant.qd_motor``: collocated with the torque; above the link's antiresonance
   sqrt(K / J_link) the rotor alone answers, so the loop gain is M_jj / J_m times the rigid
   one's). control_law ctc/ctc_usde: a = Kp_joint e + Kv_joint de. ctc_usde_st (CTC-USDE-ST,
   eq. 20): a = eta de + (T1 |S|^1/2 sign S + T2 int sign S) / M_jj, S = de + eta e, the two
   nonlinear terms replaced by their describing-function gains at an amplitude A of S
   (``st_amplitude``, rad/s): 1.1128 T1 / sqrt(A) and 4 T2 / (pi A) on a forward-Euler
   integral. The analysis also reports the smallest A at which that loop (the whole joint
   model: two-mass, drive, encoders) is stable: below it the ST terms chatter (a limit cycle of
   about that amplitude). USDE is left out: with an exact model it estimates zero. L_j is
   broken at the plant input.
2. **Force loop** along the surface normal (z of {B}; the ``admittance``'s force axis):
   admittance -> IK (closed-loop IK, K_ik, exact kinematics) -> the joints' laws combined at
   the tip with the weights w_j = J_zj (J^-1)_jz of the Jacobian at the contact pose
   (sum w_j = 1) -> tip of operational-space mass m_t (MuJoCo's mass matrix at that pose) ->
   pipe contact k, c (``fmus/plant/model.py``, the plant's ``pipe_material``) -> F/T sensor,
   which also measures the probe's own inertial force (mass + added mass), through the plant's
   first-order low-pass (``ft_cutoff``, one physics step late) -> estimator (static) -> back to
   the admittance and, fed forward (-J^T F_ext_B), to the arm. With elasticity the tip is the
   two-mass of the drives reflected to it (rotors, springs, links on the pipe); the servo
   closes on the links' or the rotors' encoders as in the inner loop, the admittance reads the
   tool's velocity from the links' (``plant.v_ee_B``) either way. Mode 1 (eqs. 21-24, division
   free): Md ddE + Bd dE = (1 + Kp) f_e - Kv dE_f + lambda v, lambda = beta |F_d|, dE_f the
   tau_f-filtered derivative; law traditional (eq. 3): Md ddE + Bd dE + Kd E = f_e; each the exact ZOH
   discretisation with X_c = X_d - E[k+1] fed through in the same sample, as in the FMU.
   L is broken at X_c.

Delays and actuator: a plant that declares ``tau_delay`` / ``command_delay`` (s, on the
torque) or ``sensor_delay`` / ``ft_delay`` (s, on the F/T reading) gets that many samples of
delay; ``torque_bandwidth`` (Hz) a first- or second-order lag on the torque; the joints'
sampling and filtered velocity, the F/T sensor's filter. Every number comes from the scenario
(its values, else the FMU's start values). Not modelled: dry friction (which holds small
oscillations of the links still, so the linear verdicts err on the safe side), encoder
quantisation, saturations, rate limits, the flow.

Margins: gain margin (factor), phase margin (deg), delay margin (s: phase margin / crossover
frequency: the extra delay the loop tolerates), from the loop's frequency response; stability
from the closed loop's poles (all inside the unit circle).

What it predicts, measured (tests/test_analysis.py): the inner loop's sampled-data limit on
Kv_joint (ctc_usde) within 10 % of the simulated one. With ctc_usde_st the force loop's first instability
is a period-2 (Nyquist) oscillation through the probe's inertia on the sensor, as simulated;
where it starts depends on A, so the Kv or Md at which it begins is predicted only roughly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

DF_SQRT = 1.1128  # describing-function gain of |x|^1/2 sign x at amplitude A is DF_SQRT/sqrt(A)
DEFAULT_ST_AMPLITUDE = 1e-3  # rad/s, amplitude of S at which the ST terms are linearised
PM_LIMIT_DEG = 30.0  # default phase-margin limit of the tuner's pre-check


# ----------------------------------------------------------------------------- parameters


@dataclass
class JointLoop:
    joint: int  # 1..6
    weight: float  # w_j = J_zj (J^-1)_jz: share of the tip's z motion
    inertia: float  # M_jj (kg.m2)
    loop: object = None  # discrete L_j (python-control)
    closed: object = None  # q_c -> q
    stable: bool = False
    gm: float = math.nan
    pm_deg: float = math.nan
    delay_margin_s: float = math.nan
    crossover_rad_s: float = math.nan
    bandwidth_rad_s: float = math.nan
    chatter_amplitude: float | None = None  # mode 2: smallest stable A of S (rad/s)


@dataclass
class LoopAnalysis:
    scenario: str
    variant: str | None
    T_s: float
    params: dict  # every number the model used, by name
    joints: list[JointLoop] = field(default_factory=list)
    force_loop: object = None  # discrete L (python-control), broken at X_c
    force_closed: object = None  # F_d -> f_e (closed loop)
    force_stable: bool = False
    force_gm: float = math.nan
    force_pm_deg: float = math.nan
    force_delay_margin_s: float = math.nan
    force_crossover_rad_s: float = math.nan
    force_poles_max: float = math.nan  # largest |pole| of the closed force loop

    def ok(self, pm_limit_deg: float = PM_LIMIT_DEG) -> tuple[bool, str]:
        """Whether every loop is stable with at least ``pm_limit_deg`` of phase margin; why not."""
        if not self.force_stable:
            return False, f"force loop unstable (largest closed-loop |pole| " \
                          f"{self.force_poles_max:.4f})"
        if not math.isnan(self.force_pm_deg) and self.force_pm_deg < pm_limit_deg:
            return False, f"force-loop phase margin {self.force_pm_deg:.1f} deg < " \
                          f"{pm_limit_deg:g} deg"
        for j in self.joints:
            # in mode 2 an unstable describing-function loop at the chosen amplitude is the
            # ST's chatter (reported with its amplitude), which the force loop already sees
            if not j.stable and self.params.get("pos_mode") != 2:
                return False, f"joint {j.joint} inner loop unstable"
        return True, "stable"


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

    m = pm.load_model()
    d = mujoco.MjData(m)
    d.qpos[:] = pm.home_q0(m)
    mujoco.mj_kinematics(m, d)
    site = m.site(pm.TOOL_SITE).id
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
    # presets: 1 realistic (servo drives), 2 torque_source (drives as torque sources)
    preset = int(plant.get("preset", 0)) if plant.model is not None else 0
    realistic = preset in (1, 2)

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
    p["drive"] = _drive_loops(plant, preset, on) if preset == 1 else None
    if p["elastic"]:
        jm = np.asarray(plant.get("motor_inertia"), float)
        if preset == 1:  # the catalogue gear's slope at the torque that holds the arm there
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


# ----------------------------------------------------------------------------- loop models


def _ct():
    import control

    return control


def _delay(n: int, T_s: float):
    ct = _ct()
    return ct.tf([1.0], [1.0] + [0.0] * n, T_s) if n > 0 else ct.tf([1.0], [1.0], T_s)


def _joint_terms(p: dict, j: int, amplitude: float) -> tuple[float, float, float, float]:
    """Joint j's linearised law a = P_e e + P_de de + xi, xi[k+1] = xi[k] + T_s (I_e e +
    I_de de) (e = q_c - q, de = qd_c - qd): returns (P_e, P_de, I_e, I_de), already times
    the computed-torque gain M_hat / M."""
    gain = 1.0 + p["mass_error_pct"] / 100.0
    if p["pos_mode"] in (0, 1):
        return gain * p["Kp_joint"][j], gain * p["Kv_joint"][j], 0.0, 0.0
    eta = p["eta"][j]
    scale = 1.0 if p["st_scale_by_M"] else 1.0 / p["inertias"][j]
    k1 = DF_SQRT * p["T1"][j] / math.sqrt(amplitude) * scale
    k2 = 4.0 / (math.pi * amplitude) * p["T2"][j] * scale
    # a = eta de + k1 S + k2 int(S), S = de + eta e (the ST integral is forward Euler)
    return gain * k1 * eta, gain * (eta + k1), gain * k2 * eta, gain * k2


def _controller(terms, T_s: float, name: str):
    """The law of _joint_terms as a discrete state-space block: inputs e, de; output a."""
    ct = _ct()
    pe, pde, ie, ide = terms
    if ie == 0.0 and ide == 0.0:
        return ct.ss(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((1, 0)), [[pe, pde]], T_s,
                     inputs=["e", "de"], outputs=["a"], name=name)
    return ct.ss([[1.0]], [[T_s * ie, T_s * ide]], [[1.0]], [[pe, pde]], T_s,
                 inputs=["e", "de"], outputs=["a"], name=name)


def _tip_controller(p: dict, amplitude: float, name: str = "ctrl"):
    """The joints' laws seen at the tip along z: sum_j w_j (law of joint j)."""
    terms = np.zeros(4)
    for j in range(6):
        terms += p["weights"][j] * np.array(_joint_terms(p, j, amplitude))
    return _controller(tuple(terms), p["T_s"], name)


def _semi_implicit(acc_x: np.ndarray, acc_u: np.ndarray, p: dict):
    """One communication step of the plant's integrator, as the MuJoCo plant does it:
    T_s / physics_dt steps of semi-implicit Euler (v+ = v + dt a(x, v, u), x+ = x + dt v+)
    with the input held. Unlike an exact ZOH discretisation this has no zero at z = -1, which
    decides the loops near the Nyquist frequency. Returns (A, B) over states [x, v]."""
    dt = p["physics_dt"]
    n = max(1, int(round(p["T_s"] / dt)))
    a1 = np.array([[1.0, 0.0], [0.0, 1.0]]) + dt * np.vstack([np.zeros((1, 2)), acc_x])
    b1 = dt * np.vstack([np.zeros((1, acc_u.shape[1])), acc_u])
    # x+ = x + dt v+: fold the updated velocity into the position row
    a1[0] += dt * a1[1]
    b1[0] += dt * b1[1]
    a, b = np.eye(2), np.zeros_like(b1)
    for _ in range(n):
        a, b = a1 @ a, a1 @ b + b1
    return a, b


def _actuator(p: dict, name: str, joint: int | None = None):
    """Commanded -> applied acceleration: torque delay (samples) and torque bandwidth (of
    ``joint``; for the tip, of the slowest joint that moves it along the force axis)."""
    ct = _ct()
    T_s = p["T_s"]
    blocks = []
    n = int(round(p["torque_delay_s"] / T_s))
    if n > 0:
        blocks.append(ct.ss(_delay(n, T_s)))
    bandwidths = p["torque_bandwidth_hz"]
    if joint is not None:
        fb = bandwidths[joint]
    else:
        moving = [b for b, w in zip(bandwidths, p["weights"]) if abs(w) > 0.05 and b > 0]
        fb = min(moving) if moving else 0.0
    wb = 2 * math.pi * fb
    if wb > 0:
        if p.get("torque_loop_order", 1) == 2:
            z = p.get("torque_loop_damping", 0.7)
            lag = ct.tf([wb * wb], [1.0, 2 * z * wb, wb * wb])
        else:
            lag = ct.tf([wb], [1.0, wb])
        blocks.append(ct.c2d(ct.ss(lag), T_s, "zoh"))
    sys = ct.ss(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[1.0]], T_s)
    for b in blocks:
        sys = b * sys
    return ct.ss(sys, inputs=["a_cmd"], outputs=["a_act"], name=name)


def _ik_difference(T_s: float, inp: str, out: str, name: str):
    """qd_c[k] = (q_c[k] - q_c[k-1]) / T_s, as the IK outputs its velocity."""
    ct = _ct()
    return ct.ss([[0.0]], [[1.0]], [[-1.0 / T_s]], [[1.0 / T_s]], T_s, inputs=[inp],
                 outputs=[out], name=name)


def _zoh(a: np.ndarray, b: np.ndarray, T_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact discretisation of x' = a x + b u with u held over T_s."""
    from scipy.linalg import expm

    n, m = b.shape
    big = np.zeros((n + m, n + m))
    big[:n, :n], big[:n, n:] = a, b
    e = expm(big * T_s)
    return e[:n, :n], e[:n, n:]


def _two_mass(m_motor: float, m_link: float, k_s: float, d_s: float, k_env: float,
              c_env: float, force_gain: float, T_s: float, n_inputs: int = 1,
              d_link: float = 0.0, drive: dict | None = None):
    """Motor side and link side coupled by a spring k_s and damper d_s, the link against an
    environment (k_env, c_env), driven on the motor side by force_gain * u[0] - u[1] (the
    second input, if any, is the fed-forward force estimate): states [x_m, x_l, v_m, v_l],
    ZOH at T_s (the plant's elastic joint is implicit in the spring, so exact here); returns
    (A, B, acc_l) with acc_l the row that gives the link's acceleration from the states.
    d_link: the joint's viscous friction, on the link (as the plant applies it)."""
    if drive is not None:
        return _servo_two_mass(m_motor, m_link, k_s, d_s, k_env, c_env, force_gain, T_s,
                               n_inputs, d_link, drive)
    a = np.zeros((4, 4))
    a[0, 2] = a[1, 3] = 1.0
    a[2] = np.array([-k_s, k_s, -d_s, d_s]) / m_motor
    a[3] = np.array([k_s, -k_s - k_env, d_s, -d_s - c_env - d_link]) / m_link
    b = np.zeros((4, n_inputs))
    b[2, 0] = force_gain / m_motor
    if n_inputs > 1:
        b[2, 1] = -1.0 / m_motor
    ad, bd = _zoh(a, b, T_s)
    return ad, bd, a[3:4, :]


def _servo_two_mass(m_motor, m_link, k_s, d_s, k_env, c_env, force_gain, T_s, n_inputs, d_link,
                    drive):
    """The two-mass with the servo drive on the motor side (preset realistic): the drive adds
    Kv e + Ki I, e = qd_ref + Kp (q_ref - x_m) - v_m, I' = e, and the motor side's viscous
    friction -b v_m. States [x_m, x_l, v_m, v_l, I]; inputs [u, (F_est), qd_ref, q_ref]: the
    references after the command delay, as the drive gets them."""
    kv, ki, kp, bm = drive["kv"], drive["ki"], drive["kp"], drive["b"]
    a = np.zeros((5, 5))
    a[0, 2] = a[1, 3] = 1.0
    a[2] = np.array([-k_s - kv * kp, k_s, -d_s - kv - bm, d_s, ki]) / m_motor
    a[3] = np.array([k_s, -k_s - k_env, d_s, -d_s - c_env - d_link, 0.0]) / m_link
    a[4] = np.array([-kp, 0.0, -1.0, 0.0, 0.0])
    b = np.zeros((5, n_inputs + 2))
    b[2, 0] = force_gain / m_motor
    if n_inputs > 1:
        b[2, 1] = -1.0 / m_motor
    b[2, n_inputs] = kv / m_motor            # qd_ref
    b[2, n_inputs + 1] = kv * kp / m_motor   # q_ref
    b[4, n_inputs], b[4, n_inputs + 1] = 1.0, kp
    ad, bd = _zoh(a, b, T_s)
    return ad, bd, a[3:4, :]


def _references(p: dict, name: str = "refs"):
    """q_c, qd_c -> q_ref, qd_ref: the drives' references behind the command delay."""
    ct = _ct()
    T_s = p["T_s"]
    n = int(round(p["torque_delay_s"] / T_s))
    if n <= 0:
        return ct.ss(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((2, 0)), np.eye(2), T_s,
                     inputs=["q_c", "qd_c"], outputs=["q_ref", "qd_ref"], name=name)
    return ct.ss(ct.append(ct.ss(_delay(n, T_s)), ct.ss(_delay(n, T_s))), inputs=["q_c", "qd_c"],
                 outputs=["q_ref", "qd_ref"], name=name)


def _joint_sensor(p: dict, side: str = "link", outputs=("x", "v"), name: str = "jsense"):
    """What the arm's joint sensors report (realistic ``realism_joint_sampling``): the
    position sampled and published one sample later (and any further whole samples of
    delay), the velocity a first-order low-pass (``velocity_filter_hz``) of the backward
    difference of the samples, published with it. Inputs x_SIDE, v_SIDE (side "link": the
    output-side encoders, "motor": the motor-side ones, sampled alike); outputs x, v (ideal:
    the true values)."""
    ct = _ct()
    T_s = p["T_s"]
    inputs, outputs = [f"x_{side}", f"v_{side}"], list(outputs)
    n = int(round(p.get("joint_sample_delay_s", 0.0) / T_s))
    if n <= 0:
        return ct.ss(np.zeros((0, 0)), np.zeros((0, 2)), np.zeros((2, 0)), np.eye(2), T_s,
                     inputs=inputs, outputs=outputs, name=name)
    fc = p.get("velocity_filter_hz", 0.0)
    alpha = 1.0 - math.exp(-2 * math.pi * fc * T_s) if fc > 0 else 1.0
    # states [x[k-1], y[k-1]]: y[k] = (1 - alpha) y[k-1] + alpha (x[k] - x[k-1]) / T_s
    A = np.array([[0.0, 0.0], [-alpha / T_s, 1.0 - alpha]])
    B = np.array([[1.0, 0.0], [alpha / T_s, 0.0]])
    sys = ct.ss(A, B, np.eye(2), np.zeros((2, 2)), T_s)
    if n > 1:
        sys = ct.append(ct.ss(_delay(n - 1, T_s)), ct.ss(_delay(n - 1, T_s))) * sys
    return ct.ss(sys, inputs=inputs, outputs=outputs, name=name)


def _joint_plant(p: dict, j: int):
    """Joint j under computed torque, a_act -> (q, qd) of the encoder the servo reads: a
    double integrator, or with ``elastic`` the motor/link two-mass of the harmonic drive (the
    torque M_jj a_act on the rotor, the encoder on the link, or on the rotor with
    ``servo_sensing`` = "motor"). Outputs x_link, v_link: the servo's encoder either way."""
    ct = _ct()
    T_s = p["T_s"]
    if not p.get("elastic"):
        ad, bd = _semi_implicit(np.zeros((1, 2)), np.ones((1, 1)), p)
        return ct.ss(ad, bd, np.eye(2), np.zeros((2, 1)), T_s, inputs=["a_act"],
                     outputs=["x_link", "v_link"], name="joint")
    drive = p.get("drive")
    joint_drive = None if drive is None else {"kv": drive["kv"][j], "ki": drive["ki"][j],
                                              "kp": drive["kp"], "b": drive["b"][j]}
    ad, bd, _ = _two_mass(p["motor_inertia"][j], p["link_inertias"][j],
                          p["joint_stiffness"][j], p["transmission_damping"][j], 0.0, 0.0,
                          p["inertias"][j], T_s, d_link=p["link_damping"][j], drive=joint_drive)
    c = np.zeros((2, ad.shape[0]))
    if p.get("servo_sensing", "link") == "motor":
        c[0, 0] = c[1, 2] = 1.0  # the rotor: collocated with the torque
    else:
        c[0, 1] = c[1, 3] = 1.0
    inputs = ["a_act"] + (["qd_ref", "q_ref"] if joint_drive else [])
    return ct.ss(ad, bd, c, np.zeros((2, len(inputs))), T_s, inputs=inputs,
                 outputs=["x_link", "v_link"], name="joint")


def joint_loop(p: dict, j: int, amplitude: float = DEFAULT_ST_AMPLITUDE) -> JointLoop:
    """Inner loop of joint j (0-based): L broken at the plant input; closed q_c -> q."""
    ct = _ct()
    T_s = p["T_s"]
    plant = _joint_plant(p, j)
    sense = _joint_sensor(p)
    sense = ct.ss(sense, inputs=["x_link", "v_link"], outputs=["q", "qd"], name="jsense")
    terms = _joint_terms(p, j, amplitude)
    blocks = [plant, _actuator(p, "act", j), _controller(terms, T_s, "ctrl"),
              _ik_difference(T_s, "q_c", "qd_c", "ik"), _references(p),
              ct.summing_junction(["q_c", "-q"], "e", name="se", dt=T_s),
              ct.summing_junction(["qd_c", "-qd"], "de", name="sde", dt=T_s), sense]
    # open loop at the plant input (reference 0): a_cmd -> -(a of the controller)
    opened = ct.interconnect(blocks[:2] + [blocks[2], sense] + [
        ct.summing_junction(["-q"], "e", name="se", dt=T_s),
        ct.summing_junction(["-qd"], "de", name="sde", dt=T_s)],
        inplist=["act.a_cmd"], outlist=["ctrl.a"], dt=T_s, check_unused=False)
    loop = -opened  # positive a_cmd -> q up -> e down -> a down: L = -(a / a_cmd)
    closed = ct.interconnect(blocks + [ct.summing_junction(["a"], "a_cmd", name="sa",
                                                           dt=T_s)],
                             inplist=["q_c"], outlist=["q"], dt=T_s, check_unused=False)
    jl = JointLoop(j + 1, p["weights"][j], p["inertias"][j], loop, closed)
    _margins_into(jl, loop, "joint")
    jl.bandwidth_rad_s = _bandwidth(closed) if jl.stable else math.nan
    if p["pos_mode"] == 2:
        jl.chatter_amplitude = _smallest_stable_amplitude(p, j)
    return jl


def _smallest_stable_amplitude(p: dict, j: int) -> float | None:
    """Smallest amplitude A of S (log bisection over 1e-9 .. 1e2 rad/s) at which the
    describing-function loop of joint j is stable: the ST terms chatter below it. The loop is
    joint_loop's (the joint's plant, drive and encoders as the scenario has them), closed
    with the describing-function law at each A."""
    ct = _ct()
    T_s = p["T_s"]
    sense = ct.ss(_joint_sensor(p), inputs=["x_link", "v_link"], outputs=["q", "qd"],
                  name="jsense")
    chain = ct.interconnect([_joint_plant(p, j), _actuator(p, "act", j), sense],
                            inplist=["act.a_cmd"], outlist=["jsense.q", "jsense.qd"], dt=T_s,
                            check_unused=False)
    a0, b0, c0 = (np.asarray(m, float) for m in (chain.A, chain.B, chain.C))
    n = a0.shape[0]
    q = dict(p, pos_mode=2)

    def stable(a):
        pe, pde, ie, ide = _joint_terms(q, j, a)
        # closed loop: a_cmd = -(pe q + pde qd) + xi, xi+ = xi - T_s (ie q + ide qd)
        big = np.zeros((n + 1, n + 1))
        big[:n, :n] = a0 - b0 @ (np.array([[pe, pde]]) @ c0)
        big[:n, n:] = b0
        big[n, :n] = -T_s * (np.array([ie, ide]) @ c0)
        big[n, n] = 1.0
        return bool(np.all(np.abs(np.linalg.eigvals(big)) < 1.0))

    grid = np.logspace(-9, 2, 67)  # 6 per decade: the first stable one, then bisection
    flags = [stable(a) for a in grid]
    if flags[0]:
        return float(grid[0])
    if not any(flags):
        return None
    i = flags.index(True)
    lo, hi = grid[i - 1], grid[i]
    for _ in range(30):
        mid = math.sqrt(lo * hi)
        lo, hi = (lo, mid) if stable(mid) else (mid, hi)
    return float(hi)


def _bandwidth(sys) -> float:
    """-3 dB frequency of a closed loop (rad/s), up to Nyquist."""
    ct = _ct()
    T_s = sys.dt
    w = np.logspace(-2, math.log10(math.pi / T_s) - 1e-3, 600)
    mag = np.abs(ct.frequency_response(sys, w).frdata[0, 0])
    below = np.flatnonzero(mag < mag[0] / math.sqrt(2))
    return float(w[below[0]]) if below.size else float(w[-1])


def _margins_into(obj, loop, prefix: str) -> None:
    import warnings

    ct = _ct()
    cl = ct.feedback(loop, 1.0)
    poles = np.abs(ct.poles(cl))
    stable = bool(np.all(poles < 1.0 - 1e-12))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        gm, pm, _, _, wgc, _ = ct.stability_margins(ct.tf(loop), method="frd")
    dm = (pm * math.pi / 180.0) / wgc if wgc and math.isfinite(wgc) and wgc > 0 else math.nan
    if prefix == "joint":
        obj.stable, obj.gm, obj.pm_deg, obj.crossover_rad_s = stable, gm, pm, wgc
        obj.delay_margin_s = dm
    else:
        obj.force_stable, obj.force_gm, obj.force_pm_deg = stable, gm, pm
        obj.force_crossover_rad_s, obj.force_delay_margin_s = wgc, dm
        obj.force_poles_max = float(poles.max()) if poles.size else 0.0


def force_loop(p: dict, amplitude: float = DEFAULT_ST_AMPLITUDE):
    """(L, closed) of the force loop: L broken at X_c, closed F_d -> f_e (both discrete)."""
    ct = _ct()
    T_s = p["T_s"]
    tip = _tip(p)
    # the servo's encoders (x, v: the links', or the rotors' when collocated); the
    # admittance reads the tool's velocity from the links' encoders (plant.v_ee_B) either way
    side = p.get("servo_sensing", "link")
    servo = _joint_sensor(p, side)
    tool = [] if side == "link" else [_joint_sensor(p, "link", ("x_tool", "v_tool"), "tsense")]
    refs = [_references(p)] if p.get("drive_tip") else []
    blocks = [tip, servo, *tool, _sensor(p), _actuator(p, "act"),
              _tip_controller(p, amplitude), _ik(p), *refs,
              ct.summing_junction(["q_c", "-x"], "e", name="se", dt=T_s),
              ct.summing_junction(["qd_c", "-v"], "de", name="sde", dt=T_s),
              ct.summing_junction(["a", "qdd_c"], "a_cmd", name="sa", dt=T_s),
              _admittance(p, "v" if side == "link" else "v_tool")]
    # x_c in -> ... -> admittance -> x_c_out; the loop closes x_c = x_c_out: 1 + L = 0, L = -H
    h = ct.interconnect(blocks, inplist=["x_c", "F_d"], outlist=["x_c_out"], dt=T_s,
                        check_unused=False)
    loop = -h[0, 0]
    closed = ct.interconnect(
        blocks + [ct.summing_junction(["x_c_out"], "x_c", name="close", dt=T_s)],
        inplist=["F_d"], outlist=["f_e"], dt=T_s, check_unused=False)
    return loop, closed


def _tip(p: dict):
    """The tip along z of {B} in contact: inputs a_act (commanded acceleration) and F_est
    (the estimate, fed forward as -J^T F_est); outputs x_link, v_link, F_true = -k x - c v
    (the pipe on the probe, +z up) and F_meas (what the F/T sensor sees)."""
    ct = _ct()
    T_s = p["T_s"]
    k, c, m_t = p["k_contact"], p["c_contact"], p["m_tip"]
    # the F/T sensor sits between the arm and the tool: besides the contact it measures the
    # tool's own inertial force, -m_tool a; the estimator does not remove it (it compensates
    # the static weight and buoyancy only)
    m_tool = p["m_tool"]
    outputs = ["x_link", "v_link", "x_motor", "v_motor", "F_true", "F_meas"]
    if p.get("elastic"):
        # the drives' springs between the rotors (driven) and the links (on the pipe); with
        # the servo drives their loops on the rotors, references q_ref, qd_ref
        drive = p.get("drive_tip")
        ad, bd, acc_l = _two_mass(p["m_motor"], p["m_link"], p["k_drive"], p["d_drive"], k, c,
                                  m_t, T_s, n_inputs=2, d_link=p["d_link"], drive=drive)
        n = ad.shape[0]
        rows = np.zeros((4, n))
        rows[0, 1] = rows[1, 3] = rows[2, 0] = rows[3, 2] = 1.0
        true = np.zeros((1, n))
        true[0, 1], true[0, 3] = -k, -c
        cc = np.vstack([rows, true, true - m_tool * acc_l])
        inputs = ["a_act", "F_est"] + (["qd_ref", "q_ref"] if drive else [])
        return ct.ss(ad, bd, cc, np.zeros((6, len(inputs))), T_s, inputs=inputs,
                     outputs=outputs, name="tip")
    # rigid: m_t x'' + c x' + k x = m_t a_act - F_est (the estimate fed forward, held); the
    # sensor's inertial term with the acceleration of the same step (the plant's sensors are
    # evaluated in its acceleration stage)
    acc_x, acc_u = np.array([[-k / m_t, -c / m_t]]), np.array([[1.0, -1.0 / m_t]])
    ad, bd = _semi_implicit(acc_x, acc_u, p)
    c_meas = np.array([[-k, -c]]) - m_tool * acc_x
    d_meas = -m_tool * acc_u
    # a rigid joint: the rotor is the link
    return ct.ss(ad, bd, np.vstack([np.eye(2), np.eye(2), [[-k, -c]], c_meas]),
                 np.vstack([np.zeros((5, 2)), d_meas]), T_s, inputs=["a_act", "F_est"],
                 outputs=outputs, name="tip")


def _ik(p: dict):
    """The IK along the force axis (closed-loop IK with exact kinematics, tip coordinates):
    qd_c = v_c + K_ik (x_c - x_ik), x_ik+ = x_ik + T_s qd_c, q_c = x_ik+ (the output is the
    post-update value), qdd_c = K_ik (v_c - qd_c) (its acceleration feedforward, a_c = a_d on
    the force axis). Inputs x_c, v_c; outputs q_c, qd_c, qdd_c."""
    ct = _ct()
    T_s, k = p["T_s"], p["K_ik"]
    # state x_ik; u = [x_c, v_c]
    A = [[1.0 - T_s * k]]
    B = [[T_s * k, T_s]]
    C = [[1.0 - T_s * k], [-k], [k * k]]
    D = [[T_s * k, T_s], [k, 1.0], [-k * k, 0.0]]
    return ct.ss(A, B, C, D, T_s, inputs=["x_c", "v_c"], outputs=["q_c", "qd_c", "qdd_c"],
                 name="ik")


def _sensor(p: dict):
    """The plant's F/T low-pass (first order at its physics step, fed with the wrench at the
    step's start) and any sensor delay: F_meas -> F_est."""
    ct = _ct()
    T_s, dt, fc = p["T_s"], p["physics_dt"], p["ft_cutoff_hz"]
    if fc > 0 and p.get("ft_order", 1) == 2:
        # the realistic sensor: a second-order Butterworth (bilinear, pre-warped) every
        # physics step, read every sample
        wc = 2 * math.pi * fc
        butter = ct.ss(ct.tf([wc * wc], [1.0, math.sqrt(2.0) * wc, wc * wc]))
        step = ct.c2d(butter, dt, "tustin", prewarp_frequency=wc)
        n_sub = max(1, int(round(T_s / dt)))
        a_, b_ = np.asarray(step.A), np.asarray(step.B)
        a_n, b_n = np.eye(a_.shape[0]), np.zeros_like(b_)
        for _ in range(n_sub):  # the input held over the sample
            a_n, b_n = a_ @ a_n, a_ @ b_n + b_
        sys = ct.ss(a_n, b_n, step.C, step.D, T_s)
    elif fc > 0:
        alpha = 1.0 - math.exp(-2 * math.pi * fc * dt)
        if abs(dt - T_s) < 1e-12:
            sys = ct.ss([[1.0 - alpha]], [[alpha]], [[1.0]], [[0.0]], T_s)
        else:
            wf = -math.log(1.0 - alpha) / dt
            sys = ct.c2d(ct.ss([[-wf]], [[wf]], [[1.0]], [[0.0]]), T_s, "zoh")
    else:
        sys = ct.ss(np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), [[1.0]], T_s)
    n = int(round(p["sensor_delay_s"] / T_s))
    if n > 0:
        sys = ct.ss(_delay(n, T_s)) * sys
    return ct.ss(sys, inputs=["F_meas"], outputs=["F_est"], name="sensor")


def _admittance(p: dict, v_input: str = "v"):
    """The admittance's force axis (perturbation model): inputs F_est (environment on tool,
    +z up), v (measured tool velocity; named ``v_input``), F_d (desired, tool on environment); output
    x_c_out = -E[k+1], v_c = -dE[k+1] (the compliant frame's rate, which the IK gets) and
    f_e = -F_est (tool on environment)."""
    ct = _ct()
    from scipy.linalg import expm

    T_s = p["T_s"]
    md, bd = p["Md"], p["Bd"]
    kd = p["Kd"] if p["adm_mode"] == 0 else 0.0
    a = np.array([[0.0, 1.0], [-kd / md, -bd / md]])
    big = np.zeros((3, 3))
    big[:2, :2], big[:2, 2] = a, [0.0, 1.0 / md]
    e = expm(big * T_s)
    ad, bz = e[:2, :2], e[:2, 2:3]
    if p["adm_mode"] == 1:
        kp, kv, tau = p["Kp"], p["Kv"], p["tau_f"]
        lam = p["beta"] * p["F_d"]
        alpha = 1.0 - math.exp(-T_s / tau)
        # states [E, dE, z_f]; e_f = F_d - f_e = F_d + F_est; de_f = (e_f - z_f) / tau
        # u = f_e - Kp e_f - Kv de_f + lam v = -F_est - Kp (F_d + F_est) - Kv (e_f - z_f)/tau + lam v
        # inputs [F_est, v, F_d]
        du = np.array([[-1.0 - kp - kv / tau, lam, -kp - kv / tau]])
        cu = np.array([[0.0, 0.0, kv / tau]])  # u's dependence on the states (z_f)
        A = np.zeros((3, 3))
        A[:2, :2] = ad
        A[:2, :] += bz @ cu
        A[2, 2] = 1.0 - alpha
        B = np.zeros((3, 3))
        B[:2, :] = bz @ du
        B[2, :] = alpha * np.array([1.0, 0.0, 1.0])
        # outputs: x_c_out = -E[k+1], v_c = -dE[k+1] (rows 0, 1 of A x + B u); f_e = -F_est
        C = np.vstack([-A[0:2, :], np.zeros((1, 3))])
        D = np.vstack([-B[0:2, :], [[-1.0, 0.0, 0.0]]])
    else:
        # eq. 3: u = -E_f = f_e - F_d = -F_est - F_d; states [E, dE]
        du = np.array([[-1.0, 0.0, -1.0]])
        A = ad
        B = bz @ du
        C = np.vstack([-A[0:2, :], np.zeros((1, 2))])
        D = np.vstack([-B[0:2, :], [[-1.0, 0.0, 0.0]]])
    return ct.ss(A, B, C, D, T_s, inputs=["F_est", v_input, "F_d"],
                 outputs=["x_c_out", "v_c", "f_e"], name="adm")


# ----------------------------------------------------------------------------- entry points


def analyze_resolved(resolved, st_amplitude: float = DEFAULT_ST_AMPLITUDE,
                     joints: bool = True) -> LoopAnalysis:
    p = scenario_parameters(resolved)
    sc = resolved.scenario
    res = LoopAnalysis(sc.name, sc.variant, p["T_s"], p)
    if joints:
        res.joints = [joint_loop(p, j, st_amplitude) for j in range(6)]
    if p.get("adm_mode") is not None:
        loop, closed = force_loop(p, st_amplitude)
        res.force_loop, res.force_closed = loop, closed
        _margins_into(res, loop, "force")
    return res


def plots(res: LoopAnalysis, out_dir: Path) -> list[Path]:
    """bode.png (every loop's L) and step.png (force response to an F_d step; joints' q_c
    steps)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ct = _ct()
    out_dir.mkdir(parents=True, exist_ok=True)
    w = np.logspace(-1, math.log10(math.pi / res.T_s) - 1e-3, 500)
    fig, (am, ph) = plt.subplots(2, 1, figsize=(7.5, 6), sharex=True)
    loops = ([("force loop", res.force_loop)] if res.force_loop is not None else []) + \
        [(f"joint {j.joint}", j.loop) for j in res.joints]
    for name, loop in loops:
        fr = ct.frequency_response(loop, w).frdata[0, 0]
        am.semilogx(w, 20 * np.log10(np.abs(fr)), label=name)
        ph.semilogx(w, np.degrees(np.unwrap(np.angle(fr))), label=name)
    am.axhline(0, color="k", lw=0.6)
    ph.axhline(-180, color="k", lw=0.6)
    am.set_ylabel("|L| (dB)")
    ph.set_ylabel("phase (deg)")
    ph.set_xlabel("rad/s")
    am.legend(fontsize=7)
    am.set_title(f"{res.scenario} {res.variant or ''}: loop transfer functions")
    fig.tight_layout()
    bode = out_dir / "bode.png"
    fig.savefig(bode, dpi=90)
    plt.close(fig)
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    t = np.arange(0, 2000) * res.T_s
    if res.force_closed is not None:
        y = ct.forced_response(res.force_closed, T=t, U=np.ones_like(t)).outputs
        axes[0].plot(t, np.ravel(y))
        axes[0].set_title("force f_e after a 1 N step of F_d (linear)")
        axes[0].set_xlabel("s")
    for j in res.joints:
        if j.stable:  # an unstable linearised loop (ST chatter) has no step response to show
            y = ct.forced_response(j.closed, T=t[:1000], U=np.ones(1000)).outputs
            axes[1].plot(t[:1000], np.ravel(y), label=f"joint {j.joint}")
    axes[1].set_title("joint q after a 1 rad step of q_c (linear, stable loops)")
    axes[1].set_xlabel("s")
    axes[1].legend(fontsize=7)
    fig.tight_layout()
    step = out_dir / "step.png"
    fig.savefig(step, dpi=90)
    plt.close(fig)
    return [bode, step]


def as_dict(res: LoopAnalysis) -> dict:
    """The numbers of an analysis (for analysis.json and the tuner's records)."""
    def num(x):
        return None if x is None or (isinstance(x, float) and not math.isfinite(x)) \
            else float(x)

    return {
        "scenario": res.scenario, "variant": res.variant, "T_s": res.T_s,
        "parameters": {k: v for k, v in res.params.items()},
        "force_loop": None if res.force_loop is None else {
            "stable": res.force_stable, "gain_margin": num(res.force_gm),
            "phase_margin_deg": num(res.force_pm_deg),
            "delay_margin_s": num(res.force_delay_margin_s),
            "crossover_rad_s": num(res.force_crossover_rad_s),
            "largest_pole": num(res.force_poles_max)},
        "joints": [{"joint": j.joint, "weight": j.weight, "inertia": j.inertia,
                    "stable": j.stable, "gain_margin": num(j.gm),
                    "phase_margin_deg": num(j.pm_deg), "delay_margin_s": num(j.delay_margin_s),
                    "crossover_rad_s": num(j.crossover_rad_s),
                    "bandwidth_rad_s": num(j.bandwidth_rad_s),
                    "st_chatter_amplitude": j.chatter_amplitude} for j in res.joints],
    }


def summary_lines(res: LoopAnalysis) -> list[str]:
    p = res.params
    out = [f"{res.scenario}{' variant ' + res.variant if res.variant else ''}: T_s = "
           f"{res.T_s * 1e3:g} ms, pipe {p['pipe_material']} ({p['pipe_name']}, k = "
           f"{p['k_contact']:.4g} N/m, c = {p['c_contact']:.4g} N.s/m), tip mass "
           f"{p['m_tip']:.3g} kg, F/T low-pass {p['ft_cutoff_hz']:g} Hz, delays torque "
           f"{p['torque_delay_s'] * 1e3:g} ms / sensor {p['sensor_delay_s'] * 1e3:g} ms"]
    if res.force_loop is not None:
        law = "eq. 21-24 (Kp %g, Kv %g s, beta %g s/m)" % (p["Kp"], p["Kv"], p["beta"]) \
            if p["adm_mode"] == 1 else "eq. 3 (Kd %g N/m)" % p["Kd"]
        out.append(f"force loop, {law}, Md {p['Md']:g} kg, Bd {p['Bd']:g} N.s/m: "
                   f"{'STABLE' if res.force_stable else 'UNSTABLE'}; " + _margin_text(
                       res.force_gm, res.force_pm_deg, res.force_delay_margin_s,
                       res.force_crossover_rad_s) +
                   f"; largest closed-loop |pole| {res.force_poles_max:.4f}")
    for j in res.joints:
        extra = f"; ST chatters below |S| = {j.chatter_amplitude:.3g} rad/s" \
            if j.chatter_amplitude else ""
        out.append(f"joint {j.joint} (w = {j.weight:+.3f}, M_jj = {j.inertia:.3g} kg.m2): "
                   f"{'STABLE' if j.stable else 'UNSTABLE'}; " + _margin_text(
                       j.gm, j.pm_deg, j.delay_margin_s, j.crossover_rad_s) +
                   f"; bandwidth {j.bandwidth_rad_s:.3g} rad/s{extra}")
    return out


def _margin_text(gm, pm, dm, wc) -> str:
    def f(x, fmt):
        return "inf" if x is None or (isinstance(x, float) and math.isinf(x)) else \
            ("-" if isinstance(x, float) and math.isnan(x) else fmt % x)

    return (f"gain margin {f(gm, '%.3g')}x, phase margin {f(pm, '%.1f')} deg, delay margin "
            f"{f(dm * 1e3 if isinstance(dm, float) and math.isfinite(dm) else dm, '%.3g')} ms"
            f" (crossover {f(wc, '%.3g')} rad/s)")
