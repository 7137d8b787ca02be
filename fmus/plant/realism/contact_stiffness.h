/* The realistic probe-pipe contact stiffness and damping (N/m, N.s/m); the formulas and their
 * sources are in ../contact_model.py (the Python reference the tests compare with) and the
 * README: the pipe wall as a thin shell under a point load (Morley's equation, Navier double
 * series for simply supported ends), the Hertz contact of the spherical tip linearised at the
 * reference force, and the probe holder, in series; loss factors of the wall and the holder as
 * dashpots at the contact's own frequency sqrt(k / m_ref).
 */
#ifndef PLANT_CONTACT_STIFFNESS_H
#define PLANT_CONTACT_STIFFNESS_H

#include <math.h>
#include "math_constants.h"

#define SHELL_M 2000  /* axial half-waves (odd ones only: the load is at mid-length) */
#define SHELL_N 200   /* circumferential waves */
#define TIP_RADIUS 0.015
#define TIP_E 3.5e9
#define TIP_NU 0.35
#define F_REF 10.0

static double shell_point_stiffness(double e, double nu, double t, double r, double len) {
    double d = e * t * t * t / (12.0 * (1.0 - nu * nu)), sum = 0.0;
    for (int m = 1; m <= SHELL_M; m += 2) {
        double k = m * M_PI / len, k4 = k * k * k * k;
        for (int n = 0; n <= SHELL_N; n++) {
            double l2 = k * k + (n / r) * (n / r), ring = l2 - 1.0 / (r * r);
            double g = l2 * l2 / (d * l2 * l2 * ring * ring + e * t * k4 / (r * r));
            sum += (n == 0 ? 1.0 : 2.0) * g;
        }
    }
    return 1.0 / ((2.0 / len) / (2.0 * M_PI * r) * sum);
}

static double hertz_stiffness(double e, double nu) {
    double e_star = 1.0 / ((1.0 - TIP_NU * TIP_NU) / TIP_E + (1.0 - nu * nu) / e);
    double delta = cbrt(9.0 * F_REF * F_REF / (16.0 * TIP_RADIUS * e_star * e_star));
    return 1.5 * F_REF / delta;
}

/* k, c of wall + Hertz + holder in series */
static void realistic_contact(double e, double nu, double t, double wall_loss, double r,
                              double len, double k_holder, double holder_loss, double m_ref,
                              double *k, double *c) {
    double k_wall = shell_point_stiffness(e, nu, t, r, len);
    *k = 1.0 / (1.0 / k_wall + 1.0 / hertz_stiffness(e, nu) + 1.0 / k_holder);
    double omega = sqrt(*k / m_ref), rh = *k / k_holder, rw = *k / k_wall;
    *c = holder_loss * k_holder / omega * rh * rh + wall_loss * k_wall / omega * rw * rw;
}

#endif
