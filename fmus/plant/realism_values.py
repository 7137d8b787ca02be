"""The realistic plant's parameter values, each with where it comes from (fmus/plant/README.md,
"The realistic preset", says the same in prose).

Joint order j1..j6; every value at the joint (output) side, SI: N.m, rad, s. These are the
defaults of the FMU parameters that the realistic preset uses; the ideal preset ignores them.
"""

from __future__ import annotations

import math

import fmus.plant.contact_model as contact_model

#: motor torque limits of manipulator.xml (ctrlrange), N.m
TORQUE_LIMIT = (100.0, 150.0, 80.0, 30.0, 30.0, 15.0)
#: rotor + wave-generator inertia reflected to the joint (the MJCF armature), kg.m2
MOTOR_INERTIA = (0.30, 0.30, 0.30, 0.05, 0.05, 0.05)

# ---- reference drive: an identified harmonic-drive joint -------------------------------------
# Compliant Joint Toolbox (Malzahn, Roozing; IIT; github.com/geez0x1/CompliantJointToolbox),
# parameter set B11 of the WALK-MAN joint: brushless motor, harmonic drive N = 100, peak current
# 80 A x k_t 0.0445 N.m/A x N = 356 N.m at the output, "partially obtained from experimental
# identification". Its gearbox stiffness 31e3 N.m/rad, Coulomb friction 3.39 / 3.56 N.m (+/-),
# stiction 1.8 N.m with a Stribeck velocity of 0.01 rad/s, viscous friction 12.20 / 12.07
# N.m.s/rad. Harmonic-drive stiffness and friction grow with the gear size, which is chosen by
# torque, so each of our joints gets the reference values scaled by its torque limit / 356 N.m
# (an assumption, stated in the README). The stiction value is below the Coulomb value, so it is
# read as the excess of the breakaway torque over the Coulomb torque.
REFERENCE_PEAK_TORQUE = 80.0 * 0.0445 * 100.0  # N.m
REFERENCE_STIFFNESS = 31e3  # N.m/rad
REFERENCE_COULOMB = 0.5 * (3.3897 + 3.5562)  # N.m
REFERENCE_STICTION_EXCESS = 1.8  # N.m
REFERENCE_STRIBECK_VELOCITY = 0.01  # rad/s
REFERENCE_VISCOUS = 0.5 * (12.1997 + 12.0650)  # N.m.s/rad
#: damping ratio of the motor against the transmission spring (link held): harmonic-drive
#: catalogs give hysteresis loss, not damping; a loss of the order of 20 % of the stored energy
#: per cycle is a damping ratio of about 0.1 (assumed; CJT's unidentified internal damping of
#: the reference joint, 252 N.m.s/rad, would be 5-20x more)
TRANSMISSION_DAMPING_RATIO = 0.1


def _scaled(value: float) -> tuple[float, ...]:
    return tuple(value * t / REFERENCE_PEAK_TORQUE for t in TORQUE_LIMIT)


JOINT_STIFFNESS = _scaled(REFERENCE_STIFFNESS)
FRICTION_COULOMB = _scaled(REFERENCE_COULOMB)
FRICTION_BREAKAWAY = _scaled(REFERENCE_COULOMB + REFERENCE_STICTION_EXCESS)
FRICTION_VISCOUS = _scaled(REFERENCE_VISCOUS)
FRICTION_STRIBECK_VELOCITY = (REFERENCE_STRIBECK_VELOCITY,) * 6
TRANSMISSION_DAMPING = tuple(2.0 * TRANSMISSION_DAMPING_RATIO * math.sqrt(k * j)
                             for k, j in zip(JOINT_STIFFNESS, MOTOR_INERTIA))

