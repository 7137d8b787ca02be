/* The master's stepping loop in C: the same schedule as the Python loop (cosim/stepping.py).
 *
 * The Python master builds the schedule (cosim/schedule.py: which component sets which inputs
 * from which outputs, in which order, in every phase of the multirate cycle); cosim/kernel.py
 * lays it out as a KPlan and hands this loop the FMUs' own fmi2SetReal / fmi2GetReal /
 * fmi2DoStep entry points. Per base step k, phase ph = k mod L:
 *   pass 1: for each active component in order: set its early input runs, get its outputs;
 *   pass 2: set the late input runs;
 *   record the recorded signal slots every `every` steps (the recording observer's fast path);
 *   step every active component from t_k = k * base by its own h.
 * Events, progress and real-time pacing stay in Python, between calls.
 * Time is charged to components from one clock reading to the next, as in Python.
 *
 * The structs are declared once, in cosim/kernel_layout.py, which generates kernel_plan.h.
 */
#include <time.h>

#include "kernel_plan.h"

/* Entry i of the layout table (sizeof / offsetof as compiled); 0 past its end. */
int cosim_kernel_layout(int i, const char **name, size_t *value) {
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

static int set_runs(KPlan *p, const KOp *op, long k) {
    KComp *c = &p->comps[op->comp];
    for (int r = op->run0; r < op->run1; r++) {
        const KRun *run = &p->runs[r];
        int st = c->set_real(c->instance, run->vr, run->n, run->src);
        if (st > 1) return fail(p, k, op->comp, 0, st);
    }
    return 0;
}

/* Steps k0 .. k1-1; returns 0, or 1 with fail_* set (steps before fail_k are complete). */
int cosim_kernel_run(KPlan *p, long k0, long k1) {
    for (long k = k0; k < k1; k++) {
        int ph = (int)(k % p->L);
        double t = (double)k * p->base;
        long long t_prev = now_ns(), t_now;
        for (int i = p->p1_start[ph]; i < p->p1_start[ph + 1]; i++) {
            const KOp *op = &p->p1[i];
            KComp *c = &p->comps[op->comp];
            if (set_runs(p, op, k)) return 1;
            int st = c->get_real(c->instance, c->out_vr, c->n_out, c->out);
            if (st > 1) return fail(p, k, op->comp, 1, st);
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
            if (st > 1) return fail(p, k, ci, 2, st);
            t_now = now_ns();
            p->acc_ns[ci] += t_now - t_prev;
            t_prev = t_now;
        }
    }
    return 0;
}
