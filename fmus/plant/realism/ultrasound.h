/* What the thickness probe's transducer sees (SI: s, m, m/s, kg/(m2 s); temperature in K).
 *
 * The probe is a pulse-echo contact transducer (frequency f, element diameter D, wear face of
 * acoustic impedance Z_p) on the pipe wall (thickness d, longitudinal velocity c_w(T) =
 * c_20 + slope (T - 293.15 K), impedance Z_w = rho c_w), coupled by a water layer of thickness
 * h: the water gap when lifted, or, touching, the film under the face, h_0 exp(-F / F_seat),
 * that a firmer press squeezes out (water velocity c_0(T) by Marczak's fit). Tilt theta_i between the
 * beam (the probe axis) and the wall normal refracts the beam in the wall by Snell's law,
 * sin theta_t = (c_w / c_0) sin theta_i. The gauge times the back-wall echo from the face:
 *
 *   echo time  = 2 h / (c_0 cos theta_i) + 2 d / (c_w cos theta_t)      (0: beyond critical)
 *   amplitude  = T(h) / T(0) * exp(-ln 2 (theta_i / a6)^2) / sqrt(1 + (h / N)^2)
 *
 * T(h): intensity transmission through the water layer between face and wall (the three-media
 * formula of Kinsler, Frey et al., Fundamentals of Acoustics, 4th ed., sec. 6.4), averaged over
 * the pulse's -6 dB band; a6: the -6 dB beam half-angle in water, sin a6 = 0.514 c_0 / (f D)
 * (Olympus, Ultrasonic Transducers Technical Notes), used as the pulse-echo tilt loss; N =
 * D^2 f / (4 c_0): the near-field length, beyond which the beam spreads.
 */
#ifndef PLANT_ULTRASOUND_H
#define PLANT_ULTRASOUND_H

#include <math.h>
#include "math_constants.h"

#define WATER_FILM_MAX 5e-5  /* m, h_0: the film under a face that just touches (assumed) */

typedef struct {
    double frequency, diameter, z_face, bandwidth, seat_force;  /* numeric ultrasonic_probe */
} UltrasonicProbe;

/* Marczak (J. Acoust. Soc. Am. 102 (1997) 2776): pure water, 0-95 C */
static double water_sound_speed(double kelvin) {
    double t = kelvin - 273.15;
    return 1.402385e3 + t * (5.038813 + t * (-5.799136e-2 + t * (3.287156e-4 +
           t * (-1.398845e-6 + t * 2.787860e-9))));
}

static double layer_transmission(double h, double z1, double z2, double c2, double z3, double f) {
    double kh = 2.0 * M_PI * f / c2 * h, cs = cos(kh), sn = sin(kh);
    double a = (z1 + z3) * cs, b = (z2 + z1 * z3 / z2) * sn;
    return 4.0 * z1 * z3 / (a * a + b * b);
}

static double band_transmission(const UltrasonicProbe *pr, double h, double c0, double zw) {
    const int n = 9;
    double sum = 0.0, z0 = 1000.0 * c0;  /* water, rho = 1000 kg/m3 */
    for (int k = 0; k < n; k++) {
        double f = pr->frequency * (1.0 + pr->bandwidth * ((double)k / (n - 1) - 0.5));
        sum += layer_transmission(h, pr->z_face, z0, c0, zw, f);
    }
    return sum / n;
}

/* What the echo depends on besides the geometry and the press: the water's and the wall's sound
 * velocities and impedance, the transmission through no water layer, the beam's half-angle and
 * near-field length. Fixed for a run (parameters), so the plant computes them once. */
#define ECHO_BAND_N 9  /* band_transmission's frequencies */
typedef struct {
    double c0, zw, t_ref, a6, near;
    /* band_transmission's factors that do not depend on the layer h, each multiplied or divided
     * in its order (the same bits): 2 pi f / c0 of each frequency, z1 + z3, z2 + z1 z3 / z2,
     * 4 z1 z3 (z1 the face, z2 the water, z3 the wall) */
    double k[ECHO_BAND_N], za, zb, zn;
} EchoMedia;

/* band_transmission(pr, h, e->c0, e->zw) from echo_media's factors */
static double echo_band(const EchoMedia *e, double h) {
    double sum = 0.0;
    for (int k = 0; k < ECHO_BAND_N; k++) {
        double kh = e->k[k] * h, a = e->za * cos(kh), b = e->zb * sin(kh);
        sum += e->zn / (a * a + b * b);
    }
    return sum / ECHO_BAND_N;
}

static void echo_media(const UltrasonicProbe *pr, double c_wall, double rho_wall, double kelvin,
                       EchoMedia *e) {
    e->c0 = water_sound_speed(kelvin);
    e->zw = rho_wall * c_wall;
    const int n = ECHO_BAND_N;
    double z0 = 1000.0 * e->c0, z1 = pr->z_face, z3 = e->zw;
    for (int k = 0; k < n; k++) {
        double f = pr->frequency * (1.0 + pr->bandwidth * ((double)k / (n - 1) - 0.5));
        e->k[k] = 2.0 * M_PI * f / e->c0;
    }
    e->za = z1 + z3;
    e->zb = z0 + z1 * z3 / z0;
    e->zn = 4.0 * z1 * z3;
    e->t_ref = echo_band(e, 0.0);
    e->a6 = asin(fmin(1.0, 0.514 * e->c0 / (pr->frequency * pr->diameter)));
    e->near = pr->diameter * pr->diameter * pr->frequency / (4.0 * e->c0);
}

/* gap: water between tip and wall along the normal (0 in contact); force: normal force */
static void echo_in(const UltrasonicProbe *pr, const EchoMedia *e, double wall, double c_wall,
                    double tilt, double gap, double force, double *time, double *amplitude) {
    *time = 0.0;
    *amplitude = 0.0;
    double c0 = e->c0;
    double s = c_wall / c0 * sin(tilt);
    if (!(tilt >= 0.0 && tilt < 0.5 * M_PI) || s >= 1.0 || wall <= 0.0) return;
    double cos_t = sqrt(1.0 - s * s), cos_i = cos(tilt);
    /* a lifted probe looks through the water gap; a touching one through the film its press
     * leaves */
    double h = gap > 0.0 ? gap : WATER_FILM_MAX * exp(-(force > 0.0 ? force : 0.0) / pr->seat_force);
    *time = 2.0 * h / (c0 * cos_i) + 2.0 * wall / (c_wall * cos_t);
    double r = tilt / e->a6;
    *amplitude = echo_band(e, h) / e->t_ref *
                 exp(-M_LN2 * r * r) / sqrt(1.0 + (gap / e->near) * (gap / e->near));
}

/* echo_in() with the media computed for this call */
static void ultrasonic_echo(const UltrasonicProbe *pr, double wall, double c_wall,
                            double rho_wall, double kelvin, double tilt, double gap,
                            double force, double *time, double *amplitude) {
    EchoMedia e;
    echo_media(pr, c_wall, rho_wall, kelvin, &e);
    echo_in(pr, &e, wall, c_wall, tilt, gap, force, time, amplitude);
}

#endif
