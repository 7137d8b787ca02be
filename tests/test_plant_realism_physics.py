"""The plant's realism formulas in isolation (fmus/plant/realism/*.h), compiled into a small
library with the project's compiler: each against an independent computation of the physics
it stands for (the Python reference of contact_model.py, closed forms, statistics)."""

from __future__ import annotations

import ctypes
import math
import subprocess

import numpy as np
import pytest
from scipy import signal

from fmus.packing import CC
from fmus.paths import C_DIR
from fmus.plant import contact_model as cm
from fmus.plant import model as pm
from fmus.plant.build import HERE as PLANT_DIR

WRAPPERS = r"""
#include <stdint.h>
#include "fmu_rng.h"
#include "realism/contact_stiffness.h"
#include "realism/drive.h"
#include "realism/flow_fluctuations.h"
#include "realism/ft_sensor.h"
#include "realism/ultrasound.h"

double w_shell(double e, double nu, double t, double r, double len) {
    return shell_point_stiffness(e, nu, t, r, len);
}
double w_hertz(double e, double nu) { return hertz_stiffness(e, nu); }
double w_water(double kelvin) { return water_sound_speed(kelvin); }
void w_echo(const double probe[5], double wall, double c_wall, double rho_wall, double kelvin,
            double tilt, double gap, double force, double out[2]) {
    UltrasonicProbe p = {probe[0], probe[1], probe[2], probe[3], probe[4]};
    ultrasonic_echo(&p, wall, c_wall, rho_wall, kelvin, tilt, gap, force, &out[0], &out[1]);
}
/* the torque the drive of joint 0 gives, per physics step, for a command stepping from 0 to u */
void w_drive_step(double f, int order, double zeta, double dt, int delay, double u, int n,
                  double *out) {
    static DriveState s;
    DriveCoef c = {0};
    double zero[6] = {0}, cmd[6] = {u, 0, 0, 0, 0, 0}, tau[6];
    for (int i = 0; i < 6; i++) { c.lo[i] = -100.0; c.hi[i] = 100.0; drive_setup(&c, i, f, order, zeta, dt); }
    c.delay = delay;
    drive_prefill(&s, zero);
    for (int k = 0; k < n; k++) { drive_step(&s, &c, cmd, tau); out[k] = tau[0]; }
}
/* n samples of (probe turbulence, body turbulence), both Gauss-Markov(sigma, tau), correlation rho */
void w_coherent(double rho, double sigma, double tau, double dt, int n, int seed, double *out) {
    FmuRng g;
    fmu_rng_seed(&g, seed, 0);
    double a = exp(-dt / tau), ref = sigma * fmu_rng_normal(&g) , xi[3] = {fmu_rng_normal(&g), 0, 0};
    for (int k = 0; k < n; k++) {
        double vc[3] = {0.5 + ref, 0, 0}, vt[3] = {ref, 0, 0}, vb[3];
        body_current(vc, vt, rho, sigma, xi, vb);
        out[2 * k] = vc[0] - 0.5;
        out[2 * k + 1] = vb[0] - 0.5;
        ref = sigma * gauss_markov_step(ref / sigma, a, fmu_rng_normal(&g));
        xi[0] = gauss_markov_step(xi[0], a, fmu_rng_normal(&g));
    }
}
/* lift (N) on a cylinder of axis z in a flow `speed` along -y, n steps of dt */
void w_shedding(const double sh[5], double speed, double dt, int n, int seed, double *out) {
    Shedding s = {sh[0], sh[1], sh[2], sh[3], sh[4]};
    FmuRng g;
    fmu_rng_seed(&g, seed, 0);
    double axis[3] = {0, 0, 1}, v_rel[3] = {0, speed, 0}, phase = 0.0, lift[3];
    for (int k = 0; k < n; k++) {
        shedding_lift(&s, 1000.0, axis, v_rel, dt, fmu_rng_normal(&g), &phase, lift);
        out[3 * k] = lift[0]; out[3 * k + 1] = lift[1]; out[3 * k + 2] = lift[2];
    }
}
/* the F/T anti-aliasing filter's response to x (settled on x[0]) */
void w_ft_filter(double fc, double dt, int n, const double *x, double *y) {
    FtSensor s;
    FtSensorCoef c;
    ft_setup(&c, fc, dt, 1.0);
    double w[6] = {x[0], 0, 0, 0, 0, 0};
    ft_settle(&s, &c, w);
    for (int k = 0; k < n; k++) y[k] = ft_filter(&s, &c, 0, x[k]);
}
"""

