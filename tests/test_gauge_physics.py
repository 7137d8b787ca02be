"""The ultrasonic thickness measurement end to end: the plant (its pipe is the specimen, one
source of truth for the wall) tells the gauge what the transducer sees, the gauge converts it
with its own velocity setting and rules. A braked arm pressing on the pipe, through the master.

No test compares a reading with the wall it was set from; readings are compared with each other
and with the wall only through the physics of fmus/plant/realism/ultrasound.h: the velocity
setting against the wall's real velocity, the sound-speed slope with temperature, Snell's law
and 1/cos for a tilted beam, the water path of a film or a gap, the echo amplitude rule.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from cosim_helpers import run_text

from fmus.plant import model as pm

PLANT_INPUTS = ("tau: 0.0, v_current_B: 0.0, v_turbulence_B: 0.0, turbulence_std: 0.0, "
                "turbulence_correlation_time: 1.0, turbulence_length_scale: 0.0, brake: true, "
                "qd_ref: 0.0, q_ref: 0.0")
SCENARIO = """
name: gauge_physics
stop_time: 1.0
step: 0.001
components:
  plant:
    fmu: plant
    parameters: {{{inputs}, pipe_material: {material}, pipe_pos_B: {pipe}, q0: {q0},
                 water_temperature: {kelvin}, ft_noise_std: 0.0}}
  gauge:
    fmu: gauge
    parameters: {{sound_velocity: {velocity}, settling_time: 0.2, measurement_interval: 0.1,
                 noise_std_mm: 0.0, noise_tilt_mm: 0.0, noise_force_mm: 0.0, resolution_mm: 1.0e-6,
                 force_min: {force_min}}}
connections:
  - plant.contact_normal_force -> gauge.contact_normal_force
  - plant.probe_tilt -> gauge.probe_tilt
  - plant.in_contact -> gauge.in_contact
  - plant.echo_time -> gauge.echo_time
  - plant.echo_amplitude -> gauge.echo_amplitude
record:
  variables: [gauge.thickness_mm, gauge.new_reading, gauge.valid, plant.echo_time,
              plant.echo_amplitude, plant.contact_normal_force, plant.probe_tilt, plant.in_contact]
