"""The plant's variables added for the realistic preset: the preset, the switch of every realism
term, their parameters (defaults from realism_values.py, sources there and in README.md), the brake, the
flow's turbulence statistics, and the outputs the gauge and the tests read; then the motor-side
joint sensing (q_motor, qd_motor, motor_encoder_counts) for a servo closed on the motor encoders.

Appended after the variables of ``build.plant_interface`` so that the older value references do
not move.
"""

from __future__ import annotations

from ..model_description import EnumerationType, ScalarVariable, vector
import fmus.plant.realism_values as r

#: the preset, an FMI Enumeration: item name -> value
PRESET = EnumerationType.of("PlantPreset", [
    ("ideal", "the plant before the realism terms, bit for bit"),
    ("realistic", "every realism_* term that is true; each joint a servo drive (current, "
                  "velocity and position loops on the motor encoder), its rotor and a "
                  "catalogue harmonic drive"),
    ("torque_source", "the realistic plant before the servo drives, bit for bit: drives as "
                      "torque sources behind the command delay, springs of joint_stiffness")])
PRESETS = {i.name: i.value for i in PRESET.items}

#: realism terms: switch name -> what it adds (each is on only with preset = realistic)
TERMS = {
    "realism_encoder": "encoder quantisation: q by the output-side encoders (encoder_counts), "
                       "q_motor by the motor-side ones (motor_encoder_counts)",
    "realism_joint_sampling": "q and q_motor sampled every joint_sample_period with one sample "
                              "of delay, qd and qd_motor by filtered differentiation of the "
                              "samples, pose outputs computed from q and qd",
    "realism_command_delay": "tau (realistic: and qd_ref, q_ref) applied command_delay later",
    "realism_torque_loop": "the drive's torque (current) loop (torque_bandwidth, "
                           "torque_loop_order)",
    "realism_elasticity": "harmonic-drive compliance between motor and link (realistic: "
                          "gear_K1..K3, the rotor at the drive's rate; torque_source: "
                          "joint_stiffness and transmission_damping)",
    "realism_friction": "Stribeck friction (friction_*) instead of the MJCF's Coulomb "
                        "frictionloss and damping",
    "realism_ft_sampling": "F/T second-order anti-aliasing at ft_cutoff, sampled every "
                           "ft_sample_period, rounded to ft_resolution",
    "realism_ft_temperature": "F/T zero drift from the sensor temperature",
    "realism_shell_contact": "contact stiffness of the pipe wall (thin shell), the Hertz tip "
                             "and the probe holder in series, instead of the ring table",
    "realism_flow_coherence": "turbulence partially coherent along the arm",
    "realism_vortex_shedding": "vortex-shedding lift on the probe",
}


def _six(name, unit, values, desc, causality="parameter", type_="Real", **kw):
    return vector(name, 6, causality, list(values), unit=unit, description=desc, type=type_, **kw)


def _force_torque(name, values, desc):
    """A parameter 6-vector (fx fy fz in N, mx my mz in N.m)."""
    return [ScalarVariable(f"{name}[{i + 1}]", "parameter", start=values[i],
                           unit="N" if i < 3 else "N.m",
                           description=f"{desc} ({('fx', 'fy', 'fz', 'mx', 'my', 'mz')[i]})")
            for i in range(6)]


