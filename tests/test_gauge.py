"""The ultrasonic thickness gauge FMU (build/fmus/gauge.fmu), driven with fmpy directly and fed
synthetic contact inputs (the plant's contact_normal_force, probe_tilt, in_contact) and the echo
a square, seated probe gets from a wall of thickness d and sound velocity v: echo_time = 2 d / v,
echo_amplitude = 1 (the gauge's own arithmetic; the plant's echo physics and the readings it
leads to are in test_gauge_physics.py).

Checks: readings of the paper's five pipes within 0.05 mm when pressing steadily; no reading
when tilted, barely touching, out of contact, unsettled or shaking; one reading per measurement
interval; quantisation; the noise model's growth with tilt and force fluctuation; refusal of
invalid parameters. The FMI contract (validation, no feedthrough, determinism, FMU state with
its random stream, Reset, non-finite values, step multiples, a run in plain fmpy) is
tests/test_fmu_contract.py's.
"""

from __future__ import annotations

import numpy as np
import pytest
from fmpy.fmi1 import FMICallException

from fmu_driver import FmuDriver

INPUTS = ["contact_normal_force", "probe_tilt", "in_contact", "echo_time", "echo_amplitude"]
OUTPUTS = ["thickness_mm", "valid", "new_reading", "n_valid", "settled", "time_of_flight"]
#: the paper's pipes (Sec. V-A): material velocity (m/s) and nominal wall (mm)
PIPES = [(5740.0, 1.8), (5740.0, 2.8), (5740.0, 3.8), (2395.0, 6.0), (2395.0, 9.0)]
H = 0.01  # communication step of the tests: 10 samples of the default T_s = 1 ms


@pytest.fixture(scope="module")
def gauge(built_fmus):
    return built_fmus["gauge"]


class Gauge(FmuDriver):
    """One gauge instance stepped by H with the contact inputs of each step. ``wall`` (mm) is
    the wall whose echo it gets, through a wall velocity equal to the gauge's
    ``sound_velocity``."""

    def __init__(self, path, wall=2.8, **params):
        velocity = params.get("sound_velocity", 5740.0) or 5740.0  # (0: a refused setting)
        self.echo = 2.0 * wall * 1e-3 / velocity
        super().__init__(path, params, step=H)

    def press(self, force, tilt, contact) -> dict[str, np.ndarray]:
        """One communication step of H per element of the (broadcast) input arrays; returns
        each output after each step."""
        u = np.column_stack(np.broadcast_arrays(*(np.atleast_1d(np.asarray(a, float))
                                                  for a in (force, tilt, contact, self.echo,
                                                            1.0))))
        out = self.run(len(u), OUTPUTS, INPUTS, u)
        return {n: out[:, i] for i, n in enumerate(OUTPUTS)}


def readings(out) -> np.ndarray:
    return out["thickness_mm"][out["new_reading"] == 1.0]


def steady_press(seconds, force=10.0, force_noise=0.05, tilt=0.01, seed=0):
    """A steady press: force with small white fluctuations, a small tilt, in contact."""
    n = int(round(seconds / H))
    rng = np.random.default_rng(seed)
    return force + force_noise * rng.standard_normal(n), np.full(n, tilt), np.ones(n)


def released(seconds):
    n = int(round(seconds / H))
    return np.zeros(n), np.zeros(n), np.zeros(n)


def concat(*phases):
    return tuple(np.concatenate(parts) for parts in zip(*phases))


# ---- interface -----------------------------------------------------------------------------

def test_interface_and_no_direct_feedthrough(gauge):
    md = FmuDriver(gauge, initialize=False).md
    by_name = {v.name: v for v in md.modelVariables}
    assert [v.name for v in md.modelVariables if v.causality == "input"] == INPUTS
    assert {u.variable.name for u in md.outputs} == set(OUTPUTS)
    # outputs change only in doStep from the inputs held over the step: no feedthrough
    assert all(not u.dependencies for u in md.outputs)
    assert by_name["thickness_mm"].unit == "mm" and by_name["echo_time"].unit == "s"
    assert "wall_thickness_mm" not in by_name  # the wall is the plant's
    assert by_name["contact_normal_force"].unit == "N" and by_name["probe_tilt"].unit == "rad"
    assert by_name["sound_velocity"].unit == "m/s"


def test_a_reading_after_one_step_with_no_settling(gauge):
    g = Gauge(gauge, settling_time=0.0)
    g.set_many(dict(zip(INPUTS, [10.0, 0.0, 1.0, g.echo, 1.0])))
    assert g.get("n_valid") == 0.0 and g.get("settled") == 0.0  # nothing before a step
    g.press(10.0, 0.0, 1.0)
    assert g.get("n_valid") == 1.0
    g.close()


# ---- readings ------------------------------------------------------------------------------

@pytest.mark.parametrize("velocity, wall", PIPES)
def test_reads_each_pipe_within_0_05_mm(gauge, velocity, wall):
    g = Gauge(gauge, sound_velocity=velocity, wall=wall, measurement_interval=0.25,
              seed=int(wall * 10))
    out = g.press(*concat(released(1.0), steady_press(10.0, seed=int(wall))))
    r = readings(out)
    # settled 0.5 s after touching at t = 1 s, then every 0.25 s up to t = 11 s
    assert len(r) == 39 and out["n_valid"][-1] == 39
    assert np.max(np.abs(r - wall)) <= 0.05 + 1e-9
    assert abs(np.mean(r) - wall) < 0.01
    assert out["time_of_flight"][-1] == pytest.approx(2 * wall * 1e-3 / velocity, rel=1e-12)
    first = np.flatnonzero(out["new_reading"])[0]
    assert (first + 1) * H == pytest.approx(1.5)
    g.close()


