/* The mass-spring-damper of msd_core.h as an FMI 3.0 FMU (tests/fmi3_fmus.py: msd3). */
typedef struct { int unused; } ModelState;
#include "fmi3_test_fmu.h"
#include "msd_core.h"

static void model_start(Inst *m) { (void)m; }
static void model_calc(Inst *m) { (void)m; }

static fmi3Status model_step(Inst *m, double t, double h, Step *r) {
    (void)t; (void)r;
    double s[2] = {m->v.x, m->v.v};
    msd_rk4(s, m->v.F, m->v.m, m->v.c, m->v.k, h);
    m->v.x = s[0];
    m->v.v = s[1];
    return fmi3OK;
}

static void model_update(Inst *m, bool *again, bool *terminate) { (void)m; (void)again;
                                                                  (void)terminate; }
