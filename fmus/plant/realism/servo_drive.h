/* A joint's servo drive, rotor and harmonic drive, integrated at the drive's own rate inside
 * each physics step (SI; every angle, speed and torque referred to the joint side:
 * rotor angle = motor angle / gear ratio, torque at the output).
 *
 *   controller --(fieldbus: command_delay)--> drive:
 *     CiA 402 mode  torque   (CST, ros2_control effort):   tau_ref = tau_c
 *                   velocity (CSV, ros2_control velocity): tau_ref = tau_c + Kv e_v + I,
 *                               e_v = qd_ref - w_meas, I' = Kv / Tn e_v  (Tn = 0: no integral)
 *                   position (CSP, ros2_control position): as velocity with
 *                               e_v = qd_ref + Kp (q_ref - theta_meas) - w_meas
 *     (tau_c is the command's torque offset, CiA 402 object 0x60B2; qd_ref its velocity
 *     offset 0x60B1 in CSP)
 *     -> current (torque) loop: first or second order at its bandwidth, limited to the motor's
 *        torque, discretised exactly at the drive period
 *   rotor:  Jm w' = tau_m - tau_g - Tc sign(w) - Bm w      (no-load running friction)
 *   gear:   tau_g = T_el(theta - q) + T_h + D (w - v)        (harmonic_gear.h)
 *   link:   MuJoCo's, one physics step of h: M a + ... = tau_g (average over the step)
 * theta_meas is the motor encoder's reading (quantised), w_meas its difference over one drive
 * period through a first-order filter; the loops run every drive period dt (substeps of h).
 *
 * Coupling to the link. Within a physics step MuJoCo's semi-implicit Euler moves the link with
 * v1 = v + h a, q(t) = q + t v1 (t in [0, h]): linear in the link's acceleration a. So the
 * average gear torque over the step is, to first order, tau_bar(a) = tau_bar(0) + G a: one pass
 * of the substeps with a = 0 and its derivative in a (forward mode) give both. The link then
 * gets tau_bar(0) as an applied torque and -G (>= 0) as armature, which MuJoCo's constraint
 * solve and integrator include (implicit in the stiff gear, stable at any h); after MuJoCo's
 * step the substeps run again with the link's actual a and their result is kept. For the
 * linear parts this is exact; the nonlinear ones (friction, hysteresis, the stiffness segments)
 * differ between the two passes only within the step (README: convergence in h and dt).
 */
#ifndef PLANT_SERVO_DRIVE_H
#define PLANT_SERVO_DRIVE_H

#include <math.h>
#include <string.h>
#include "harmonic_gear.h"

#define SERVO_NJ 6
#define SERVO_FIFO_MAX 512   /* physics steps: command_delay 5 ms at physics_dt 10 us */
#define SERVO_RECORD_MAX 64  /* drive periods per physics step whose branches the prediction records */

enum { SERVO_TORQUE = 1, SERVO_VELOCITY = 2, SERVO_POSITION = 3 };

typedef struct {             /* one joint's constants */
    HarmonicGear gear;
    double d;                /* viscous damping across the gear, N.m.s/rad */
    double jm, tc, bm;       /* rotor inertia kg.m2, no-load Coulomb N.m, viscous N.m.s/rad */
    double dt_jm, slip;      /* drive period / jm; the speed the Coulomb friction takes in it */
    double kv, ki_dt, kp;    /* velocity P N.m.s/rad, integral (Kv/Tn) times the drive period
                              * N.m/rad, position 1/s */
    double quantum;          /* motor encoder count at the joint, rad (0: exact) */
    double inv_quantum;      /* 1 / quantum (0: exact) */
    double alpha;            /* velocity filter coefficient per drive period */
    int order;               /* current loop: 0 none, 1, 2 */
    double a1, phi[2][2], gam[2];
    double lo, hi;           /* current limit, N.m */
} ServoJoint;

typedef struct {
    int mode;                /* SERVO_* */
    int n;                   /* drive periods per physics step */
    double dt, h;            /* drive period, physics step, s */
    int delay;               /* fieldbus delay, physics steps */
    double inv_dt, inv_n;    /* 1 / dt, 1 / n */
    ServoJoint j[SERVO_NJ];
} ServoCoef;

