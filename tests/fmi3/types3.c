/* Every FMI 3 type (tests/fmi3_fmus.py: types3): y_T = u_T, c_T counts the steps. */
typedef struct { int unused; } ModelState;
#include "fmi3_test_fmu.h"

static void model_start(Inst *m) { (void)m; }

#define FEED(T) m->v.y_##T = m->v.u_##T;
static void model_calc(Inst *m) {
    FEED(Float32) FEED(Float64) FEED(Int8) FEED(UInt8) FEED(Int16) FEED(UInt16) FEED(Int32)
    FEED(UInt32) FEED(Int64) FEED(UInt64) FEED(Boolean)
    m->v.mode_out = m->v.mode;
    m->v.label_len = (fmi3Int32)strlen(m->v.label.data);
    fmi3UInt32 sum = 0;
    for (size_t i = 0; i < m->v.blob.size; i++) sum += m->v.blob.data[i];
    m->v.blob_sum = sum;
}

#define COUNT(T) m->v.c_##T += 1;
static fmi3Status model_step(Inst *m, double t, double h, Step *r) {
    (void)t; (void)h; (void)r;
    COUNT(Float32) COUNT(Float64) COUNT(Int8) COUNT(UInt8) COUNT(Int16) COUNT(UInt16)
    COUNT(Int32) COUNT(UInt32) COUNT(Int64) COUNT(UInt64)
    m->v.c_Boolean = !m->v.c_Boolean;
    return fmi3OK;
}

static void model_update(Inst *m, bool *again, bool *terminate) { (void)m; (void)again;
                                                                  (void)terminate; }
