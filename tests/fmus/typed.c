/* typed: a stateless block with a port of every FMI 2.0 type (tests/fmus/typed.xml).
 *   y        = gain * x_in + n_in + (b_in ? 0.5 : 0) + 10 * mode     Real
 *   n_out    = 2 * n_in + mode                                       Integer
 *   mode_out = mode_in                                               Enumeration Mode (1..3)
 *   b_out    = !b_in                                                 Boolean
 *   text_len = bytes of label + bytes of tag                         Integer (String ports)
 */
#define N_REAL 3
#define N_INT 6
#define N_BOOL 2
#define N_STRING 3
#include "test_fmu.h"

enum { R_X_IN, R_GAIN, R_Y };
enum { I_N_IN, I_N_OUT, I_MODE, I_MODE_IN, I_MODE_OUT, I_TEXT_LEN };
enum { B_IN, B_OUT };
enum { S_CALL_LOG, S_LABEL, S_TAG };

static void model_start(Inst *m) {
    m->r[R_X_IN] = 0.0;
    m->r[R_GAIN] = 2.0;
    m->i[I_N_IN] = 0;
    m->i[I_MODE] = 1;
    m->i[I_MODE_IN] = 1;
    m->b[B_IN] = fmi2False;
    set_string(m, S_LABEL, "none");
    set_string(m, S_TAG, "");
    model_outputs(m);
}

static void model_outputs(Inst *m) {
    m->r[R_Y] = m->r[R_GAIN] * m->r[R_X_IN] + m->i[I_N_IN] + (m->b[B_IN] ? 0.5 : 0.0) +
                10.0 * m->i[I_MODE];
    m->i[I_N_OUT] = 2 * m->i[I_N_IN] + m->i[I_MODE];
    m->i[I_MODE_OUT] = m->i[I_MODE_IN];
    m->b[B_OUT] = m->b[B_IN] ? fmi2False : fmi2True;
    m->i[I_TEXT_LEN] = (fmi2Integer)(strlen(m->s[S_LABEL]) + strlen(m->s[S_TAG]));
}

static fmi2Status model_step(Inst *m, double t, double h) {
    (void)h;
    for (int k = I_MODE; k <= I_MODE_IN; k++) {
        if (m->i[k] < 1 || m->i[k] > 3) {
            say(m, fmi2Error, "t = %g: %s = %d is not an item of Mode (1..3)", t,
                k == I_MODE ? "mode" : "mode_in", m->i[k]);
            return fmi2Error;
        }
    }
    return fmi2OK;
}
