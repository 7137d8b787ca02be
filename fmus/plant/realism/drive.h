/* The joint drives between the controller's tau and the torque at the joint (SI: N.m, s).
 *
 *   tau (input, held over the communication step)
 *     -> command delay: a FIFO of whole physics steps (realism_command_delay)
 *     -> clamp to the motor limit (the drive's current limit)
 *     -> torque loop (realism_torque_loop): first order, or second order with natural frequency
 *        w = 2 pi f and damping zeta, discretised exactly for a zero-order-held command
 *     -> clamp again (a second-order loop overshoots)
 * The result is the motor torque at the joint, `tau_motor`.
 */
#ifndef PLANT_DRIVE_H
#define PLANT_DRIVE_H

#include <math.h>
#include "math_constants.h"
#include <string.h>

#define DRIVE_NJ 6
#define DRIVE_DELAY_MAX 1024 /* physics steps: 5 ms at the smallest physics_dt of 5 us */

typedef struct {              /* part of the FMU state */
    double fifo[DRIVE_DELAY_MAX][DRIVE_NJ];
    int head;                 /* slot of the oldest command */
    double x[DRIVE_NJ][2];    /* torque loop: torque (N.m) and its rate (N.m/s) */
} DriveState;

typedef struct {              /* constants from the parameters */
    int delay;                /* physics steps */
    int order[DRIVE_NJ];      /* 0: no loop, 1, 2 */
    double a1[DRIVE_NJ];      /* first order: x += a1 (u - x) */
    double phi[DRIVE_NJ][2][2], gam[DRIVE_NJ][2];  /* second order: x' = phi x + gam u */
    double lo[DRIVE_NJ], hi[DRIVE_NJ];
} DriveCoef;

/* exp(A h) of a 2x2 matrix by scaling and squaring of a Taylor series (A h small after scaling) */
static void drive_expm2(const double a[2][2], double h, double out[2][2]) {
    double m[2][2] = {{a[0][0] * h, a[0][1] * h}, {a[1][0] * h, a[1][1] * h}};
    double norm = fabs(m[0][0]) + fabs(m[0][1]) + fabs(m[1][0]) + fabs(m[1][1]);
    int s = 0;
    while (norm > 0.25) { norm *= 0.5; s++; }
    double sc = ldexp(1.0, -s);
    for (int i = 0; i < 2; i++) for (int j = 0; j < 2; j++) m[i][j] *= sc;
    double e[2][2] = {{1, 0}, {0, 1}}, term[2][2] = {{1, 0}, {0, 1}};
    for (int k = 1; k <= 14; k++) {
        double t[2][2];
        for (int i = 0; i < 2; i++)
            for (int j = 0; j < 2; j++) t[i][j] = (term[i][0] * m[0][j] + term[i][1] * m[1][j]) / k;
        memcpy(term, t, sizeof t);
        for (int i = 0; i < 2; i++) for (int j = 0; j < 2; j++) e[i][j] += term[i][j];
    }
    for (int q = 0; q < s; q++) {
        double t[2][2];
        for (int i = 0; i < 2; i++)
            for (int j = 0; j < 2; j++) t[i][j] = e[i][0] * e[0][j] + e[i][1] * e[1][j];
        memcpy(e, t, sizeof t);
    }
    memcpy(out, e, sizeof e);
}

/* bandwidth f (Hz, 0: no loop), order 1 or 2, damping zeta, physics step dt */
static void drive_setup(DriveCoef *c, int i, double f, int order, double zeta, double dt) {
    c->order[i] = f > 0.0 ? order : 0;
    double w = 2.0 * M_PI * f;
    c->a1[i] = 1.0 - exp(-w * dt);
    if (c->order[i] == 2) {
        double a[2][2] = {{0.0, 1.0}, {-w * w, -2.0 * zeta * w}};
        drive_expm2(a, dt, c->phi[i]);
        /* gam = A^-1 (phi - I) b with b = (0, w^2); det A = w^2 */
        double p01 = c->phi[i][0][1], p11 = c->phi[i][1][1] - 1.0;
        double inv[2][2] = {{a[1][1] / (w * w), -a[0][1] / (w * w)},
                            {-a[1][0] / (w * w), a[0][0] / (w * w)}};
        double r0 = p01 * w * w, r1 = p11 * w * w;  /* (phi - I) b */
        c->gam[i][0] = inv[0][0] * r0 + inv[0][1] * r1;
        c->gam[i][1] = inv[1][0] * r0 + inv[1][1] * r1;
    }
}

/* the drives hold `tau` from before the start: FIFO and loop full of it, at rest */
static void drive_prefill(DriveState *s, const double tau[DRIVE_NJ]) {
    for (int k = 0; k < DRIVE_DELAY_MAX; k++) memcpy(s->fifo[k], tau, sizeof s->fifo[k]);
    s->head = 0;
    for (int i = 0; i < DRIVE_NJ; i++) { s->x[i][0] = tau[i]; s->x[i][1] = 0.0; }
}

static double drive_clamp(double u, double lo, double hi) { return u < lo ? lo : (u > hi ? hi : u); }

/* One physics step: push the command, return the motor torque of each joint in out[]. */
static void drive_step(DriveState *s, const DriveCoef *c, const double cmd[DRIVE_NJ],
                       double out[DRIVE_NJ]) {
    double delayed[DRIVE_NJ];
    const double *u = cmd;
    if (c->delay > 0) {
        /* the FIFO holds the last `delay` commands; the oldest is applied now */
        int slot = s->head;
        memcpy(delayed, s->fifo[slot], sizeof delayed);
        memcpy(s->fifo[slot], cmd, sizeof s->fifo[slot]);
        s->head = (slot + 1) % c->delay;
        u = delayed;
    }
    for (int i = 0; i < DRIVE_NJ; i++) {
        double ui = drive_clamp(u[i], c->lo[i], c->hi[i]);
        double *x = s->x[i];
        if (c->order[i] == 1) {
            x[0] += c->a1[i] * (ui - x[0]);
        } else if (c->order[i] == 2) {
            double x0 = c->phi[i][0][0] * x[0] + c->phi[i][0][1] * x[1] + c->gam[i][0] * ui;
            double x1 = c->phi[i][1][0] * x[0] + c->phi[i][1][1] * x[1] + c->gam[i][1] * ui;
            x[0] = x0;
            x[1] = x1;
        } else {
            x[0] = ui;
            x[1] = 0.0;
        }
        out[i] = drive_clamp(x[0], c->lo[i], c->hi[i]);
    }
}

#endif
