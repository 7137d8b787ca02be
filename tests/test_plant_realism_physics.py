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
from fmus.plant import realism_values as rl
from fmus.plant.build import HERE as PLANT_DIR

WRAPPERS = r"""
#include <stdint.h>
#include "fmu_rng.h"
#include "realism/contact_stiffness.h"
#include "realism/drive.h"
#include "realism/servo_drive.h"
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
/* a gear's torque along a path of deflections phi[n] (hysteresis state carried) */
void w_gear(const double g[7], int n, const double *phi, double *tau) {
    HarmonicGear gear;
    gear_setup(&gear, g[0], g[1], g[2], g[3], g[4], g[5], g[6]);
    double z = phi[0], slope;
    int seg, sticking;
    for (int k = 0; k < n; k++)
        tau[k] = gear_elastic(&gear, phi[k], &slope, &seg) + gear_hysteresis(&gear, phi[k], &z, &sticking);
}
double w_gear_deflection(const double g[7], double t) {
    HarmonicGear gear;
    gear_setup(&gear, g[0], g[1], g[2], g[3], g[4], g[5], g[6]);
    return gear_deflection(&gear, t);
}
static void expm2_taylor(const double a[2][2], double h, double out[2][2]) { drive_expm2(a, h, out); }
/* one joint's drive, rotor and gear: p = (mode, n, h, Kv, Tn, Kp, Jm, Tc, Bm, K1, K2, K3, T1, T2,
 * hysteresis B, D, quantum, filter Hz, current-loop Hz, order, zeta, lo, hi); from rest at the
 * deflection 0, `steps` physics steps of the link at q(t) = q0 + v t (a = 0) under cmd. Per step:
 * the average gear torque, the rotor angle, the rotor speed. */
static void w_setup_joint(const double *p, ServoCoef *c, int i) {
    ServoJoint *j = &c->j[i];
    c->mode = (int)p[0]; c->n = (int)p[1]; c->h = p[2]; c->dt = p[2] / p[1];
    c->inv_dt = 1.0 / c->dt; c->inv_n = 1.0 / p[1];
    j->kv = p[3]; j->ki_dt = p[4] > 0 ? p[3] / p[4] * c->dt : 0.0; j->kp = p[5];
    j->jm = p[6]; j->tc = p[7]; j->bm = p[8];
    gear_setup(&j->gear, p[9], p[10], p[11], p[12], p[13], p[9], 0.5 * p[9] * p[14]);
    j->d = p[15]; j->quantum = p[16]; j->inv_quantum = p[16] > 0 ? 1.0 / p[16] : 0.0;
    j->alpha = p[17] > 0 ? 1.0 - exp(-2.0 * M_PI * p[17] * c->dt) : 1.0;
    servo_current_loop(j, p[18], (int)p[19], p[20], c->dt, expm2_taylor);
    j->lo = p[21]; j->hi = p[22];
    j->dt_jm = c->dt / j->jm; j->slip = j->tc * j->dt_jm;
}
static void w_setup(const double *p, ServoCoef *c) {
    memset(c, 0, sizeof *c);
    w_setup_joint(p, c, 0);
}
void w_servo(const double *p, const double cmd[3], double q0, double v, int steps, double *out) {
    ServoCoef c;
    ServoJointState st;
    w_setup(p, &c);
    memset(&st, 0, sizeof st);
    servo_hold(&c.j[0], &st, q0, 0.0);
    for (int k = 0; k < steps; k++) {
        out[3 * k] = servo_substeps(&c, &c.j[0], &st, cmd, q0 + v * k * c.h, v, 0.0);
        out[3 * k + 1] = st.theta;
        out[3 * k + 2] = st.omega;
    }
}
/* the coupling: the average gear torque of one step at link accelerations a and the derivative
 * the prediction gives at a = 0, from a state reached by `warm` steps */
void w_servo_coupling(const double *p, const double cmd[3], int warm, double a, double out[3]) {
    ServoCoef c;
    ServoJointState st;
    w_setup(p, &c);
    memset(&st, 0, sizeof st);
    servo_hold(&c.j[0], &st, 0.0, 0.0);
    for (int k = 0; k < warm; k++) servo_substeps(&c, &c.j[0], &st, cmd, 0.0, 0.0, 0.0);
    ServoJointState s0 = st, s1 = st;
    out[0] = servo_substeps(&c, &c.j[0], &s0, cmd, 0.0, 0.0, 0.0);
    out[1] = servo_substeps(&c, &c.j[0], &s1, cmd, 0.0, 0.0, a);
    double cache = 0.0;
    unsigned long digest = 0;
    servo_predict_joint(&c, &c.j[0], &st, cmd, 0.0, 0.0, &out[2], &cache, &digest);
}
/* The six joints side by side (servo_substeps_joints, servo_predict_joints) against each joint
 * alone (servo_substeps, servo_predict_joint): joint i has the parameters p + 23 i (the mode is
 * joint 0's), holds tau0[i] at first and then, for `steps` physics steps, follows the command
 * cmd + k dcmd with its link at acceleration a[i] sin(k / 7). Returns how many results (torques,
 * derivatives, every state variable) differ in any bit; into *recomputed how often a derivative
 * was recomputed (its branches went another way than in the step before). */
int w_servo_joints(const double *p, const double cmd[3][6], const double dcmd[3][6],
                   const double tau0[6], const double a[6], int steps, int *recomputed) {
    ServoCoef c;
    memset(&c, 0, sizeof c);
    for (int i = 0; i < 6; i++) w_setup_joint(p + 23 * i, &c, i);
    ServoJointState one[6], all[6];
    double q[6] = {0}, v[6] = {0}, cache1[6] = {0}, cache6[6] = {0};
    unsigned long dig1[6] = {0}, dig6[6] = {0};
    int bad = 0;
    *recomputed = 0;
    memset(one, 0, sizeof one);
    for (int i = 0; i < 6; i++) servo_hold(&c.j[i], &one[i], 0.0, tau0[i]);
    memcpy(all, one, sizeof all);
    for (int k = 0; k < steps; k++) {
        double u[3][6], acc[6], tp1[6], g1[6], tp6[6], g6[6], ts1[6], ts6[6];
        for (int i = 0; i < 6; i++) {
            for (int r = 0; r < 3; r++) u[r][i] = cmd[r][i] + k * dcmd[r][i];
            acc[i] = a[i] * sin(k / 7.0);
        }
        for (int i = 0; i < 6; i++) {
            double c3[3] = {u[0][i], u[1][i], u[2][i]};
            unsigned long before = dig1[i];
            tp1[i] = servo_predict_joint(&c, &c.j[i], &one[i], c3, q[i], v[i], &g1[i], &cache1[i], &dig1[i]);
            *recomputed += dig1[i] != before;
            ts1[i] = servo_substeps(&c, &c.j[i], &one[i], c3, q[i], v[i], acc[i]);
        }
        servo_predict_joints(&c, all, u, q, v, tp6, g6, cache6, dig6);
        servo_substeps_joints(&c, all, u, q, v, acc, ts6);
        bad += memcmp(tp1, tp6, sizeof tp1) != 0;
        bad += memcmp(g1, g6, sizeof g1) != 0;
        bad += memcmp(ts1, ts6, sizeof ts1) != 0;
        bad += memcmp(one, all, sizeof one) != 0;
        for (int i = 0; i < 6; i++) {  /* the links move on as MuJoCo's semi-implicit Euler */
            v[i] += c.h * acc[i];
            q[i] += c.h * v[i];
        }
    }
    return bad;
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


# ---- servo drives: gear, rotor, drive loops (realism/harmonic_gear.h, servo_drive.h) -----------
def gear_row(j):
    return [rl.GEAR_K1[j], rl.GEAR_K2[j], rl.GEAR_K3[j], rl.GEAR_T1[j], rl.GEAR_T2[j]]


def test_gear_curve_is_the_catalogue_s_and_its_hysteresis_loop_has_the_catalogue_width(lib):
    """CHA manual sec. 4.2: phi(T) piecewise over T1, T2; the hysteresis element (slip torque
    K1 B / 2) opens a loop whose width at zero torque is the catalogue's hysteresis loss B."""
    k1, k2, k3, t1, t2 = gear_row(1)
    b = rl.GEAR_HYSTERESIS_LOSS
    plain = np.array([k1, k2, k3, t1, t2, k1, 0.0])
    lib.w_gear_deflection.restype = D
    lib.w_gear_deflection.argtypes = [P, D]
    _, pp = arr(plain)
    expected = lambda t: np.sign(t) * (abs(t) / k1 if abs(t) <= t1 else  # noqa: E731
                                       t1 / k1 + (abs(t) - t1) / k2 if abs(t) <= t2 else
                                       t1 / k1 + (t2 - t1) / k2 + (abs(t) - t2) / k3)
    for t in (0.5 * t1, t1, 0.5 * (t1 + t2), t2, 2 * t2, -0.7 * t2):
        assert lib.w_gear_deflection(pp, D(t)) == pytest.approx(expected(t), rel=1e-12)
    # the curve back: the elastic torque of those deflections, no hysteresis
    phis = np.array([expected(t) for t in (0.3 * t1, 0.6 * t2, 1.5 * t2)])
    tau, ptau = arr(np.zeros(3))
    lib.w_gear(pp, 3, arr(phis)[1], ptau)
    np.testing.assert_allclose(tau, [0.3 * t1, 0.6 * t2, 1.5 * t2], rtol=1e-12)
    # a loop between +-T2: zero-torque crossings B apart
    gear = np.array([k1, k2, k3, t1, t2, k1, 0.5 * k1 * b])
    amp = expected(t2)
    path = np.concatenate([np.linspace(0, amp, 2000), np.linspace(amp, -amp, 4000),
                           np.linspace(-amp, amp, 4000)])
    tau, ptau = arr(np.zeros(len(path)))
    lib.w_gear(arr(gear)[1], len(path), arr(path)[1], ptau)
    down, up = slice(2000, 6000), slice(6000, 10000)
    zero_down = np.interp(0.0, tau[down][::-1], path[down][::-1])
    zero_up = np.interp(0.0, tau[up], path[up])
    assert zero_down - zero_up == pytest.approx(b, rel=0.01)
    # a small swing (within the element's travel 2 th / kf = B) dissipates nothing
    small = 0.2 * b * np.sin(np.linspace(0, 4 * np.pi, 400))
    tau, ptau = arr(np.zeros(len(small)))
    lib.w_gear(arr(gear)[1], len(small), arr(small)[1], ptau)
    np.testing.assert_allclose(tau, 2 * k1 * small, rtol=1e-9, atol=1e-9)