"""
M = pm.load_model()
#: [sound velocity at 20 C, its temperature slope, density, loss factor] of each pipe material
PHYSICS = {k: np.r_[mat.sound_velocity, pm._numeric(M, f"pipe_physics:{k}")]
           for k, mat in pm.pipe_materials(M).items()}
WALL = {k: mat.thickness for k, mat in pm.pipe_materials(M).items()}
K_TABLE = {k: mat.stiffness for k, mat in pm.pipe_materials(M).items()}


def tip_of(q):
    d = mujoco.MjData(M)
    d.qpos[:] = q
    mujoco.mj_kinematics(M, d)
    return d.site_xpos[M.site(pm.TOOL_SITE).id].copy()


def measure(tmp_path, material=2, force=10.0, wrist=0.0, lift=0.0, kelvin=293.15, velocity=None,
            force_min=5.0):
    """The braked probe on the apex of the pipe, pressed with about `force` (by placing the pipe
    force / k into the tip), pitched by `wrist` (rad), or lifted by `lift` (m)."""
    q0 = pm.home_q0() + np.array([0, 0, 0, 0, wrist, 0])
    tip = tip_of(q0)
    depth = force / K_TABLE[material] - lift
    pipe = [float(tip[0]), 0.0, float(tip[2] + depth - pm.PIPE_RADIUS)]
    velocity = velocity or PHYSICS[material][0]
    tmp_path.mkdir(parents=True, exist_ok=True)
    rec, stats = run_text(tmp_path, SCENARIO.format(inputs=PLANT_INPUTS, material=material,
                                                    pipe=pipe, q0=[float(x) for x in q0], kelvin=kelvin,
                                                    velocity=velocity, force_min=force_min))
    assert stats.error is None, stats.error
    taken = rec["gauge.new_reading"] > 0.5
    last = -1
    return {"readings": rec["gauge.thickness_mm"][taken], "valid": rec["gauge.valid"][last],
            "echo": rec["plant.echo_time"][last], "amplitude": rec["plant.echo_amplitude"][last],
            "force": rec["plant.contact_normal_force"][last], "tilt": rec["plant.probe_tilt"][last],
            "contact": rec["plant.in_contact"][last]}


def water(kelvin):
    t = kelvin - 273.15
    return 1.402385e3 + t * (5.038813 + t * (-5.799136e-2 + t * (3.287156e-4 + t * (
        -1.398845e-6 + t * 2.787860e-9))))


def test_a_square_firm_press_reads_the_wall_through_the_gauges_velocity(tmp_path):
    """The reading is v_set t / 2: with the velocity the wall really has, the wall plus the
    film a 10 N press leaves; with a velocity setting 1 % high, 1 % more."""
    right = measure(tmp_path / "a")
    assert right["valid"] == 1.0 and len(right["readings"]) >= 5
    assert right["force"] == pytest.approx(10.0, rel=0.1) and right["tilt"] < 1e-3
    c_wall, c0 = PHYSICS[2][0], water(293.15)
    film = 5e-5 * math.exp(-right["force"] / 2.0)
    expect_mm = (WALL[2] + film * c_wall / c0) * 1e3
    assert right["readings"][-1] == pytest.approx(expect_mm, abs=1e-5)
    high = measure(tmp_path / "b", velocity=1.01 * c_wall)
    assert high["readings"][-1] / right["readings"][-1] == pytest.approx(1.01, rel=1e-6)


def test_pvc_read_with_the_handbook_velocity_is_off_by_the_velocity_ratio(tmp_path):
    """The specimen's PVC has 2380 m/s; a gauge set to the handbook's 2395 m/s reads 0.6 %
    thick: the error of an operator setting, not noise."""
    own = measure(tmp_path / "a", material=5)
    handbook = measure(tmp_path / "b", material=5, velocity=2395.0)
    assert handbook["readings"][-1] / own["readings"][-1] == pytest.approx(2395.0 / 2380.0, rel=1e-6)


@pytest.mark.parametrize("material", [2, 4])
def test_warmer_water_makes_a_thicker_reading_by_the_sound_speed_slope(tmp_path, material):
    """The gauge is set for 20 C; the pipe at 30 C is slower by its slope (m/s/K) and reads
    thicker by c(20 C) / c(30 C)."""
    c20, slope = PHYSICS[material][0], PHYSICS[material][1]
    cold = measure(tmp_path / "a", material=material)
    warm = measure(tmp_path / "b", material=material, kelvin=303.15)
    ratio = warm["readings"][-1] / cold["readings"][-1]
    assert ratio == pytest.approx(c20 / (c20 + 10.0 * slope), rel=2e-5)
    assert ratio > 1.0


def test_a_slightly_tilted_probe_reads_long_by_1_over_cos_and_a_tilted_one_not_at_all(tmp_path):
    square = measure(tmp_path / "a")
    small = measure(tmp_path / "b", wrist=0.006)
    assert small["valid"] == 1.0 and 0.004 < small["tilt"] < 0.008
    theta_t = math.asin(PHYSICS[2][0] / water(293.15) * math.sin(small["tilt"]))
    wall_path = small["echo"] - (square["echo"] - 2 * WALL[2] / PHYSICS[2][0])  # minus the film
    assert wall_path / (2 * WALL[2] / PHYSICS[2][0]) == pytest.approx(1 / math.cos(theta_t), rel=2e-3)
    assert small["readings"][-1] > square["readings"][-1]
    # 2 degrees: in contact, pressed, well inside the gauge's tilt_max (10 degrees), yet the
    # back-wall echo has left the beam: no reading
    tilted = measure(tmp_path / "c", wrist=0.035)
    assert tilted["contact"] == 1.0 and tilted["force"] > 5.0 and tilted["tilt"] < 0.1745
    assert tilted["amplitude"] < 0.25
    assert tilted["valid"] == 0.0 and len(tilted["readings"]) == 0


def test_a_lifted_probe_times_the_water_gap_and_gets_no_reading(tmp_path):
    square = measure(tmp_path / "a")
    lifted = measure(tmp_path / "b", force=0.0, lift=1e-3)
    assert lifted["contact"] == 0.0 and lifted["amplitude"] > 0.0
    # the echo is there, late by the water path: a gauge that read it would say 3.9 mm more
    gap = lifted["echo"] - square["echo"]
    assert gap * water(293.15) / 2 == pytest.approx(1e-3, rel=0.02)
    assert lifted["valid"] == 0.0 and len(lifted["readings"]) == 0


def test_a_light_press_is_refused_or_read_thick_through_the_film(tmp_path):
    light = measure(tmp_path / "a", force=2.0)
    assert light["contact"] == 1.0 and light["force"] < 5.0
    assert light["valid"] == 0.0 and len(light["readings"]) == 0  # below force_min
    accepting = measure(tmp_path / "b", force=2.0, force_min=1.0)
    firm = measure(tmp_path / "c")
    c_wall, c0 = PHYSICS[2][0], water(293.15)
    films = [5e-5 * math.exp(-f / 2.0) for f in (accepting["force"], firm["force"])]
    extra_mm = (films[0] - films[1]) * c_wall / c0 * 1e3
    assert accepting["readings"][-1] - firm["readings"][-1] == pytest.approx(extra_mm, rel=0.02)
    assert extra_mm > 0.02  # a wrong reading: 0.1 mm on a 2.8 mm wall
