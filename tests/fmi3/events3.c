/* Events with early return (tests/fmi3_fmus.py: events3): x grows at `rate`; reaching
 * `threshold` is an event, at which x drops by threshold and count grows. With event mode the
 * FMU returns early at the crossing (when allowed) and the importer's event mode does the
 * drop; without it the FMU does the drop itself at the end of the step. */
#include <stdbool.h>
typedef struct { bool pending; } ModelState;
#include "fmi3_test_fmu.h"

static void model_start(Inst *m) { (void)m; }
static void model_calc(Inst *m) { (void)m; }

static void drop(Inst *m, double t) {
    m->v.x -= m->v.threshold;
    m->v.count++;
    m->v.last_event = t;
}

static fmi3Status model_step(Inst *m, double t, double h, Step *r) {
    if (m->s.pending) {  /* the importer did not handle the event it was asked to */
        logf_(m, fmi3Error, "fmi3DoStep at t = %g: the event at t = %g was not handled",
              t, m->v.last_event);
        return fmi3Error;
    }
    double x1 = m->v.x + m->v.rate * h;
    if (x1 < m->v.threshold) {
        m->v.x = x1;
        return fmi3OK;
    }
    double tc = t + (m->v.threshold - m->v.x) / m->v.rate;  /* the crossing, in (t, t + h] */
    if (m->event_mode_used && m->early_return_allowed && tc < t + h) {
        m->v.x = m->v.threshold;
        r->early = true;
        r->last_time = tc;
    } else {
        m->v.x = x1;
        tc = t + h;
    }
    if (m->event_mode_used) {
        m->s.pending = true;
        m->v.last_event = tc;
        r->event = true;
    } else {
        drop(m, tc);
        r->terminate = m->v.stop_after > 0 && m->v.count >= m->v.stop_after;
    }
    return fmi3OK;
}

static void model_update(Inst *m, bool *again, bool *terminate) {
    if (m->s.pending) {
        m->s.pending = false;
        drop(m, m->v.last_event);
        *again = m->v.x >= m->v.threshold;  /* another drop due at the same instant */
        m->s.pending = *again;
    }
    *terminate = m->v.stop_after > 0 && m->v.count >= m->v.stop_after;
}
