/* Arrays (tests/fmi3_fmus.py: array3): y = gain * u, pos += h u, k = (steps, -steps). */
typedef struct { int steps; } ModelState;
#include "fmi3_test_fmu.h"

#define N (sizeof(((Vars *)0)->u) / sizeof(fmi3Float64))

static void model_start(Inst *m) { (void)m; }

static void model_calc(Inst *m) {
    for (size_t i = 0; i < N; i++) m->v.y[i] = m->v.gain[i] * m->v.u[i];
    m->v.k[0] = m->s.steps;
    m->v.k[1] = -m->s.steps;
    for (int i = 0; i < 2; i++)
        for (int j = 0; j < 3; j++) m->v.grid[3 * i + j] = (fmi3Int16)(10 * (i + 1) + j + 1);
}

static fmi3Status model_step(Inst *m, double t, double h, Step *r) {
    (void)t; (void)r;
    for (size_t i = 0; i < N; i++) m->v.pos[i] += h * m->v.u[i];
    m->s.steps++;
    return fmi3OK;
}

static void model_update(Inst *m, bool *again, bool *terminate) { (void)m; (void)again;
                                                                  (void)terminate; }
