/* The mass-spring-damper of tests/fmi3/msd_core.h as an FMI 2.0 FMU (tests/fmus/msd2.xml). */
#define N_REAL 6
#define N_INT 0
#define N_BOOL 0
#define N_STRING 1
#include "test_fmu.h"
#include "msd_core.h"

enum { R_M, R_C, R_K, R_F, R_X, R_V };

static void model_start(Inst *m) {
    m->r[R_M] = 2.0;
    m->r[R_C] = 0.5;
    m->r[R_K] = 8.0;
    m->r[R_F] = 0.0;
    m->r[R_X] = 0.1;
    m->r[R_V] = 0.0;
}

static void model_outputs(Inst *m) { (void)m; }

static fmi2Status model_step(Inst *m, double t, double h) {
    (void)t;
    double s[2] = {m->r[R_X], m->r[R_V]};
    msd_rk4(s, m->r[R_F], m->r[R_M], m->r[R_C], m->r[R_K], h);
    m->r[R_X] = s[0];
    m->r[R_V] = s[1];
    return fmi2OK;
}
