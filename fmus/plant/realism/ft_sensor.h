/* The realistic F/T sensor chain (N, N.m, in {S}), per axis:
 *   true wrench -> anti-aliasing low-pass: second-order Butterworth at the cut-off fc,
 *                  discretised by the bilinear transform with pre-warping, run every physics step
 *              -> sampled every `every` physics steps: + bias + drift rate * t
 *                 + temperature drift (std_i * u(t), u a unit first-order Gauss-Markov process of
 *                 the sensor temperature, time constant tau_T) + white noise, rounded to the
 *                 resolution, and held until the next sample.
 */
#ifndef PLANT_FT_SENSOR_H
#define PLANT_FT_SENSOR_H

#include <math.h>
#include "math_constants.h"
#include "round_half_away.h"

typedef struct {
    double z[6][2];        /* biquad states (direct form II transposed) */
    double held[6];        /* the last sample, as published */
    long count;            /* physics steps since the last sample */
    double temp;           /* unit temperature deviation u */
} FtSensor;

typedef struct {
    int filter;            /* 0: no low-pass */
    double b0, b1, b2, a1, a2;
    long every;
    double temp_a, temp_b; /* u' = a u + b N(0, 1) per physics step */
} FtSensorCoef;

static void ft_setup(FtSensorCoef *c, double fc, double dt, double tau_temp) {
    c->filter = fc > 0.0;
    if (c->filter) {
        double f = fc < 0.45 / dt ? fc : 0.45 / dt;  /* below Nyquist */
        double k = tan(M_PI * f * dt), q = 1.0 / sqrt(2.0), n = 1.0 / (1.0 + k / q + k * k);
        c->b0 = k * k * n;
        c->b1 = 2.0 * c->b0;
        c->b2 = c->b0;
        c->a1 = 2.0 * (k * k - 1.0) * n;
        c->a2 = (1.0 - k / q + k * k) * n;
    }
    c->temp_a = exp(-dt / tau_temp);
    c->temp_b = sqrt(1.0 - c->temp_a * c->temp_a);
}

/* The filter settled on the wrench w (a sensor that has been on). */
static void ft_settle(FtSensor *s, const FtSensorCoef *c, const double w[6]) {
    for (int i = 0; i < 6; i++) {
        s->z[i][1] = (c->b2 - c->a2) * w[i];
        s->z[i][0] = (c->b1 - c->a1) * w[i] + s->z[i][1];
    }
}

static double ft_filter(FtSensor *s, const FtSensorCoef *c, int i, double x) {
    if (!c->filter) return x;
    double y = c->b0 * x + s->z[i][0];
    s->z[i][0] = c->b1 * x - c->a1 * y + s->z[i][1];
    s->z[i][1] = c->b2 * x - c->a2 * y;
    return y;
}

static double ft_round(double x, double resolution) {
    return resolution > 0.0 ? round_half_away(x / resolution) * resolution : x;
}

#endif
