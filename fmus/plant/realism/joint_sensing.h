/* Joint sensors (rad, rad/s) read every `every` physics steps: the output-side absolute
 * encoders (q, of the links) and the motor-side encoders (q_motor, of the rotors referred to the
 * joints: a motor encoder's counts times the gear ratio per joint revolution), one instance each.
 *
 * At each sample instant the sensor publishes what it acquired at the previous one (one sample
 * of delay: the reading travels to the controller during a sample), then acquires the
 * quantised position round(q / quantum) quantum and the velocity: the difference of the last
 * two acquired positions over the sample period, low-passed (first order, factor alpha). The
 * published values are held between instants.
 */
#ifndef PLANT_JOINT_SENSING_H
#define PLANT_JOINT_SENSING_H

#include <math.h>
#include "round_half_away.h"

#define JS_NJ 6

typedef struct {
    long count;                              /* physics steps since the last sample instant */
    double sample[JS_NJ], vel[JS_NJ];        /* acquired at the last instant */
    double q_pub[JS_NJ], qd_pub[JS_NJ];      /* published (acquired one instant earlier) */
} JointSensing;

typedef struct {
    int sampling;                            /* 0: q and qd read at the output time */
    long every;
    double period, alpha;
    double quantum[JS_NJ];                   /* rad per count; 0: not quantised */
} JointSensingCoef;

static double js_quantise(double q, double quantum) {
    return quantum > 0.0 ? round_half_away(q / quantum) * quantum : q;
}

/* A sensor that has been reading q0 at rest. */
static void js_start(JointSensing *s, const JointSensingCoef *c, const double q0[JS_NJ]) {
    s->count = 0;
    for (int i = 0; i < JS_NJ; i++) {
        s->sample[i] = s->q_pub[i] = js_quantise(q0[i], c->quantum[i]);
        s->vel[i] = s->qd_pub[i] = 0.0;
    }
}

/* After each physics step, with the true joint positions. */
static void js_step(JointSensing *s, const JointSensingCoef *c, const double q[JS_NJ]) {
    if (++s->count < c->every) return;
    s->count = 0;
    for (int i = 0; i < JS_NJ; i++) {
        s->q_pub[i] = s->sample[i];
        s->qd_pub[i] = s->vel[i];
        double acquired = js_quantise(q[i], c->quantum[i]);
        s->vel[i] += c->alpha * ((acquired - s->sample[i]) / c->period - s->vel[i]);
        s->sample[i] = acquired;
    }
}

#endif