typedef struct {             /* one joint's state (part of the FMU state) */
    double theta, omega;     /* rotor angle (rad), speed (rad/s) */
    double z;                /* hysteresis element's slip position, rad */
    double x[2];             /* current loop: torque, its rate */
    double integ;            /* velocity integral, N.m */
    double meas, wf;         /* last encoder reading, filtered speed */
    double tau_m;            /* motor torque of the last drive period, N.m */
} ServoJointState;

typedef struct {
    ServoJointState j[SERVO_NJ];
    double fifo[SERVO_FIFO_MAX][3][SERVO_NJ];  /* tau, qd_ref, q_ref */
    int head;
    double tau_bar0[SERVO_NJ], g[SERVO_NJ];    /* prediction for the coming physics step */
    double g_cache[SERVO_NJ];                  /* the last derivative computed ... */
    unsigned long g_digest[SERVO_NJ];          /* ... and the digest of its branches */
    double tau_gear[SERVO_NJ];                 /* average gear torque of the last step */
} ServoState;

static double servo_clamp(double u, double lo, double hi) { return u < lo ? lo : (u > hi ? hi : u); }


/* the motor encoder's reading of x (rad at the joint): whole counts, rounded half away from
 * zero (a long holds them) */
static inline __attribute__((always_inline)) double
servo_count_as(const ServoJoint *p, double x, int counted) {
    if (counted < 0 ? p->inv_quantum <= 0.0 : !counted) return x;
    double r = x * p->inv_quantum;
    /* copysign(0.5, r) is r >= 0 ? 0.5 : -0.5 but at r = -0, where both round to 0 */
    return (double)(long)(r + copysign(0.5, r)) * p->quantum;
}

/* counted: 1 a quantum is set, 0 none, -1 test it here */
static inline double servo_count(const ServoJoint *p, double x) { return servo_count_as(p, x, -1); }

/* The command the drives act on in the coming physics step (the fieldbus delay) */
static void servo_command(const ServoState *s, const ServoCoef *c, const double now[3][SERVO_NJ],
                          double out[3][SERVO_NJ]) {
    if (c->delay > 0) memcpy(out, s->fifo[s->head], sizeof(double) * 3 * SERVO_NJ);
    else memcpy(out, now, sizeof(double) * 3 * SERVO_NJ);
}

/* After the physics step: the fieldbus moves on by one physics step */
static void servo_push(ServoState *s, const ServoCoef *c, const double now[3][SERVO_NJ]) {
    if (c->delay <= 0) return;
    memcpy(s->fifo[s->head], now, sizeof(double) * 3 * SERVO_NJ);
    s->head = (s->head + 1) % c->delay;
}

/* Tangent of a joint's state with respect to the link's acceleration a over the step */
typedef struct { double theta, omega, z, x0, x1, integ, meas, wf; } ServoTangent;

/* One drive period of a joint's drive in three parts, which servo_loops runs in turn and
 * servo_pass_joints stage by stage for all joints. With t != NULL each part also carries the
 * derivative in the link's acceleration a (t->theta the derivative of theta); which way each
 * branch went is added to *sig (the derivative depends on nothing else).
 * First the encoder's reading of the rotor angle theta (returned) and the filtered speed, and
 * into *dwf the filtered speed's derivative. */
static inline __attribute__((always_inline)) double
servo_encoder_as(const ServoJoint *p, ServoJointState *st, ServoTangent *t, double theta,
                 double inv_dt, double *dwf, int counted) {
    double meas = servo_count_as(p, theta, counted);
    double w_raw = (meas - st->meas) * inv_dt;
    st->meas = meas;
    st->wf += p->alpha * (w_raw - st->wf);
    *dwf = 0.0;
    if (t) {  /* the quantiser's derivative taken as 1 */
        double dw_raw = (t->theta - t->meas) * inv_dt;
        t->meas = t->theta;
        t->wf += p->alpha * (dw_raw - t->wf);
        *dwf = t->wf;
    }
    return meas;
}

static inline __attribute__((always_inline)) double
servo_encoder(const ServoJoint *p, ServoJointState *st, ServoTangent *t, double theta,
              double inv_dt, double *dwf) {
    return servo_encoder_as(p, st, t, theta, inv_dt, dwf, -1);
}