def test_calibration_error_and_zero_offset_bias_the_reading(gauge):
    g = Gauge(gauge, wall=6.0, sound_velocity=2395.0, noise_std_mm=0.0,
              noise_tilt_mm=0.0, noise_force_mm=0.0, velocity_calibration_error=0.01,
              zero_offset_mm=0.02, settling_time=0.1)
    r = readings(g.press(*steady_press(1.0)))
    assert r[0] == pytest.approx(6.0 * 1.01 + 0.02, abs=1e-9)  # v_cal t / 2 + offset = 6.08
    g.close()


@pytest.mark.parametrize("case, inputs", [
    ("tilted beyond tilt_max", steady_press(5.0, tilt=0.2)),
    ("tilted the other way", steady_press(5.0, tilt=-0.2)),
    ("barely touching", steady_press(5.0, force=2.0)),
    ("force but no contact flag", (np.full(500, 10.0), np.zeros(500), np.zeros(500))),
    ("touching shorter than the settling time",
     concat(*[concat(steady_press(0.4), released(0.2)) for _ in range(8)])),
    ("force shaking +-5 N at 2 Hz",
     (10.0 + 5.0 * np.sin(2 * np.pi * 2.0 * H * np.arange(500)), np.zeros(500), np.ones(500))),
])
def test_no_reading_without_a_steady_square_firm_contact(gauge, case, inputs):
    g = Gauge(gauge)
    out = g.press(*inputs)
    assert out["n_valid"][-1] == 0, case
    assert not out["valid"].any() and not out["new_reading"].any()
    g.close()


def test_a_reading_once_settled(gauge):
    g = Gauge(gauge, settling_time=0.5)
    out = g.press(*steady_press(0.49))
    assert out["n_valid"][-1] == 0 and not out["settled"].any()
    out = g.press(*steady_press(0.02))  # 0.51 s of contact in a row
    assert out["n_valid"][-1] == 1 and out["settled"][-1] == 1.0
    g.close()


def test_count_increments_once_per_measurement_interval(gauge):
    g = Gauge(gauge, settling_time=0.5, measurement_interval=3.0)
    out = g.press(*steady_press(10.0))
    steps = np.flatnonzero(np.diff(np.concatenate([[0.0], out["n_valid"]])))
    assert np.allclose((steps + 1) * H, [0.5, 3.5, 6.5, 9.5])
    assert np.array_equal(np.flatnonzero(out["new_reading"]), steps)
    assert out["n_valid"][-1] == 4
    g.close()


def test_valid_holds_while_in_contact_and_the_reading_is_kept(gauge):
    g = Gauge(gauge, measurement_interval=3.0)
    press = g.press(*steady_press(2.0))
    first = np.flatnonzero(press["new_reading"])[0]
    assert not press["valid"][:first].any() and press["valid"][first:].all()
    lifted = g.press(*released(1.0))
    assert not lifted["valid"].any() and not lifted["settled"].any()
    assert np.all(lifted["thickness_mm"] == press["thickness_mm"][-1])  # last reading kept
    again = g.press(*steady_press(1.0))  # re-settles; 3 s since the last reading: reads again
    assert again["n_valid"][-1] == 2
    g.close()


def test_readings_are_quantised(gauge):
    g = Gauge(gauge, measurement_interval=0.0, wall=3.8)
    r = readings(g.press(*steady_press(2.0)))
    assert len(r) > 100 and len(np.unique(r)) > 2
    assert np.max(np.abs(r * 100 - np.round(r * 100))) < 1e-9
    g.close()
    g = Gauge(gauge, measurement_interval=0.0, wall=3.8, resolution_mm=0.1)
    r = readings(g.press(*steady_press(2.0)))
    assert np.max(np.abs(r * 10 - np.round(r * 10))) < 1e-9
    g.close()


def test_noise_grows_with_tilt_and_force_fluctuation(gauge):
    """sigma = noise_std + noise_tilt |tilt| / tilt_max + noise_force std(F) / force_std_max."""
    def spread(**press):
        g = Gauge(gauge, measurement_interval=0.0, wall=9.0, sound_velocity=2395.0,
                  seed=4)
        out = g.press(*steady_press(6.0, **press))
        g.close()
        # a reading every 1 ms sample; the last of each 10 ms step is seen
        assert out["n_valid"][-1] > 5000
        r = readings(out)
        return len(r), np.std(r), np.mean(r)

    n0, s0, m0 = spread(force_noise=0.0, tilt=0.0)
    n1, s1, m1 = spread(force_noise=0.0, tilt=0.15)
    n2, s2, m2 = spread(force_noise=0.8, tilt=0.0)
    assert min(n0, n1, n2) > 500
    q = 0.01 ** 2 / 12  # rounding adds variance
    assert s0 == pytest.approx(np.sqrt(0.01 ** 2 + q), rel=0.1)
    assert s1 == pytest.approx(np.sqrt((0.01 + 0.03 * 0.15 / 0.1745) ** 2 + q), rel=0.1)
    assert 1.5 * s0 < s2 < 0.01 + 0.03 * 1.5 / 1.5  # fluctuation 0.8 N < force_std_max
    assert all(abs(m - 9.0) < 0.005 for m in (m0, m1, m2))  # unbiased


# ---- refusals ----------------------------------------------------------------------------

@pytest.mark.parametrize("name, value", [("tilt_max", 0.0), ("amplitude_min", -1.0),
                                         ("sound_velocity", 0.0), ("resolution_mm", 0.0),
                                         ("force_std_max", 0.0), ("T_s", -0.001)])
def test_invalid_parameters_refused_at_initialization(gauge, name, value):
    g = FmuDriver(gauge, {name: value}, initialize=False)
    with pytest.raises(FMICallException):
        g.start()
    assert any(name in m for m in g.messages)
    g.close()