def realism_variables() -> list[ScalarVariable]:
    P = "parameter"
    v: list[ScalarVariable] = []
    # ---- inputs
    v.append(ScalarVariable("brake", "input", type="Boolean", start=False,
                            description="true: the brakes hold every joint where it is (joint "
                                        "velocities zero, gravity, buoyancy and drag taken by "
                                        "the brake torque); false: the drives move the arm"))
    v += vector("v_turbulence_B", 3, "input", 0.0, unit="m/s",
                description="turbulent part of v_current_B at the probe (the flow's reference "
                            "point), in {B}; used by realism_flow_coherence")
    v.append(ScalarVariable("turbulence_std", "input", start=0.0, unit="m/s",
                            description="standard deviation of the turbulence per axis (the "
                                        "flow's); used by realism_flow_coherence"))
    v.append(ScalarVariable("turbulence_correlation_time", "input", start=1.0, unit="s",
                            description="correlation time of the turbulence (the flow's), > 0"))
    v.append(ScalarVariable("turbulence_length_scale", "input", start=0.0, unit="m",
                            description="integral length scale L of the turbulence (the "
                                        "flow's): body b sees the probe's turbulence with "
                                        "correlation exp(-distance / L); 0: fully coherent"))
    # ---- outputs
    v += vector("tau_motor", 6, "output", unit="N.m",
                description="torque the drives apply at the joints (after delay, limit and "
                            "torque loop; ideal: the clamped tau)")
    v.append(ScalarVariable("echo_time", "output", unit="s",
                            description="round-trip time of the back-wall echo through the pipe "
                                        "wall along the probe's beam, plus the water gap when "
                                        "the probe is lifted (0 = no echo: no wall under the "
                                        "beam or beyond the critical angle)"))
    v.append(ScalarVariable("echo_amplitude", "output", unit="1",
                            description="back-wall echo amplitude relative to a square, seated "
                                        "probe (1): coupling, tilt and water gap losses"))
    # ---- preset and switches
    v.append(ScalarVariable("preset", P, type="Enumeration", start=PRESETS["ideal"],
                            declared_type=PRESET,
                            description="ideal (the plant before the realism terms, bit for "
                                        "bit) or realistic (every realism_* term that is true)"))
    for name, desc in TERMS.items():
        v.append(ScalarVariable(name, P, type="Boolean", start=True,
                                description=f"with preset = realistic: {desc}"))
    # ---- joint sensing
    v += _six("encoder_counts", None, [r.ENCODER_COUNTS] * 6, "encoder counts per revolution "
              "of the joint (output side); 0 = not quantised", type_="Integer", min=0,
              max=2**30)
    v.append(ScalarVariable("joint_sample_period", P, start=r.JOINT_SAMPLE_PERIOD, unit="s",
                            description="joint sensor sample period, a whole multiple of "
                                        "physics_dt"))
    v.append(ScalarVariable("velocity_filter_cutoff", P, start=r.VELOCITY_FILTER_CUTOFF,
                            unit="Hz", description="first-order low-pass of the differentiated "
                                                   "encoder position (0 = none)"))
    # ---- actuation
    v.append(ScalarVariable("command_delay", P, start=r.COMMAND_DELAY, unit="s",
                            description="transport delay of tau, a whole number of physics "
                                        "steps in [0, 0.005] s (0 = none)"))
    v.append(ScalarVariable("torque_loop_order", P, type="Integer", start=r.TORQUE_LOOP_ORDER,
                            min=1, max=2, description="1: first-order, 2: second-order torque "
                                                      "loop"))
    v += _six("torque_bandwidth", "Hz", r.TORQUE_BANDWIDTH, "torque-loop bandwidth (first "
              "order: cut-off; second order: natural frequency); 0 = instantaneous")
    v.append(ScalarVariable("torque_loop_damping", P, start=r.TORQUE_LOOP_DAMPING, unit="1",
                            description="damping ratio of the second-order torque loop"))
    v += _six("motor_inertia", "kg.m2", r.MOTOR_INERTIA, "rotor inertia reflected to the joint "
              "(motor side of the transmission spring)")
    v += _six("joint_stiffness", "N.m/rad", r.JOINT_STIFFNESS, "harmonic-drive torsional "
              "stiffness between motor and link")
    v += _six("transmission_damping", "N.m.s/rad", r.TRANSMISSION_DAMPING, "damping in "
              "parallel with the transmission spring")
    # ---- friction
    v += _six("friction_coulomb", "N.m", r.FRICTION_COULOMB, "Coulomb friction torque")
    v += _six("friction_breakaway", "N.m", r.FRICTION_BREAKAWAY, "breakaway (static) friction "
              "torque, >= friction_coulomb")
    v += _six("friction_stribeck_velocity", "rad/s", r.FRICTION_STRIBECK_VELOCITY,
              "Stribeck velocity of the friction curve (> 0)")
    v += _six("friction_viscous", "N.m.s/rad", r.FRICTION_VISCOUS, "viscous friction")
    # ---- F/T sensor
    v.append(ScalarVariable("ft_sample_period", P, start=r.FT_SAMPLE_PERIOD, unit="s",
                            description="F/T sample period, a whole multiple of physics_dt"))
    v += _force_torque("ft_resolution", r.FT_RESOLUTION, "F/T resolution: readings are rounded "
                       "to it (0 = not rounded)")
    v += _force_torque("ft_temp_drift_std", r.FT_TEMP_DRIFT_STD, "standard deviation of the "
                       "zero drift the sensor temperature causes")
    v.append(ScalarVariable("ft_temp_time_constant", P, start=r.FT_TEMP_TIME_CONSTANT, unit="s",
                            description="correlation time of the sensor temperature (> 0)"))
    # ---- the pipe specimen, the probe holder, the water
    v.append(ScalarVariable("pipe_wall_thickness", P, start=0.0, unit="m",
                            description="wall thickness of this specimen (the one source of "
                                        "truth for the echo and the shell stiffness); 0 = the "
                                        "material's nominal thickness"))
    v.append(ScalarVariable("probe_holder_stiffness", P, start=r.PROBE_HOLDER_STIFFNESS,
                            unit="N/m", description="axial stiffness of the probe's elastomer "
                                                    "mount (realism_shell_contact)"))
    v.append(ScalarVariable("probe_holder_loss_factor", P, start=r.PROBE_HOLDER_LOSS_FACTOR,
                            unit="1", description="loss factor of the probe's elastomer mount"))
    v.append(ScalarVariable("water_temperature", P, start=r.WATER_TEMPERATURE, unit="K",
                            description="temperature of the water and the immersed pipe (sound "
                                        "velocities)"))
    # ---- motor-side joint sensing (appended last: the value references above keep theirs)
    v += vector("q_motor", 6, "output", unit="rad",
                description="motor-side encoder reading: the rotor angle referred to the joint "
                            "(motor angle / gear ratio), sensed as q is (realism_encoder: "
                            "motor_encoder_counts; realism_joint_sampling: the same sampling "
                            "and delay); without realism_elasticity the rotor turns with the "
                            "link (rigid joint)")
    v += vector("qd_motor", 6, "output", unit="rad/s",
                description="motor-side velocity: the rotor speed referred to the joint, sensed "
                            "as qd is (filtered difference of the samples with "
                            "realism_joint_sampling)")
    v += _six("motor_encoder_counts", None, [r.MOTOR_ENCODER_COUNTS] * 6, "motor-side encoder "
              "counts per revolution of the joint: the motor encoder's counts per motor "
              "revolution times the gear ratio; 0 = not quantised", type_="Integer", min=0,
              max=2**30)
    v += servo_drive_variables()
    return v


