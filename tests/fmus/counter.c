/* counter: counts its steps and integrates a rate; ends the simulation itself at stop_at
 * (tests/fmus/counter.xml).
 *   count  += 1 per fmi2DoStep, height = height(0) + rate * t (outputs with initial="exact":
 *             their start values may be set before initialisation; height is computed from the
 *             communication point, not summed, so that importers whose step sizes differ by
 *             rounding agree to it)
 *   odd     = count is odd
 * A step that would pass stop_at (>= 0) is refused with fmi2Discard, the time stays at its
 * start, and fmi2GetBooleanStatus(fmi2Terminated) says true, unless discard_only: then it is a
 * plain Discard (the FMU does not ask to end the simulation).
 */
#define N_REAL 4
#define N_INT 1
#define N_BOOL 2
#define N_STRING 1

static int start_height(void *m);
#define MODEL_EXIT_INIT(m) (start_height(m), fmi2OK)
#include "test_fmu.h"

enum { R_STOP_AT, R_RATE, R_HEIGHT, R_HEIGHT0 /* internal: height at initialisation */ };

static int start_height(void *p) {
    Inst *m = (Inst *)p;
    m->r[R_HEIGHT0] = m->r[R_HEIGHT] - m->r[R_RATE] * m->time;
    return 0;
}
enum { I_COUNT };
enum { B_DISCARD_ONLY, B_ODD };

static void model_start(Inst *m) {
    m->r[R_STOP_AT] = -1.0;
    m->r[R_RATE] = 1.0;
    m->r[R_HEIGHT] = 0.0;
    m->i[I_COUNT] = 0;
    m->b[B_DISCARD_ONLY] = fmi2False;
    model_outputs(m);
}

static void model_outputs(Inst *m) { m->b[B_ODD] = (m->i[I_COUNT] % 2) != 0; }

static fmi2Status model_step(Inst *m, double t, double h) {
    double stop = m->r[R_STOP_AT];
    if (stop >= 0.0 && t + h > stop + 1e-9 * h) {
        m->terminated = !m->b[B_DISCARD_ONLY];
        say(m, fmi2Warning, "t = %g: a step of %g s would pass stop_at = %g s", t, h, stop);
        return fmi2Discard;
    }
    m->i[I_COUNT] += 1;
    m->r[R_HEIGHT] = m->r[R_HEIGHT0] + m->r[R_RATE] * (t + h);
    return fmi2OK;
}
