/* faulty: y = u + t, which fails on purpose (tests/fmus/faulty.xml): with fail_at >= 0, the
 * fmi2DoStep from t >= fail_at (fail_where 0) or fmi2ExitInitializationMode (fail_where 1)
 * returns fail_status (3 fmi2Error, 4 fmi2Fatal). Its call log shows what the master called
 * afterwards.
 */
#define N_REAL 3
#define N_INT 2
#define N_BOOL 0
#define N_STRING 1

static int fail_now(void *m, double t, int where);
#define MODEL_EXIT_INIT(m) (fail_now(m, 0.0, 1) ? (fmi2Status)(m)->i[0] : fmi2OK)
#include "test_fmu.h"

enum { R_FAIL_AT, R_U, R_Y };
enum { I_FAIL_STATUS, I_FAIL_WHERE };

static int fail_now(void *p, double t, int where) {
    Inst *m = (Inst *)p;
    if (m->r[R_FAIL_AT] < 0.0 || m->i[I_FAIL_WHERE] != where || t < m->r[R_FAIL_AT] - 1e-12)
        return 0;
    say(m, (fmi2Status)m->i[I_FAIL_STATUS], "failing on purpose at t = %g", t);
    return 1;
}

static void model_start(Inst *m) {
    m->r[R_FAIL_AT] = -1.0;
    m->r[R_U] = 0.0;
    m->i[I_FAIL_STATUS] = 3;
    m->i[I_FAIL_WHERE] = 0;
    model_outputs(m);
}

static void model_outputs(Inst *m) { m->r[R_Y] = m->r[R_U] + m->time; }

static fmi2Status model_step(Inst *m, double t, double h) {
    (void)h;
    return fail_now(m, t, 0) ? (fmi2Status)m->i[I_FAIL_STATUS] : fmi2OK;
}
