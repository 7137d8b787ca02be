/* A harmonic drive's torsional compliance as its catalogue gives it (SI; angles and torques at
 * the output, i.e. the joint side).
 *
 *   deflection phi = theta - q      (rotor angle referred to the joint minus link angle, rad)
 *   elastic torque, piecewise linear (Harmonic Drive's K1 up to T1, K2 up to T2, K3 above):
 *     |T| <= T1: phi = T / K1;  T1 < |T| <= T2: phi = T1/K1 + (|T| - T1)/K2;
 *     above: phi = T1/K1 + (T2 - T1)/K2 + (|T| - T2)/K3  (odd in T)
 *   hysteresis: an elastoplastic (Prandtl) element in parallel, stiffness kf, slip torque th:
 *     T_h = kf (phi - z), |T_h| <= th; z (rad) is where the element has slipped to.
 *     A loop between +-T (T well above th) crosses zero torque at phi = +-th / K1: its width
 *     there, 2 th / K1, is the catalogue's "hysteresis loss" B, so th = K1 B / 2; below a
 *     travel of 2 th / kf the element does not slip and dissipates nothing (README, "Servo
 *     drives").
 * The transmitted torque (gear on link, + drives the link towards +q) is T_el(phi) + T_h.
 */
#ifndef PLANT_HARMONIC_GEAR_H
#define PLANT_HARMONIC_GEAR_H

#include <math.h>

typedef struct {
    double k1, k2, k3;       /* N.m/rad */
    double t1, t2;           /* N.m, limit torques of the segments */
    double phi1, phi2;       /* rad, deflections at t1, t2 */
    double kf, th;           /* hysteresis element: N.m/rad, N.m */
    double slip_z;           /* th / kf, rad: how far phi leads z while the element slips */
} HarmonicGear;

static void gear_setup(HarmonicGear *g, double k1, double k2, double k3, double t1, double t2,
                       double kf, double th) {
    g->k1 = k1; g->k2 = k2; g->k3 = k3; g->t1 = t1; g->t2 = t2; g->kf = kf; g->th = th;
    g->phi1 = t1 / k1;
    g->phi2 = g->phi1 + (t2 - t1) / k2;
    g->slip_z = kf > 0.0 ? th / kf : 0.0;  /* the same quotient as dividing at each slip */
}

/* elastic torque at deflection phi, its slope (N.m/rad) in *slope, the segment 0..2 in *seg */
static inline double gear_elastic(const HarmonicGear *g, double phi, double *slope, int *seg) {
    double a = fabs(phi);
    if (a <= g->phi1) { *slope = g->k1; *seg = 0; return g->k1 * phi; }
    /* (phi < 0 ? -1 : 1) * x, x >= 0 here (K2, K3 > 0, 0 <= T1 <= T2: the plant checks them) and
     * phi != 0: x with phi's sign, the same bits without the sign's select and product */
    if (a <= g->phi2) { *slope = g->k2; *seg = 1; return copysign(g->t1 + g->k2 * (a - g->phi1), phi); }
    *slope = g->k3;
    *seg = 2;
    return copysign(g->t2 + g->k3 * (a - g->phi2), phi);
}

/* deflection that carries the elastic torque T (the inverse of gear_elastic) */
static inline double gear_deflection(const HarmonicGear *g, double t) {
    double a = fabs(t), s = t < 0.0 ? -1.0 : 1.0;
    if (a <= g->t1) return t / g->k1;
    if (a <= g->t2) return s * (g->phi1 + (a - g->t1) / g->k2);
    return s * (g->phi2 + (a - g->t2) / g->k3);
}

/* The hysteresis element at deflection phi: its torque; z moves when it slips. *sticking is 1
 * while it does not slip (then its torque changes with kf dphi). gear_hysteresis_as: with
 * `on` known where it is called, its test drops out. */
static inline __attribute__((always_inline)) double
gear_hysteresis_as(const HarmonicGear *g, double phi, double *z, int *sticking, int on) {
    if (on < 0 ? g->th <= 0.0 || g->kf <= 0.0 : !on) { *sticking = 0; *z = phi; return 0.0; }
    double t = g->kf * (phi - *z);
    if (t > g->th) { *z = phi - g->slip_z; *sticking = 0; return g->th; }
    if (t < -g->th) { *z = phi + g->slip_z; *sticking = 0; return -g->th; }
    *sticking = 1;
    return t;
}

/* on: 1 the element acts (th > 0 and kf > 0), 0 it does not, -1 test it here */
static inline double gear_hysteresis(const HarmonicGear *g, double phi, double *z, int *sticking) {
    return gear_hysteresis_as(g, phi, z, sticking, -1);
}

#endif