/* Then the mode's loops (mode: SERVO_*): the torque reference (returned) within the current
 * limit, its derivative into *dref */
static inline __attribute__((always_inline)) double
servo_reference(int mode, const ServoJoint *p, ServoJointState *st, ServoTangent *t,
                const double cmd[3], double meas, double dwf, double *dref, unsigned *sig) {
    double ref = cmd[0];
    *dref = 0.0;
    if (mode != SERVO_TORQUE) {
        double ev = cmd[1] - st->wf, dev = -dwf;
        if (mode == SERVO_POSITION) {
            ev += p->kp * (cmd[2] - meas);
            if (t) dev -= p->kp * t->theta;
        }
        ref = cmd[0] + p->kv * ev + st->integ;
        if (t) *dref = p->kv * dev + t->integ;
        /* conditional integration: not while the torque saturates in the direction of ev */
        if (!((ref >= p->hi && ev > 0.0) || (ref <= p->lo && ev < 0.0))) {
            st->integ += p->ki_dt * ev;
            if (t) t->integ += p->ki_dt * dev;
        } else {
            *sig |= 1u;
        }
    }
    if (ref > p->hi || ref < p->lo) { ref = servo_clamp(ref, p->lo, p->hi); *dref = 0.0; *sig |= 2u; }
    return ref;
}

/* Last the current loop: the motor torque (returned), its derivative into *dtm.
 * The _as forms take what the joint's constants decide (whether the encoder counts, the current
 * loop's order: -1 read from p) as an argument, so that a caller that knows it for every joint
 * compiles without those tests. */
static inline __attribute__((always_inline)) double
servo_current_as(const ServoJoint *p, ServoJointState *st, ServoTangent *t, double ref,
                 double dref, double *dtm, unsigned *sig, int order) {
    if (order < 0) order = p->order;
    if (order == 1) {
        st->x[0] += p->a1 * (ref - st->x[0]);
        if (t) t->x0 += p->a1 * (dref - t->x0);
    } else if (order == 2) {
        double x0 = p->phi[0][0] * st->x[0] + p->phi[0][1] * st->x[1] + p->gam[0] * ref;
        double x1 = p->phi[1][0] * st->x[0] + p->phi[1][1] * st->x[1] + p->gam[1] * ref;
        st->x[0] = x0; st->x[1] = x1;
        if (t) {
            double d0 = p->phi[0][0] * t->x0 + p->phi[0][1] * t->x1 + p->gam[0] * dref;
            double d1 = p->phi[1][0] * t->x0 + p->phi[1][1] * t->x1 + p->gam[1] * dref;
            t->x0 = d0; t->x1 = d1;
        }
    } else {
        st->x[0] = ref; st->x[1] = 0.0;
        if (t) { t->x0 = dref; t->x1 = 0.0; }
    }
    double tm = st->x[0];
    if (t) *dtm = t->x0;
    if (tm > p->hi || tm < p->lo) { tm = servo_clamp(tm, p->lo, p->hi); if (t) *dtm = 0.0; *sig |= 4u; }
    st->tau_m = tm;
    return tm;
}

static inline __attribute__((always_inline)) double
servo_current(const ServoJoint *p, ServoJointState *st, ServoTangent *t, double ref,
              double dref, double *dtm, unsigned *sig) {
    return servo_current_as(p, st, t, ref, dref, dtm, sig, -1);
}

/* One drive period of joint i's drive: encoder reading of the rotor angle theta, filtered
 * speed, the mode's loops, the current loop. Returns the motor torque; with t != NULL also
 * its derivative in a into *dtm. */
static inline __attribute__((always_inline)) double
servo_loops(const ServoCoef *c, const ServoJoint *p, ServoJointState *st, ServoTangent *t,
            const double cmd[3], double theta, double inv_dt, double *dtm, unsigned *sig) {
    double dwf, dref;
    double meas = servo_encoder(p, st, t, theta, inv_dt, &dwf);
    double ref = servo_reference(c->mode, p, st, t, cmd, meas, dwf, &dref, sig);
    return servo_current(p, st, t, ref, dref, dtm, sig);
}

