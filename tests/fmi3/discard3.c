/* fmi3Discard (tests/fmi3_fmus.py: discard3): y = t until t_discard. */
typedef struct { int unused; } ModelState;
#include "fmi3_test_fmu.h"

static void model_start(Inst *m) { (void)m; }
static void model_calc(Inst *m) { m->v.y = m->time; }

static fmi3Status model_step(Inst *m, double t, double h, Step *r) {
    if (t + 0.5 * h >= m->v.t_discard) {
        r->terminate = m->v.terminate;
        r->last_time = t;
        logf_(m, fmi3Discard, "cannot step past t = %g", m->v.t_discard);
        return fmi3Discard;
    }
    return fmi3OK;
}

static void model_update(Inst *m, bool *again, bool *terminate) { (void)m; (void)again;
                                                                  (void)terminate; }