# ---- joint sensing ---------------------------------------------------------------------------
#: output-side absolute encoders of 19 bits per revolution: the resolution that a repeatability
#: of +-0.05 mm at the 1.08 m reach (the paper's arm, Sec. V-A) needs (2 pi / 2^19 = 1.2e-5 rad,
#: 13 um at the tip); off-axis absolute encoders of this class (e.g. RLS AksIM-2) come in 17-20 bits
ENCODER_COUNTS = 2**19
#: motor-side encoders (q_motor): harmonic-drive servo actuators carry the encoder on the motor
#: shaft, behind the gear, so that a count at the joint is the encoder's count / gear ratio.
#: Harmonic Drive LLC, FHA-C mini series manual (FHA-8C/11C/14C), ch. 1 "Encoder resolution":
#: a 17-bit absolute motor encoder (131,072 pulses per motor revolution) and reduction ratios
#: 30, 50 and 100, i.e. 3,932,160 / 6,553,600 / 13,107,200 pulses per output revolution. Our
#: reference joint (WALK-MAN, below) has N = 100, so 2^17 x 100 (4.8e-7 rad, 0.5 um at the
#: 1.08 m reach: 25x finer than the output side's 19 bits)
MOTOR_ENCODER_BITS = 17
GEAR_RATIO = 100
MOTOR_ENCODER_COUNTS = 2**MOTOR_ENCODER_BITS * GEAR_RATIO
JOINT_SAMPLE_PERIOD = 0.001  # s: the joint loop of the paper's 1 kHz control
VELOCITY_FILTER_CUTOFF = 100.0  # Hz, first-order low-pass on the encoder difference (assumed)

# ---- actuation -------------------------------------------------------------------------------
#: the drive's current loop: second order, 1 kHz, damping 0.7 (assumed: the bandwidth class of
#: PWM servo drives; the motor's own L/R is 1.6 ms for the reference joint's 0.0885 ohm, 140 uH)
TORQUE_LOOP_ORDER = 2
TORQUE_BANDWIDTH = (1000.0,) * 6  # Hz
TORQUE_LOOP_DAMPING = 0.7
#: command transport delay: the torque computed at t is applied from t + 2 ms (two 1 kHz
#: samples: the ROS 2 controller to the drives through the tether bus; assumed, within the
#: 1-4 ms the loop analysis considers)
COMMAND_DELAY = 0.002  # s

# ---- F/T sensor ------------------------------------------------------------------------------
#: the M3714BP's datasheet is not at hand: resolution of a strain-gauge sensor of its class and
#: size (ATI Gamma SI-130-10: 1/40 N for fx, fy, 1/20 N for fz, 1/800 N.m for the torques)
FT_RESOLUTION = (1 / 40, 1 / 40, 1 / 20, 1 / 800, 1 / 800, 1 / 800)
FT_SAMPLE_PERIOD = 0.001  # s, 1 kHz acquisition (assumed; the control rate)
#: temperature drift of the zero: 0.05 % of full scale per 10 K (a strain-gauge load cell's
#: "temperature effect on zero", e.g. the FRB force ring data sheet) with full scales 400 N and
#: 12 N.m, driven by a sensor temperature that wanders with a standard deviation of 0.5 K and a
#: correlation time of 300 s (assumed: a sensor in water, its electronics warming)
FT_TEMP_STD = 0.5  # K
FT_TEMP_DRIFT_STD = tuple(0.0005 / 10.0 * fs * FT_TEMP_STD for fs in (400.0,) * 3 + (12.0,) * 3)
FT_TEMP_TIME_CONSTANT = 300.0  # s

# ---- contact ---------------------------------------------------------------------------------
PROBE_HOLDER_STIFFNESS = contact_model.holder_stiffness()  # N/m, NBR 70 ring (contact_model.py)
PROBE_HOLDER_LOSS_FACTOR = contact_model.HOLDER_LOSS_FACTOR

WATER_TEMPERATURE = 293.15  # K (20 C), the temperature of the handbook sound velocities

# ---- servo drives of the realistic preset (README "Servo drives") ----------------------------
# Gears: Harmonic Drive CSF/CSG cup-type gears of ratio 100, the gears of Harmonic Drive AG's
# CHA servo actuators. Source of every number: "AC Servo Actuators CHA, Engineering Data",
# Harmonic Drive AG, document 1018854 12/2015 V01 ("CHA manual"): Table 50.3 (limit torques T1,
# T2; torsional stiffness K1, K2, K3 for ratio > 50) and 50.1 (hysteresis loss < 1 arcmin for
# ratio > 50); the actuator tables 12.1 (CHA-14A-E), 20.1 (CHA-17A-E), 34.1 (CHA-20A), 36.1
# (CHA-25A) for the maximum output torque at ratio 100 and the no-load current I_NLS, the no-load
# running current constant K_INL (at 30 C) and the torque constant at the output k_Tout.
GEAR_RATIO_SERVO = 100
#: size -> catalogue row (N.m, N.m/rad; I_NLS A, K_INL A/rpm of output speed, k_Tout N.m/A)
GEAR_CATALOGUE = {
    14: {"T1": 2.0, "T2": 6.9, "K1": 4.7e3, "K2": 6.1e3, "K3": 7.1e3, "T_max": 28.0,
         "I_NLS": 0.8, "K_INL": 15.2e-3, "k_Tout": 3.5},
    17: {"T1": 3.9, "T2": 12.0, "K1": 10e3, "K2": 14e3, "K3": 16e3, "T_max": 54.0,
         "I_NLS": 0.6, "K_INL": 15.4e-3, "k_Tout": 6.5},
    20: {"T1": 7.0, "T2": 25.0, "K1": 16e3, "K2": 25e3, "K3": 29e3, "T_max": 82.0,
         "I_NLS": 0.14, "K_INL": 8e-3, "k_Tout": 33.4},
    25: {"T1": 14.0, "T2": 48.0, "K1": 31e3, "K2": 50e3, "K3": 57e3, "T_max": 157.0,
         "I_NLS": 0.15, "K_INL": 12e-3, "k_Tout": 53.1},
}
#: hysteresis loss of every size at ratio > 50 (CHA manual Table 50.1: "< 1 arcmin"; the bound)
GEAR_HYSTERESIS_LOSS = math.radians(1.0 / 60.0)  # rad