#: realism terms of the servo drives (appended: the value references above keep theirs)
SERVO_TERMS = {
    "realism_motor_friction": "the gear's no-load running friction on the motor side "
                              "(motor_friction_coulomb, motor_friction_viscous)",
    "realism_gear_hysteresis": "the gear's hysteresis (gear_hysteresis_loss)",
}

#: realism terms of the contact (declared last: the value references before them keep theirs)
CONTACT_TERMS = {
    "realism_spring_damper_contact": "the probe-pipe contact as the pipe's spring-damper: "
                                     "MuJoCo impedance contact_impedance (its friction's kept "
                                     "at 0.9 through impratio) instead of the ideal plant's 0.9",
}

#: the drive's command mode (CiA 402 cyclic synchronous modes; ros2_control interfaces)
DRIVE_MODE = EnumerationType.of("DriveMode", [
    ("torque", "CST / effort: the drive closes its current loop on tau"),
    ("velocity", "CSV / velocity: the drive's velocity PI on the motor encoder tracks qd_ref, "
                 "tau is added as torque offset"),
    ("position", "CSP / position: the drive's position loop on the motor encoder tracks q_ref "
                 "with qd_ref as velocity offset and tau as torque offset")], first=1)
DRIVE_MODES = {i.name: i.value for i in DRIVE_MODE.items}