/* Joint i's drive periods over one physics step with the link at (q, v) at its start and
 * acceleration a; cmd = (tau_c, qd_ref, q_ref) of the joint. Advances *st; returns the average
 * gear torque on the link, with t != NULL its derivative in a into *dg, and in *sig a digest
 * of the branches taken (equal digests: equal derivatives). */
static inline __attribute__((always_inline)) double
servo_pass(const ServoCoef *c, const ServoJoint *p, ServoJointState *state, const double cmd[3],
           double q, double v, double a, int tangent, double *dg, unsigned long *sig) {
    const int n = c->n;
    const double dt = c->dt, h = c->h, v1 = v + h * a;
    double sum = 0.0, dsum = 0.0;
    unsigned long digest = 1469598103934665603ul;
    /* on local copies, which the compiler keeps in registers */
    ServoJointState local = *state, *st = &local;
    ServoTangent tan = {0}, *t = tangent ? &tan : NULL;
    double ql = q, dql = 0.0;  /* the link's angle at the period's start, its derivative */
    for (int k = 0; k < n; k++) {
        unsigned bits = 0;
        /* gear torque on the link at the start of the period */
        double phi = st->theta - ql, slope;
        int sticking, seg;
        double tg = gear_elastic(&p->gear, phi, &slope, &seg)
                    + gear_hysteresis(&p->gear, phi, &st->z, &sticking) + p->d * (st->omega - v1);
        double dtg = 0.0, dtm = 0.0;
        sum += tg;
        if (t) {
            double dphi = t->theta - dql;
            if (!sticking) t->z = dphi;
            dtg = slope * dphi + (sticking ? p->gear.kf * (dphi - t->z) : 0.0)
                  + p->d * (t->omega - h);
            dsum += dtg;
        }
        double tm = servo_loops(c, p, st, t, cmd, st->theta, c->inv_dt, &dtm, &bits);
        /* the rotor: semi-implicit Euler, Coulomb friction exact (it sticks when it can hold) */
        double w = st->omega + p->dt_jm * (tm - tg - p->bm * st->omega);
        double dw = t ? t->omega + p->dt_jm * (dtm - dtg - p->bm * t->omega) : 0.0;
        double slip = p->slip;
        if (fabs(w) <= slip) { w = 0.0; dw = 0.0; bits |= 8u; }
        else w -= w > 0.0 ? slip : -slip;
        st->omega = w;
        st->theta += dt * w;
        if (t) { t->omega = dw; t->theta += dt * dw; }
        ql += dt * v1;
        dql += dt * h;
        if (sig) {
            bits |= (unsigned)seg << 4 | (unsigned)sticking << 6;
            digest = (digest ^ bits) * 1099511628211ul;  /* FNV-1a */
        }
    }
    *state = local;
    if (t) *dg = dsum * c->inv_n;
    if (sig) *sig = digest;
    return sum * c->inv_n;
}

/* One physics step of joint i kept (the link's actual acceleration a) */
static double servo_substeps(const ServoCoef *c, const ServoJoint *p, ServoJointState *st,
                             const double cmd[3], double q, double v, double a) {
    return servo_pass(c, p, st, cmd, q, v, a, 0, NULL, NULL);
}

/* The coming physics step of joint i predicted with the link unaccelerated, on a copy of the
 * state: its average gear torque, and into *g the derivative in a. The derivative depends only
 * on which way the branches went; *cache holds the last one computed and its digest. */
static double servo_predict_joint(const ServoCoef *c, const ServoJoint *p,
                                  const ServoJointState *st, const double cmd[3], double q,
                                  double v, double *g, double cache[1], unsigned long *digest) {
    ServoJointState tmp = *st;
    unsigned long sig;
    double tau = servo_pass(c, p, &tmp, cmd, q, v, 0.0, 0, NULL, &sig);
    if (sig != *digest) {
        tmp = *st;
        servo_pass(c, p, &tmp, cmd, q, v, 0.0, 1, &cache[0], NULL);
        *digest = sig;
    }
    *g = cache[0];
    return tau;
}