def gear_size_for(torque: float) -> int:
    """The smallest catalogue size whose maximum output torque at ratio 100 carries the joint's
    motor torque limit (the sizing rule; nothing else chooses the size)."""
    for size in sorted(GEAR_CATALOGUE):
        if GEAR_CATALOGUE[size]["T_max"] >= torque:
            return size
    raise ValueError(f"no catalogue gear carries {torque} N.m")


#: j1..j6: CSF-25, -25, -20, -17, -17, -14
GEAR_SIZE = tuple(gear_size_for(t) for t in TORQUE_LIMIT)
_ROWS = [GEAR_CATALOGUE[s] for s in GEAR_SIZE]
GEAR_K1 = tuple(r["K1"] for r in _ROWS)
GEAR_K2 = tuple(r["K2"] for r in _ROWS)
GEAR_K3 = tuple(r["K3"] for r in _ROWS)
GEAR_T1 = tuple(r["T1"] for r in _ROWS)
GEAR_T2 = tuple(r["T2"] for r in _ROWS)
#: the catalogue gives no viscous damping of the gear: its losses are the hysteresis
GEAR_DAMPING = (0.0,) * 6
#: the no-load running torque on the motor side, referred to the joint: k_Tout (I_NLS + K_INL n)
#: with n in rpm at the output; the constant part as Coulomb friction, the slope as viscous
MOTOR_FRICTION_COULOMB = tuple(r["k_Tout"] * r["I_NLS"] for r in _ROWS)  # N.m
MOTOR_FRICTION_VISCOUS = tuple(r["k_Tout"] * r["K_INL"] * 60.0 / (2.0 * math.pi)
                               for r in _ROWS)  # N.m.s/rad

# The drive: a servo drive of the Beckhoff AX8000 class on EtherCAT. Its object dictionary
# (Beckhoff Information System, "AX8xxx | Axis module - Object dictionary") gives the velocity
# controller's cycle time 62.5 us (objects 0x3142:03 and 0x30C3:02, default 62500 ns); the
# current (torque) controller runs at the same 16 kHz (AMP8000 object 0x3243:09, 62.5 us;
# AX5000 IDN P-0-0002, current control cycle 62.5 us). The loops below run at that period.
DRIVE_PERIOD = 62.5e-6  # s
#: velocity-loop tuning as a drive's commissioning sets it on the motor's own inertia: a
#: bandwidth of 100 Hz (assumed: a tenth of the 1 kHz current loop, the usual cascade ratio),
#: Kv = 2 pi f J_m, and the integral time of the symmetric optimum Tn = 4 / (2 pi f)
DRIVE_VELOCITY_BANDWIDTH = 100.0  # Hz
DRIVE_VELOCITY_GAIN = tuple(2.0 * math.pi * DRIVE_VELOCITY_BANDWIDTH * j for j in MOTOR_INERTIA)
DRIVE_VELOCITY_INTEGRAL_TIME = (4.0 / (2.0 * math.pi * DRIVE_VELOCITY_BANDWIDTH),) * 6  # s
#: position loop (CSP only): a quarter of the velocity loop's bandwidth (assumed), 1/s
DRIVE_POSITION_GAIN = (2.0 * math.pi * DRIVE_VELOCITY_BANDWIDTH / 4.0,) * 6
#: first-order filter of the motor encoder's difference (assumed): a tenth of the drive rate
DRIVE_VELOCITY_FILTER_CUTOFF = 1000.0  # Hz