def servo_params(mode="velocity", n=16, h=1e-3, kv=188.5, tn=0.0064, kp=157.0, jm=0.3, tc=0.0,
                 bm=0.0, gear=None, hysteresis=0.0, d=0.0, quantum=0.0, filter_hz=0.0,
                 current_hz=0.0, order=2, zeta=0.7, lim=150.0):
    modes = {"torque": 1, "velocity": 2, "position": 3}
    return np.array([modes[mode], n, h, kv, tn, kp, jm, tc, bm, *(gear or gear_row(1)),
                     hysteresis, d, quantum, filter_hz, current_hz, order, zeta, -lim, lim])


def servo_run(lib, params, cmd, steps, q0=0.0, v=0.0):
    out, po = arr(np.zeros(3 * steps))
    lib.w_servo(arr(params)[1], arr(cmd)[1], D(q0), D(v), steps, po)
    return out.reshape(steps, 3)


def test_velocity_pi_holds_the_rotor_like_a_spring_of_kv_over_tn(lib):
    """Link held, velocity mode with qd_ref 0, a torque offset tau_c: the PI's integral is a
    position hold of stiffness Kv / Tn beside the gear's K1, so the rotor comes to rest at
    tau_c / (K1 + Kv / Tn) and the gear carries K1 of that (closed form)."""
    k1 = rl.GEAR_K1[1]
    kv, tn, tau_c = 188.5, 0.0064, 5.0
    out = servo_run(lib, servo_params(kv=kv, tn=tn), [tau_c, 0.0, 0.0], 400)
    theta = tau_c / (k1 + kv / tn)
    assert out[-1, 1] == pytest.approx(theta, rel=1e-4)
    assert out[-1, 0] == pytest.approx(k1 * theta, rel=1e-4)
    assert abs(out[-1, 2]) < 1e-6
    # torque mode: the rotor settles on the gear alone (with damping from the gear's D)
    out = servo_run(lib, servo_params(mode="torque", d=20.0), [tau_c, 0.0, 0.0], 600)
    assert out[-1, 1] == pytest.approx(tau_c / k1, rel=1e-4)