/* The same drive periods for all joints at once, as servo_pass without the tangent: each
 * joint's arithmetic is servo_pass's, in its order, but the joints advance side by side, stage by
 * stage, within each period. One joint's period is one long chain of dependent operations (the
 * encoder, the loops, the rotor), so run alone it waits on each result; six independent chains
 * next to each other keep the processor busy. From the joints' state `state`, the state after
 * the step into out (NULL: not kept; out may be state). a == NULL: the links unaccelerated;
 * sig != NULL: each joint's digest of its branches, and with rec != NULL the branches of each
 * period (rec[k][i], c->n <= SERVO_RECORD_MAX). The average gear torques into tau. mode is
 * c->mode; known: every joint as servo_joints_known says. */
static inline __attribute__((always_inline)) void
servo_pass_joints_mode(const int mode, const int known, const ServoCoef *c,
                       const ServoJointState state[SERVO_NJ], ServoJointState *out,
                       const double cmd[3][SERVO_NJ], const double q[SERVO_NJ],
                       const double v[SERVO_NJ], const double *a, double tau[SERVO_NJ],
                       unsigned long *sig, unsigned char (*rec)[SERVO_NJ]) {
    const int n = c->n;
    const double dt = c->dt, h = c->h, inv_dt = c->inv_dt;
    ServoJointState st[SERVO_NJ];
    double v1[SERVO_NJ], ql[SERVO_NJ], sum[SERVO_NJ], tg[SERVO_NJ], c3[SERVO_NJ][3];
    unsigned long digest[SERVO_NJ];
    unsigned bits[SERVO_NJ];
    for (int i = 0; i < SERVO_NJ; i++) {
        st[i] = state[i];
        v1[i] = v[i] + h * (a ? a[i] : 0.0);
        ql[i] = q[i];
        sum[i] = 0.0;
        digest[i] = 1469598103934665603ul;
        c3[i][0] = cmd[0][i]; c3[i][1] = cmd[1][i]; c3[i][2] = cmd[2][i];
    }
    for (int k = 0; k < n; k++) {
        double meas[SERVO_NJ], zero;  /* zero: the derivatives, none here */
        for (int i = 0; i < SERVO_NJ; i++) {  /* the gears' torques at the period's start, the encoders */
            const ServoJoint *p = &c->j[i];
            double phi = st[i].theta - ql[i], slope;
            int sticking, seg;
            tg[i] = gear_elastic(&p->gear, phi, &slope, &seg)
                    + gear_hysteresis_as(&p->gear, phi, &st[i].z, &sticking, known ? 1 : -1)
                    + p->d * (st[i].omega - v1[i]);
            sum[i] += tg[i];
            bits[i] = (unsigned)seg << 4 | (unsigned)sticking << 6;
            meas[i] = servo_encoder_as(p, &st[i], NULL, st[i].theta, inv_dt, &zero, known ? 1 : -1);
        }
        for (int i = 0; i < SERVO_NJ; i++) {  /* the modes' loops, the current loops, the rotors */
            const ServoJoint *p = &c->j[i];
            double ref = servo_reference(mode, p, &st[i], NULL, c3[i], meas[i], 0.0, &zero, &bits[i]);
            double tm = servo_current_as(p, &st[i], NULL, ref, 0.0, NULL, &bits[i], known ? 2 : -1);
            double w = st[i].omega + p->dt_jm * (tm - tg[i] - p->bm * st[i].omega);
            double slip = p->slip;
            if (fabs(w) <= slip) { w = 0.0; bits[i] |= 8u; }
            else w -= w > 0.0 ? slip : -slip;
            st[i].omega = w;
            st[i].theta += dt * w;
            ql[i] += dt * v1[i];
            if (sig) {
                digest[i] = (digest[i] ^ bits[i]) * 1099511628211ul;  /* FNV-1a */
                if (rec) rec[k][i] = (unsigned char)bits[i];
            }
        }
    }
    for (int i = 0; i < SERVO_NJ; i++) {
        if (out) out[i] = st[i];
        tau[i] = sum[i] * c->inv_n;
        if (sig) sig[i] = digest[i];
    }
}

/* Whether every joint is as the realistic preset has it: an encoder that counts, the gear's
 * hysteresis, a second-order current loop */
