/* Water loads that depend on each body's place and geometry (SI, {B}).
 *
 * Coherence along the arm: the flow FMU gives the current at the probe (its reference point)
 * and its turbulent part u_ref. Body b, at a distance r_b from the probe's centre of buoyancy,
 * sees the turbulence with correlation rho_b = exp(-r_b / L) (L the integral length scale; the
 * exponential coherence of isotropic turbulence, e.g. Pope, Turbulent Flows, sec. 6.2):
 *     v_b = v_current + (rho_b - 1) u_ref + sqrt(1 - rho_b^2) sigma xi_b,
 * xi_b a unit first-order Gauss-Markov process per axis with the flow's correlation time, so
 * each body's turbulence keeps the flow's standard deviation sigma and time scale.
 *
 * Vortex shedding from the probe cylinder (diameter D, span l): with U the flow speed across its
 * axis relative to the probe, Re = U D / nu; above Re = 47 (onset of shedding) a lift
 *     F_L = sqrt(2) C_L,rms (rho / 2) U^2 D l sin(phi),  dphi/dt = 2 pi St U / D + phase noise,
 * acts across both the axis and the flow. St = 0.2 and C_L,rms = 0.45 are those of a circular
 * cylinder in the subcritical range 1e4 < Re < 2e5 (Norberg, J. Fluids Struct. 17 (2003) 57,
 * fluctuating lift review); the probe's Re is 1.5e4 at 0.5 m/s and 3e4 at 1 m/s. The phase
 * diffuses so that the shedding line has a relative half-width `bandwidth` (a Lorentzian of
 * half-width bandwidth f: diffusion 4 pi bandwidth f rad^2/s).
 */
#ifndef PLANT_FLOW_FLUCTUATIONS_H
#define PLANT_FLOW_FLUCTUATIONS_H

#include <math.h>
#include "math_constants.h"

#define WATER_KINEMATIC_VISCOSITY 1.0e-6  /* m2/s, 20 C */
#define SHEDDING_ONSET_RE 47.0

typedef struct {
    double strouhal, lift_rms, bandwidth;  /* numeric shedding:probe */
    double diameter, span;                 /* the probe_body cylinder */
} Shedding;

static double coherence(double distance, double length_scale) {
    return length_scale > 0.0 ? exp(-distance / length_scale) : 1.0;
}

/* The current a body sees: vc the current at the probe, vt its turbulent part, rho the body's
 * correlation with the probe, sigma the turbulence's standard deviation, xi the body's own
 * unit turbulence. */
static void body_current(const double vc[3], const double vt[3], double rho, double sigma,
                         const double xi[3], double out[3]) {
    double rest = sqrt(fmax(0.0, 1.0 - rho * rho));
    for (int i = 0; i < 3; i++) out[i] = vc[i] + (rho - 1.0) * vt[i] + rest * sigma * xi[i];
}

/* One exact step of a unit first-order Gauss-Markov process: a = exp(-dt / tau), w ~ N(0, 1). */
static double gauss_markov_step(double x, double a, double w) {
    return a * x + sqrt(1.0 - a * a) * w;
}

/* Lift (N, {B}) on a cylinder of axis `axis` (unit) in relative flow v_rel (body velocity minus
 * water); advances the phase over dt with the unit normal draw w. */
static void shedding_lift(const Shedding *sh, double rho, const double axis[3],
                          const double v_rel[3], double dt, double w, double *phase,
                          double out[3]) {
    out[0] = out[1] = out[2] = 0.0;
    double along = v_rel[0] * axis[0] + v_rel[1] * axis[1] + v_rel[2] * axis[2];
    double u[3] = {-(v_rel[0] - along * axis[0]), -(v_rel[1] - along * axis[1]),
                   -(v_rel[2] - along * axis[2])};  /* water past the probe, across its axis */
    double speed = sqrt(u[0] * u[0] + u[1] * u[1] + u[2] * u[2]);
    if (speed * sh->diameter / WATER_KINEMATIC_VISCOSITY < SHEDDING_ONSET_RE) return;
    double f = sh->strouhal * speed / sh->diameter;
    *phase += 2.0 * M_PI * f * dt + sqrt(4.0 * M_PI * sh->bandwidth * f * dt) * w;
    *phase = fmod(*phase, 2.0 * M_PI);
    double e[3] = {axis[1] * u[2] - axis[2] * u[1], axis[2] * u[0] - axis[0] * u[2],
                   axis[0] * u[1] - axis[1] * u[0]};  /* axis x flow, |e| = speed */
    double amp = sqrt(2.0) * sh->lift_rms * 0.5 * rho * speed * speed * sh->diameter * sh->span *
                 sin(*phase) / speed;
    for (int i = 0; i < 3; i++) out[i] = amp * e[i];
}

#endif
