/* The master's stepping loop in C: the same schedule as cosim/master.py's Python loop.
 *
 * The Python master builds the plan (which component sets which inputs from which outputs,
 * in which order, in every phase of the multirate cycle) and hands this loop the FMUs' own
 * fmi2SetReal / fmi2GetReal / fmi2DoStep entry points. Per base step k, phase ph = k mod L:
 *   pass 1: for each active component in order: set its early input runs, get its outputs;
 *   pass 2: set the late input runs;
 *   record the outputs every `every` steps;
 *   step every active component from t_k = k * base by its own h.
 * Events, progress and real-time pacing stay in Python, between calls.
 * Time is charged to components from one clock reading to the next, as in Python.
 */
#include <stddef.h>
#include <time.h>

typedef int (*SetRealFn)(void *, const unsigned *, size_t, const double *);
typedef int (*GetRealFn)(void *, const unsigned *, size_t, double *);
typedef int (*DoStepFn)(void *, double, double, int);

typedef struct {
    void *instance;
    SetRealFn set_real;
    GetRealFn get_real;
    DoStepFn do_step;
    double h;
    const unsigned *out_vr;
    size_t n_out;
    double *out;
} KComp;

typedef struct {          /* one fmi2SetReal: n inputs read from consecutive outputs */
    int comp;
    const unsigned *vr;
    size_t n;
    const double *src;
} KRun;

typedef struct {          /* a component's runs [run0, run1), then (pass 1) its outputs */
    int comp;
    int run0, run1;
} KOp;

typedef struct {
    int n_comps;
    KComp *comps;
    KRun *runs;
    int L;
    const int *p1_start;  /* pass-1 ops of phase ph: p1[p1_start[ph] .. p1_start[ph + 1]) */
    const KOp *p1;
    const int *p2_start;
    const KOp *p2;
    const int *do_start;
    const int *do_comp;
    double base;
    long every;
    const double *signals;
    const long *rec_idx;
    long n_rec;
    double *rec_data;     /* rows of (1 + n_rec) doubles: t, then the recorded outputs */
    long rec_cap;
    long rec_row;         /* in/out: next row */
    long long *acc_ns;    /* per component */
    /* out: where it failed */
    long fail_k;
    int fail_comp;
    int fail_call;        /* 0 fmi2SetReal, 1 fmi2GetReal, 2 fmi2DoStep */
    int fail_status;
} KPlan;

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