static int servo_joints_known(const ServoCoef *c) {
    for (int i = 0; i < SERVO_NJ; i++) {
        const ServoJoint *p = &c->j[i];
        if (!(p->inv_quantum > 0.0) || !(p->gear.th > 0.0 && p->gear.kf > 0.0) || p->order != 2) return 0;
    }
    return 1;
}

/* servo_pass_joints_mode with the mode a constant in each case, and the joints' constants that
 * decide a branch too when they are the realistic preset's: the compiler drops the other modes'
 * and configurations' tests from the stages */
static inline __attribute__((always_inline)) void
servo_pass_joints(const ServoCoef *c, const ServoJointState state[SERVO_NJ], ServoJointState *out,
                  const double cmd[3][SERVO_NJ], const double q[SERVO_NJ],
                  const double v[SERVO_NJ], const double *a, double tau[SERVO_NJ],
                  unsigned long *sig, unsigned char (*rec)[SERVO_NJ]) {
    if (servo_joints_known(c)) {
        switch (c->mode) {
        case SERVO_TORQUE: servo_pass_joints_mode(SERVO_TORQUE, 1, c, state, out, cmd, q, v, a, tau, sig, rec); return;
        case SERVO_VELOCITY: servo_pass_joints_mode(SERVO_VELOCITY, 1, c, state, out, cmd, q, v, a, tau, sig, rec); return;
        case SERVO_POSITION: servo_pass_joints_mode(SERVO_POSITION, 1, c, state, out, cmd, q, v, a, tau, sig, rec); return;
        default: break;
        }
    }
    switch (c->mode) {
    case SERVO_TORQUE: servo_pass_joints_mode(SERVO_TORQUE, 0, c, state, out, cmd, q, v, a, tau, sig, rec); break;
    case SERVO_VELOCITY: servo_pass_joints_mode(SERVO_VELOCITY, 0, c, state, out, cmd, q, v, a, tau, sig, rec); break;
    case SERVO_POSITION: servo_pass_joints_mode(SERVO_POSITION, 0, c, state, out, cmd, q, v, a, tau, sig, rec); break;
    default: servo_pass_joints_mode(c->mode, 0, c, state, out, cmd, q, v, a, tau, sig, rec); break;
    }
}

/* The derivative in a of joint i's average gear torque over the predicted step (a = 0), from
 * the branches its value pass took, recorded period by period in rec (bits as in servo_pass):
 * servo_pass's tangent statements alone, in their order, so the same bits as servo_pass with
 * the tangent, without the value arithmetic and its tests run a second time. */
static double servo_tangent(const ServoCoef *c, const ServoJoint *p,
                            const unsigned char rec[][SERVO_NJ], int i) {
    const double dt = c->dt, h = c->h, inv_dt = c->inv_dt;
    ServoTangent t = {0};
    double dql = 0.0, dsum = 0.0;
    for (int k = 0; k < c->n; k++) {
        unsigned bits = rec[k][i];
        unsigned seg = bits >> 4 & 3u;
        int sticking = bits >> 6 & 1u;
        double slope = seg == 0 ? p->gear.k1 : (seg == 1 ? p->gear.k2 : p->gear.k3);
        /* the gear */
        double dphi = t.theta - dql;
        if (!sticking) t.z = dphi;
        double dtg = slope * dphi + (sticking ? p->gear.kf * (dphi - t.z) : 0.0) + p->d * (t.omega - h);
        dsum += dtg;
        /* the encoder */
        double dw_raw = (t.theta - t.meas) * inv_dt;
        t.meas = t.theta;
        t.wf += p->alpha * (dw_raw - t.wf);
        /* the mode's loops */
        double dref = 0.0;
        if (c->mode != SERVO_TORQUE) {
            double dev = -t.wf;
            if (c->mode == SERVO_POSITION) dev -= p->kp * t.theta;
            dref = p->kv * dev + t.integ;
            if (!(bits & 1u)) t.integ += p->ki_dt * dev;
        }
        if (bits & 2u) dref = 0.0;
        /* the current loop */
        if (p->order == 1) {
            t.x0 += p->a1 * (dref - t.x0);
        } else if (p->order == 2) {
            double d0 = p->phi[0][0] * t.x0 + p->phi[0][1] * t.x1 + p->gam[0] * dref;
            double d1 = p->phi[1][0] * t.x0 + p->phi[1][1] * t.x1 + p->gam[1] * dref;
            t.x0 = d0; t.x1 = d1;
        } else {
            t.x0 = dref; t.x1 = 0.0;
        }
        double dtm = bits & 4u ? 0.0 : t.x0;
        /* the rotor */
        double dw = bits & 8u ? 0.0 : t.omega + p->dt_jm * (dtm - dtg - p->bm * t.omega);
        t.omega = dw;
        t.theta += dt * dw;
        dql += dt * h;
    }
    return dsum * c->inv_n;
}