D = ctypes.c_double
P = ctypes.POINTER(ctypes.c_double)


@pytest.fixture(scope="module")
def lib(tmp_path_factory):
    folder = tmp_path_factory.mktemp("realism_c")
    (folder / "w.c").write_text(WRAPPERS)
    so = folder / "librealism.so"
    subprocess.run([CC, "-O2", "-std=c99", "-shared", "-fPIC", "-o", str(so), str(folder / "w.c"),
                    f"-I{C_DIR}", f"-I{PLANT_DIR}", "-lm"], check=True, capture_output=True)
    lib = ctypes.CDLL(str(so))
    for name, args in {"w_shell": [D] * 5, "w_hertz": [D] * 2, "w_water": [D]}.items():
        getattr(lib, name).restype = D
        getattr(lib, name).argtypes = args
    return lib


def arr(a):
    a = np.ascontiguousarray(a, dtype=float)
    return a, a.ctypes.data_as(P)


PROBE = pm._numeric(pm.load_model(), "ultrasonic_probe")


def echo(lib, wall=2.8e-3, c_wall=5740.0, rho_wall=7900.0, kelvin=293.15, tilt=0.0, gap=0.0,
         force=10.0):
    out, po = arr(np.zeros(2))
    _, pp = arr(PROBE)
    lib.w_echo(pp, D(wall), D(c_wall), D(rho_wall), D(kelvin), D(tilt), D(gap), D(force), po)
    return out


# ---- contact stiffness --------------------------------------------------------------------------
@pytest.mark.parametrize("material", [1, 2, 3, 4, 5])
def test_shell_stiffness_in_c_is_the_python_reference(lib, material):
    mat = pm.pipe_materials()[material]
    c = lib.w_shell(mat.youngs_modulus, mat.poisson, mat.thickness, pm.PIPE_RADIUS, cm.PIPE_LENGTH)
    assert c == pytest.approx(cm.shell_point_stiffness(mat.youngs_modulus, mat.poisson,
                                                       mat.thickness), rel=1e-9)
    assert lib.w_hertz(mat.youngs_modulus, mat.poisson) == pytest.approx(
        pm.hertz_stiffness(mat.youngs_modulus, mat.poisson), rel=1e-12)


def test_shell_stiffness_follows_thin_shell_scaling_and_is_far_stiffer_than_a_ring():
    """Linear in E; between the ring's t^3 and the long-shell point-load t^(5/2) in t; the ring
    formula (the ideal preset's) is 14-50x softer for the paper's pipes."""
    e, nu = 193e9, 0.29
    k = cm.shell_point_stiffness(e, nu, 2.8e-3)
    assert cm.shell_point_stiffness(2 * e, nu, 2.8e-3) == pytest.approx(2 * k, rel=1e-12)
    slope = math.log(cm.shell_point_stiffness(e, nu, 3.8e-3) / k) / math.log(3.8 / 2.8)
    assert 2.0 < slope < 3.0
    for mat in pm.pipe_materials().values():
        ratio = cm.shell_point_stiffness(mat.youngs_modulus, mat.poisson, mat.thickness) / \
            pm.ring_stiffness(mat.youngs_modulus, mat.thickness)
        assert 10.0 < ratio < 60.0, mat.name
    # a longer pipe between its supports ovalises more: softer
    assert cm.shell_point_stiffness(e, nu, 2.8e-3, length=4.0) < k