def test_rotor_on_its_gear_rings_at_sqrt_k1_over_jm_and_the_velocity_loop_damps_it(lib):
    """Link held, no current loop or filter: torque mode rings at sqrt(K1 / J_m) without decay
    (no physical damping); velocity mode's P term makes J s^2 + Kv s + K1 (Tn = 0): the decay
    rate Kv / (2 J_m) of that closed form."""
    k1, jm, kv = rl.GEAR_K1[1], 0.3, 60.0
    steps = 300
    free = servo_run(lib, servo_params(mode="torque", jm=jm), [5.0, 0.0, 0.0], steps)[:, 1]
    t = 1e-3 * np.arange(1, steps + 1)
    f = np.fft.rfftfreq(steps, 1e-3)
    peak = f[np.argmax(np.abs(np.fft.rfft(free - free.mean())))]
    assert peak == pytest.approx(math.sqrt(k1 / jm) / (2 * math.pi), rel=0.03)
    assert np.ptp(free[-50:]) > 0.9 * np.ptp(free[:50])  # no decay of its own
    damped = servo_run(lib, servo_params(kv=kv, tn=0.0, jm=jm), [5.0, 0.0, 0.0], steps)[:, 1]
    x = damped - 5.0 / k1
    envelope = np.array([np.abs(x[i:i + 10]).max() for i in range(0, 60, 10)])
    rate = -np.polyfit(t[0:60:10], np.log(envelope), 1)[0]
    assert rate == pytest.approx(kv / (2 * jm), rel=0.1)


