/* Harmonic-drive elasticity: a motor-side inertia per joint, integrated here, coupled to the
 * MuJoCo link through a spring K and a damper D (SI: rad, N.m, kg.m2; angles at the joint side).
 *
 *   motor:  J_m alpha = tau_m - tau_s          link: M(q) a + ... = tau_s + (contacts, friction)
 *   spring: tau_s = K (theta - q) + D (omega - v)
 *
 * The link's lightest modes (the wrist, K / J_link up to (1000 rad/s)^2) are too stiff for an
 * explicit coupling at a 1 ms physics step, so the spring is taken semi-implicitly, as MuJoCo's
 * Euler integrator takes its damping: with v' = v + dt a, omega' = omega + dt alpha,
 *   tau_s = K (theta - q) + (beta dt K + D)(omega' - v') = tau_pred + C (alpha - a),
 *   tau_pred = K (theta - q) + (beta dt K + D)(omega - v),  C = dt (beta dt K + D),  beta = 1/2.
 * Eliminating alpha from the motor's equation leaves, for the link,
 *   (M + diag(C J_m / (J_m + C))) a + ... = (J_m tau_pred + C tau_m) / (J_m + C),
 * i.e. an armature C J_m / (J_m + C) and an applied torque (qfrc_applied), exact for the linear
 * spring; then alpha = (tau_m - tau_pred + C a) / (J_m + C) with the link's a from MuJoCo. As
 * K -> infinity the armature tends to J_m and the torque to tau_m: the rigid joint of the MJCF.
 * beta = 1/2 is unconditionally stable and damps a mode of w dt = 0.44 (70 Hz at 1 ms) by a
 * numerical damping ratio of about 0.1 (README).
 */
#ifndef PLANT_ELASTIC_JOINT_H
#define PLANT_ELASTIC_JOINT_H

#define ELASTIC_NJ 6
#define ELASTIC_BETA 0.5

typedef struct {
    double theta[ELASTIC_NJ], omega[ELASTIC_NJ];  /* motor angle (rad), speed (rad/s), joint side */
    double tau_pred[ELASTIC_NJ];                  /* of the step in progress */
} ElasticState;

typedef struct {
    double k[ELASTIC_NJ], jm[ELASTIC_NJ], kb[ELASTIC_NJ], c[ELASTIC_NJ], armature[ELASTIC_NJ];
    double dt;
} ElasticCoef;

static void elastic_setup(ElasticCoef *e, int i, double k, double d, double jm, double dt) {
    e->dt = dt;
    e->k[i] = k;
    e->jm[i] = jm;
    e->kb[i] = ELASTIC_BETA * dt * k + d;
    e->c[i] = dt * e->kb[i];
    e->armature[i] = e->c[i] * jm / (jm + e->c[i]);
}

/* The spring loaded with `tau` (the link held against a load tau), at rest. */
static void elastic_hold(ElasticState *s, const ElasticCoef *e, int i, double q, double tau) {
    s->theta[i] = q + tau / e->k[i];
    s->omega[i] = 0.0;
}

/* Torque to apply to the link for this step, from the state before it. */
static double elastic_link_torque(ElasticState *s, const ElasticCoef *e, int i, double q,
                                  double v, double tau_m) {
    s->tau_pred[i] = e->k[i] * (s->theta[i] - q) + e->kb[i] * (s->omega[i] - v);
    return (e->jm[i] * s->tau_pred[i] + e->c[i] * tau_m) / (e->jm[i] + e->c[i]);
}

/* After the step: the motor follows, given the link's acceleration a of the step. */
static void elastic_advance(ElasticState *s, const ElasticCoef *e, int i, double tau_m, double a) {
    double alpha = (tau_m - s->tau_pred[i] + e->c[i] * a) / (e->jm[i] + e->c[i]);
    s->omega[i] += e->dt * alpha;
    s->theta[i] += e->dt * s->omega[i];
}

#endif