def test_holder_modulus_from_shore_hardness_and_the_bonded_ring():
    """Gent's relation gives about 5.5 MPa for Shore A 70 (tables of NBR: 5-6 MPa); the bonded
    ring's shape factor stiffens it by 1 + 2 S^2."""
    e = cm.youngs_modulus_from_shore_a(70.0)
    assert 5.0e6 < e < 6.0e6
    assert cm.youngs_modulus_from_shore_a(50.0) < e < cm.youngs_modulus_from_shore_a(90.0)
    area = math.pi / 4 * (0.04**2 - 0.03**2)
    s = area / (math.pi * 0.07 * 0.003)
    assert cm.holder_stiffness() == pytest.approx(e * (1 + 2 * s * s) * area / 0.003, rel=1e-12)


# ---- ultrasonic echo ----------------------------------------------------------------------------
def test_water_sound_speed_at_known_temperatures(lib):
    # Marczak (1997): 1402.4 m/s at 0 C, 1482.3 at 20 C, 1509.2 at 40 C
    assert lib.w_water(273.15) == pytest.approx(1402.385, abs=1e-3)
    assert lib.w_water(293.15) == pytest.approx(1482.3, abs=0.1)
    assert lib.w_water(313.15) == pytest.approx(1528.9, abs=0.5)


def test_echo_time_through_a_tilted_beam_follows_snell_and_1_over_cos(lib):
    c0 = lib.w_water(293.15)
    t0, a0 = echo(lib, force=1e3)  # seated: no film
    for tilt in (0.005, 0.01, 0.03, 0.1):
        t, a = echo(lib, tilt=tilt, force=1e3)
        theta_t = math.asin(5740.0 / c0 * math.sin(tilt))
        assert t / t0 == pytest.approx(1.0 / math.cos(theta_t), rel=1e-9)
        assert a < a0
    # beyond the critical angle (14.9 deg for steel in water) no longitudinal wave: no echo
    crit = math.asin(c0 / 5740.0)
    assert echo(lib, tilt=crit * 1.01).tolist() == [0.0, 0.0]
    assert echo(lib, tilt=crit * 0.99)[0] > 0.0


def test_echo_amplitude_falls_to_half_at_the_beam_half_angle(lib):
    f, dia = PROBE[0], PROBE[1]
    a6 = math.asin(0.514 * lib.w_water(293.15) / (f * dia))
    assert echo(lib, tilt=a6, force=1e3)[1] == pytest.approx(0.5, rel=1e-6)


def test_echo_time_follows_the_sound_velocity_of_the_wall_and_its_temperature(lib):
    """A wall at 30 C instead of 20 C: its velocity is lower by the material's slope, and the
    echo takes longer by exactly the velocity ratio (seated probe: no water path)."""
    slope = pm._numeric(pm.load_model(), "pipe_physics:2")[0]
    c20, c30 = 5740.0, 5740.0 + 10.0 * slope
    t20, _ = echo(lib, c_wall=c20, force=1e3)
    t30, _ = echo(lib, c_wall=c30, kelvin=303.15, force=1e3)
    assert t30 / t20 == pytest.approx(c20 / c30, rel=1e-6)
    assert t20 == pytest.approx(2 * 2.8e-3 / c20, rel=1e-6)


def test_a_lifted_probe_times_the_water_gap_too_and_a_light_press_a_film(lib):
    c0 = lib.w_water(293.15)
    seated, _ = echo(lib, force=1e3)
    lifted, a = echo(lib, gap=1e-3, force=0.0)
    film = 5e-5  # the film under a face that just touches
    assert lifted - seated == pytest.approx(2 * 1e-3 / c0, rel=1e-6)
    assert 0.0 < a < 1.0
    light, a2 = echo(lib, force=2.0)
    assert light - seated == pytest.approx(2 * film * math.exp(-2.0 / PROBE[4]) / c0, rel=1e-6)
    assert a2 < 1.0


def test_water_layer_transmission_without_a_layer_is_the_interface_law(lib):
    # the amplitude is relative to h = 0, where T = 4 z1 z3 / (z1 + z3)^2: 1 by definition, and
    # any water layer (impedance below both) transmits less
    for gap in (0.0, 1e-5, 7.4e-5, 2e-4):
        a = echo(lib, gap=gap, force=1e6)[1]
        assert a <= 1.0 + 1e-12
    assert echo(lib, gap=0.0, force=1e6)[1] == pytest.approx(1.0, abs=1e-9)