def test_motor_coulomb_friction_holds_below_it_and_leaves_the_rest_to_the_gear(lib):
    """Torque mode, link held: a command below the no-load friction Tc does not move the rotor;
    above it the rotor moves, and sticks again wherever the friction can hold the difference
    between command and gear torque (|tau_c - tau_g| <= Tc), with the gear wound."""
    tc = rl.MOTOR_FRICTION_COULOMB[1]
    below = servo_run(lib, servo_params(mode="torque", tc=tc), [0.9 * tc, 0.0, 0.0], 50)
    assert np.abs(below[:, 1]).max() == 0.0
    tau_c = 2 * tc
    above = servo_run(lib, servo_params(mode="torque", tc=tc, d=30.0), [tau_c, 0.0, 0.0], 600)
    assert np.abs(above[-100:, 2]).max() == 0.0  # stuck again, for good
    assert tau_c - tc - 1e-9 <= above[-1, 0] <= tau_c + tc + 1e-9
    assert above[-1, 1] > 0.0


@pytest.mark.parametrize("mode", ["torque", "velocity", "position"])
def test_the_joints_side_by_side_compute_what_each_joint_alone_does_to_the_bit(lib, mode):
    """The plant advances and predicts its six drives side by side (servo_substeps_joints,
    servo_predict_joints: a speed-up); each joint's torques, derivatives and state must be those
    of the joint computed alone, bit for bit. The joints differ (friction, hysteresis,
    quantiser, filter, current-loop order, gear segments, limits) and are driven into their
    limits, stick and slip, so that the branches go both ways."""
    tc = rl.MOTOR_FRICTION_COULOMB[1]
    joints = [servo_params(mode, tc=tc, bm=0.01, hysteresis=rl.GEAR_HYSTERESIS_LOSS, d=5.0,
                           quantum=1e-5, filter_hz=800.0, current_hz=1000.0, order=2, lim=40.0),
              servo_params(mode, tc=0.0, current_hz=500.0, order=1, lim=150.0),
              servo_params(mode, tc=2 * tc, hysteresis=2 * rl.GEAR_HYSTERESIS_LOSS,
                           quantum=2e-5, order=0, lim=20.0, gear=gear_row(3)),
              servo_params(mode, kv=60.0, tn=0.0, jm=0.05, tc=tc, current_hz=2000.0, lim=80.0),
              servo_params(mode, kp=50.0, filter_hz=300.0, current_hz=700.0, zeta=1.0, lim=60.0,
                           d=20.0),
              servo_params(mode, tc=0.5 * tc, bm=0.05, quantum=5e-6, current_hz=1500.0,
                           lim=30.0)]
    p = np.concatenate(joints)
    cmd = np.array([[5.0, -30.0, 12.0, -3.0, 45.0, 0.5],   # torque: beyond some limits
                    [0.2, -0.5, 0.0, 1.0, -0.3, 0.05],      # velocity reference
                    [0.01, -0.02, 0.0, 0.03, 0.0, -0.01]])  # position reference
    dcmd = np.array([[-0.05, 0.1, -0.03, 0.02, -0.3, 0.0],
                     [-0.002, 0.004, 0.001, -0.01, 0.003, 0.0],
                     [0.0, 0.0, 1e-4, 0.0, 0.0, 0.0]])
    tau0 = np.array([2.0, -8.0, 30.0, 0.0, -15.0, 1.0])   # joint 2 starts in the gear's K2..K3
    acc = np.array([3.0, -20.0, 0.5, 50.0, -5.0, 0.0])
    recomputed = ctypes.c_int()
    bad = lib.w_servo_joints(arr(p)[1], arr(cmd)[1], arr(dcmd)[1], arr(tau0)[1], arr(acc)[1],
                             300, ctypes.byref(recomputed))
    assert bad == 0
    assert recomputed.value > 20  # the branches changed often: the derivative was redone


def test_the_coupling_is_the_derivative_of_the_step_s_gear_torque_in_the_link_acceleration(lib):
    """The armature the link gets is -d tau_bar / d a; the prediction's derivative matches the
    finite difference of two runs of the step (a smooth case: no friction, no quantiser)."""
    params = servo_params(filter_hz=1000.0, current_hz=1000.0)
    out, po = arr(np.zeros(3))
    for a in (1e-3, -1e-3):
        lib.w_servo_coupling(arr(params)[1], arr([3.0, 0.0, 0.0])[1], 7, D(a), po)
        fd = (out[1] - out[0]) / a
        assert out[2] == pytest.approx(fd, rel=1e-6)
    assert out[2] < 0.0  # a link that accelerates away relaxes the gear: a positive armature