/* One physics step of every joint kept (the links' actual accelerations a): servo_substeps of
 * each joint, the average gear torques into tau */
static void servo_substeps_joints(const ServoCoef *c, ServoJointState st[SERVO_NJ],
                                  const double cmd[3][SERVO_NJ], const double q[SERVO_NJ],
                                  const double v[SERVO_NJ], const double a[SERVO_NJ],
                                  double tau[SERVO_NJ]) {
    servo_pass_joints(c, st, st, cmd, q, v, a, tau, NULL, NULL);
}

/* The coming physics step of every joint predicted: servo_predict_joint of each joint (the
 * average gear torques into tau, the derivatives into g, through each joint's cache) */
static void servo_predict_joints(const ServoCoef *c, const ServoJointState st[SERVO_NJ],
                                 const double cmd[3][SERVO_NJ], const double q[SERVO_NJ],
                                 const double v[SERVO_NJ], double tau[SERVO_NJ],
                                 double g[SERVO_NJ], double cache[SERVO_NJ],
                                 unsigned long digest[SERVO_NJ]) {
    unsigned long sig[SERVO_NJ];
    unsigned char rec[SERVO_RECORD_MAX][SERVO_NJ];
    const int replay = c->n <= SERVO_RECORD_MAX;
    servo_pass_joints(c, st, NULL, cmd, q, v, NULL, tau, sig, replay ? rec : NULL);  /* the state stays */
    for (int i = 0; i < SERVO_NJ; i++) {
        if (sig[i] != digest[i]) {
            if (replay) {
                cache[i] = servo_tangent(c, &c->j[i], rec, i);
            } else {
                double c3[3] = {cmd[0][i], cmd[1][i], cmd[2][i]};
                ServoJointState one = st[i];
                servo_pass(c, &c->j[i], &one, c3, q[i], v[i], 0.0, 1, &cache[i], NULL);
            }
            digest[i] = sig[i];
        }
        g[i] = cache[i];
    }
}

/* The joint held still by its drive before t = 0 with the link carrying tau: the gear wound,
 * the current loop at tau, the encoder settled */
static void servo_hold(const ServoJoint *p, ServoJointState *st, double q, double tau) {
    st->theta = q + gear_deflection(&p->gear, tau);
    st->omega = 0.0;
    st->z = st->theta - q;
    st->x[0] = tau; st->x[1] = 0.0;
    st->tau_m = tau;
    st->meas = servo_count(p, st->theta);
    st->wf = 0.0;
}

/* current loop at bandwidth f (Hz, 0: none), order 1 or 2, damping zeta, period dt */
static void servo_current_loop(ServoJoint *p, double f, int order, double zeta, double dt,
                               void (*expm2)(const double[2][2], double, double[2][2])) {
    p->order = f > 0.0 ? order : 0;
    double w = 2.0 * M_PI * f;
    p->a1 = 1.0 - exp(-w * dt);
    if (p->order == 2) {
        double a[2][2] = {{0.0, 1.0}, {-w * w, -2.0 * zeta * w}};
        expm2(a, dt, p->phi);
        /* gam = A^-1 (phi - I) b, b = (0, w^2), det A = w^2 */
        double r0 = p->phi[0][1] * w * w, r1 = (p->phi[1][1] - 1.0) * w * w;
        p->gam[0] = (a[1][1] * r0 - a[0][1] * r1) / (w * w);
        p->gam[1] = (-a[1][0] * r0 + a[0][0] * r1) / (w * w);
    }
}

#endif