# ---- drives -------------------------------------------------------------------------------------
def test_first_and_second_order_torque_loops_are_their_exact_step_responses(lib):
    dt, n, u = 5e-4, 40, 10.0
    out, po = arr(np.zeros(n))
    lib.w_drive_step(D(200.0), 1, D(0.7), D(dt), 0, D(u), n, po)
    t = dt * np.arange(1, n + 1)
    np.testing.assert_allclose(out, u * (1 - np.exp(-2 * np.pi * 200.0 * t)), rtol=1e-12)
    lib.w_drive_step(D(200.0), 2, D(0.4), D(dt), 0, D(u), n, po)
    w = 2 * np.pi * 200.0
    _, y = signal.step(([w * w], [1, 2 * 0.4 * w, w * w]), T=np.r_[0.0, t])
    np.testing.assert_allclose(out, u * y[1:], rtol=1e-9, atol=1e-9)
    assert out.max() > u  # underdamped: overshoot


def test_command_delay_shifts_by_whole_physics_steps(lib):
    out, po = arr(np.zeros(10))
    lib.w_drive_step(D(0.0), 1, D(0.7), D(1e-3), 3, D(5.0), 10, po)
    assert out.tolist() == [0.0, 0.0, 0.0] + [5.0] * 7


# ---- flow ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("rho", [0.0, 0.4, 0.9])
def test_body_turbulence_keeps_the_flows_statistics_with_its_correlation(lib, rho):
    n, dt, tau, sigma = 400000, 0.01, 0.2, 0.05
    out, po = arr(np.zeros(2 * n))
    lib.w_coherent(D(rho), D(sigma), D(tau), D(dt), n, 3, po)
    ref, body = out[0::2], out[1::2]
    assert body.std() == pytest.approx(sigma, rel=0.03)
    assert np.corrcoef(ref, body)[0, 1] == pytest.approx(rho, abs=0.03)
    lag = int(round(tau / dt))  # the body's turbulence keeps the correlation time
    b = body - body.mean()
    assert np.dot(b[:-lag], b[lag:]) / np.dot(b, b) == pytest.approx(math.exp(-1), abs=0.05)


def test_vortex_shedding_lift_frequency_and_rms(lib):
    st, cl, bw = pm._numeric(pm.load_model(), "shedding:probe")
    dia, span, speed, dt, n = 0.03, 0.115, 0.5, 5e-4, 200000
    out, po = arr(np.zeros(3 * n))
    _, ps = arr([st, cl, bw, dia, span])
    lib.w_shedding(ps, D(speed), D(dt), n, 5, po)
    lift = out.reshape(n, 3)
    assert np.abs(lift[:, 1:]).max() == 0.0  # across the flow (y) and the axis (z): along x only
    q = 0.5 * 1000.0 * speed**2 * dia * span
    assert np.sqrt(np.mean(lift[:, 0] ** 2)) == pytest.approx(cl * q, rel=0.05)
    f, pxx = signal.welch(lift[:, 0], fs=1 / dt, nperseg=2**16)
    assert f[np.argmax(pxx)] == pytest.approx(st * speed / dia, rel=0.05)
    # below the onset of shedding (Re < 47) there is none
    lib.w_shedding(ps, D(1e-3), D(dt), 100, 5, po)
    assert not out[:300].any()


# ---- F/T anti-aliasing -----------------------------------------------------------------------------
def test_ft_anti_aliasing_filter_is_a_second_order_butterworth(lib):
    dt, fc, n = 5e-4, 100.0, 400
    x = np.r_[np.full(20, 1.0), np.full(n - 20, 3.0)]
    y, py = arr(np.zeros(n))
    _, px = arr(x)
    lib.w_ft_filter(D(fc), D(dt), n, px, py)
    b, a = signal.butter(2, fc, fs=1 / dt)
    ref = signal.lfilter(b, a, x, zi=signal.lfilter_zi(b, a) * x[0])[0]
    np.testing.assert_allclose(y, ref, rtol=1e-10)
    w, h = signal.freqz(b, a, worN=[fc], fs=1 / dt)
    assert abs(h[0]) == pytest.approx(1 / math.sqrt(2), rel=1e-6)  # -3 dB at the cut-off
