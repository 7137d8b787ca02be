/* The master's stepping loop in C: the same schedule as the Python loop (python_loop.py).
 *
 * The Python master builds the schedule (cosim/schedule.py: which component sets which inputs
 * from which outputs, in which order, in every phase of the multirate cycle); c_loop.py
 * lays it out as a KPlan and hands this loop the FMUs' own fmi2Set/GetReal, fmi2Set/GetInteger,
 * fmi2Set/GetBoolean and fmi2DoStep entry points. Per base step k, phase ph = k mod L:
 *   pass 1: for each active component in order: set its early input runs, get its Real
 *           outputs, then its Integer and Boolean outputs (into the discrete vector, with
 *           their Real copies in the signal vector);
 *   pass 2: set the late input runs;
 *   record the recorded signal slots every `every` steps (the recording observer's fast path);
 *   step every active component from t_k = k * base by its own h.
 * Events, progress and real-time pacing stay in Python, between calls.
 * Time is charged to components from one clock reading to the next, as in Python.
 *
 * The structs are declared once, in c_loop_layout.py, which generates c_loop_plan.h.
 */
#include <time.h>

#include "c_loop_plan.h"

/* Entry i of the layout table (sizeof / offsetof as compiled); 0 past its end. */
int cosim_c_loop_layout(int i, const char **name, size_t *value) {
    if (i < 0 || i >= COSIM_PLAN_LAYOUT_N) return 0;
    *name = cosim_plan_layout_names[i];
    *value = cosim_plan_layout_values[i];
    return 1;
}

static long long now_ns(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (long long)ts.tv_sec * 1000000000LL + ts.tv_nsec;
}

static int fail(KPlan *p, long k, int comp, int call, int status) {
    p->fail_k = k;
    p->fail_comp = comp;
    p->fail_call = call;
    p->fail_status = status;
    return 1;
}

/* The Integer and Boolean runs [run1, run2) of an op: out of the Real-only path. */
__attribute__((noinline)) static int set_discrete_runs(KPlan *p, const KOp *op, long k) {
    KComp *c = &p->comps[op->comp];
    for (int r = op->run1; r < op->run2; r++) {
        const KRun *run = &p->runs[r];
        int integer = run->kind == 1;
        int st = (integer ? c->set_integer : c->set_boolean)(c->instance, run->vr, run->n,
                                                             run->isrc);
        if (st > 1) return fail(p, k, op->comp, integer ? CALL_SetInteger : CALL_SetBoolean, st);
    }
    return 0;
}

static int set_runs(KPlan *p, const KOp *op, long k) {
    KComp *c = &p->comps[op->comp];
    for (int r = op->run0; r < op->run1; r++) {
        const KRun *run = &p->runs[r];
        int st = c->set_real(c->instance, run->vr, run->n, run->src);
        if (st > 1) return fail(p, k, op->comp, CALL_SetReal, st);
    }
    return op->run2 > op->run1 ? set_discrete_runs(p, op, k) : 0;
}

/* A component's Integer and Boolean outputs, and their Real copies (Booleans as 0.0 / 1.0). */
__attribute__((noinline)) static int get_discrete(KPlan *p, int ci, long k) {
    KComp *c = &p->comps[ci];
    int st;
    if (c->n_int) {
        st = c->get_integer(c->instance, c->int_vr, c->n_int, c->discrete);
        if (st > 1) return fail(p, k, ci, CALL_GetInteger, st);
    }
    if (c->n_bool) {
        st = c->get_boolean(c->instance, c->bool_vr, c->n_bool, c->discrete + c->n_int);
        if (st > 1) return fail(p, k, ci, CALL_GetBoolean, st);
    }
    for (size_t j = 0; j < c->n_int; j++) c->copies[j] = (double)c->discrete[j];
    for (size_t j = c->n_int; j < c->n_int + c->n_bool; j++)
        c->copies[j] = c->discrete[j] != 0 ? 1.0 : 0.0;
    return 0;
}

/* Steps k0 .. k1-1; returns 0, or 1 with fail_* set (steps before fail_k are complete). */
int cosim_c_loop_run(KPlan *p, long k0, long k1) {
    for (long k = k0; k < k1; k++) {
        int ph = (int)(k % p->L);
        double t = (double)k * p->base;
        long long t_prev = now_ns(), t_now;
        for (int i = p->p1_start[ph]; i < p->p1_start[ph + 1]; i++) {
            const KOp *op = &p->p1[i];
            KComp *c = &p->comps[op->comp];
            if (set_runs(p, op, k)) return 1;
            int st = c->get_real(c->instance, c->out_vr, c->n_out, c->out);
            if (st > 1) return fail(p, k, op->comp, CALL_GetReal, st);
            if (op->discrete && get_discrete(p, op->comp, k)) return 1;
            t_now = now_ns();
            p->acc_ns[op->comp] += t_now - t_prev;
            t_prev = t_now;
        }
        for (int i = p->p2_start[ph]; i < p->p2_start[ph + 1]; i++) {
            if (set_runs(p, &p->p2[i], k)) return 1;
            t_now = now_ns();
            p->acc_ns[p->p2[i].comp] += t_now - t_prev;
            t_prev = t_now;
        }
        if (k % p->every == 0 && p->rec_row < p->rec_cap) {
            double *row = p->rec_data + p->rec_row * (1 + p->n_rec);
            row[0] = t;
            for (long j = 0; j < p->n_rec; j++) row[1 + j] = p->signals[p->rec_idx[j]];
            p->rec_row++;
        }
        t_prev = now_ns();
        for (int i = p->do_start[ph]; i < p->do_start[ph + 1]; i++) {
            int ci = p->do_comp[i];
            KComp *c = &p->comps[ci];
            int st = c->do_step(c->instance, t, c->h, 1);
            if (st > 1) return fail(p, k, ci, CALL_DoStep, st);
            t_now = now_ns();
            p->acc_ns[ci] += t_now - t_prev;
            t_prev = t_now;
        }
    }
    return 0;
}