def servo_drive_variables() -> list[ScalarVariable]:
    """The servo drives of the realistic preset (README "Servo drives"; values in realism_values.py)."""
    P = "parameter"
    v: list[ScalarVariable] = []
    v += vector("qd_ref", 6, "input", 0.0, unit="rad/s",
                description="joint velocity reference of the drives (drive_mode velocity, "
                            "position: velocity offset), through the command delay")
    v += vector("q_ref", 6, "input", 0.0, unit="rad",
                description="joint position reference of the drives (drive_mode position), "
                            "through the command delay")
    v += vector("tau_joint", 6, "output", unit="N.m",
                description="torque the transmission applies to the link (the gear's: elastic, "
                            "hysteresis and damping; rigid joints: tau_motor), true")
    v += vector("p_ee_true_B", 3, "output", unit="m",
                description="tool-tip position in {B} from the true joint angles (physics), "
                            "for evaluation; p_ee_B is what the encoders give")
    for name, desc in SERVO_TERMS.items():
        v.append(ScalarVariable(name, P, type="Boolean", start=True,
                                description=f"with preset = realistic: {desc}"))
    v.append(ScalarVariable("drive_mode", P, type="Enumeration", start=DRIVE_MODES["velocity"],
                            declared_type=DRIVE_MODE,
                            description="preset realistic: the drives' command mode (CiA 402 "
                                        "CST / CSV / CSP)"))
    v.append(ScalarVariable("drive_period", P, start=r.DRIVE_PERIOD, unit="s",
                            description="period of the drives' loops and of the rotor's "
                                        "integration; physics_dt must be a whole multiple"))
    v += _six("drive_velocity_gain", "N.m.s/rad", r.DRIVE_VELOCITY_GAIN, "velocity-loop "
              "proportional gain at the joint (torque per rad/s of speed error)")
    v += _six("drive_velocity_integral_time", "s", r.DRIVE_VELOCITY_INTEGRAL_TIME,
              "velocity-loop integral time Tn (0 = no integral)")
    v += _six("drive_position_gain", "1/s", r.DRIVE_POSITION_GAIN, "position-loop gain "
              "(drive_mode position): speed per rad of position error")
    v.append(ScalarVariable("drive_velocity_filter_cutoff", P,
                            start=r.DRIVE_VELOCITY_FILTER_CUTOFF, unit="Hz",
                            description="first-order low-pass of the motor encoder's difference "
                                        "in the drive (0 = none)"))
    for k in ("K1", "K2", "K3"):
        v += _six(f"gear_{k}", "N.m/rad", getattr(r, f"GEAR_{k}"), f"harmonic drive's torsional "
                  f"stiffness {k} (catalogue; sizes {', '.join(map(str, r.GEAR_SIZE))})")
    v += _six("gear_T1", "N.m", r.GEAR_T1, "limit torque between K1 and K2")
    v += _six("gear_T2", "N.m", r.GEAR_T2, "limit torque between K2 and K3")
    v += _six("gear_hysteresis_loss", "rad", [r.GEAR_HYSTERESIS_LOSS] * 6, "width of the "
              "torque-angle loop at zero torque")
    v += _six("gear_damping", "N.m.s/rad", r.GEAR_DAMPING, "viscous damping across the gear "
              "(not in the catalogue: 0)")
    v += _six("motor_friction_coulomb", "N.m", r.MOTOR_FRICTION_COULOMB, "no-load running "
              "torque on the motor side at zero speed, referred to the joint")
    v += _six("motor_friction_viscous", "N.m.s/rad", r.MOTOR_FRICTION_VISCOUS, "speed-dependent "
              "no-load running torque on the motor side, referred to the joint")
    return v
