/* FMI 3.0 behind the stepping loops' FMI 2.0-shaped calls.
 *
 * Both stepping loops (cosim/stepping/python_loop.py and c_loop.c) call, per component, functions
 * with the signatures of fmi2Get/SetReal, fmi2Get/SetInteger, fmi2Get/SetBoolean and
 * fmi2DoStep. For an FMI 3.0 FMU these are the functions here, called with an A3 (the
 * adapter of one instance) as the component and the adapter's own value references: one per
 * scalar, i.e. one per element of an FMI 3 array (cosim/fmi3_model.py numbers them). So the
 * loops, the schedule and the FMI 2.0 path are unchanged, and an FMI 3 component costs one
 * more indirect call per FMI call.
 *
 * Values travel as the loops' kinds: Real (double) for Float32/Float64, UInt32, Int64 and
 * UInt64, Integer (int) for Int8..Int32, UInt8, UInt16 and Enumerations, Boolean (int) for
 * Boolean. Every conversion is exact or refused: a 64-bit integer beyond 2^53 in magnitude,
 * a double that is no Float32 or an integer out of range is an error of the call (status 3,
 * failed_reason 1, the adapter's value reference in failed_vr), never a rounded value.
 *
 * fmi3DoStep's eventHandlingNeeded, terminateSimulation and earlyReturn are kept in the
 * adapter; when any is set, the do-step returns A3_EVENT (above fmi2Discard, so a loop stops
 * there as at a failure) and Python handles the event (cosim/fmi3_events.py).
 */
#include <math.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

enum { T_FLOAT32, T_FLOAT64, T_INT8, T_UINT8, T_INT16, T_UINT16, T_INT32, T_UINT32, T_INT64,
       T_UINT64, T_BOOLEAN, N_TYPES };
#define A3_EVENT 16

typedef int (*GetFn)(void *, const unsigned *, size_t, void *, size_t);
typedef int (*SetFn)(void *, const unsigned *, size_t, const void *, size_t);
typedef int (*DoStepFn)(void *, double, double, bool, bool *, bool *, bool *, double *);

typedef struct {
    unsigned vr;      /* the FMI 3 value reference */
    int type;         /* T_* */
    unsigned elem;    /* this scalar's index in its variable */
    unsigned size;    /* the variable's element count (1: a scalar) */
    unsigned shadow;  /* input arrays: the shadow slot of element 0 */
    int round;        /* set to the nearest Float32 (a connection named "rounded") */
} A3Var;

typedef struct {
    void *instance;
    void *get[N_TYPES];
    void *set[N_TYPES];
    void *do_step;
    const A3Var *vars;   /* indexed by the adapter's value reference */
    double *shadow;      /* input arrays' elements as last set (an array is set whole) */
    unsigned char *scratch;  /* at least 8 bytes per element of every variable */
    unsigned *vr_scratch;    /* at least one per adapter value reference */
    int event, terminate, early;
    double last_time;
    int failed_type, failed_set, failed_reason;  /* 0: the FMU's status, 1: inexact value */
    unsigned failed_vr;
} A3;

static const double TWO53 = 9007199254740992.0;

/* element i of a buffer of type t as a double; 1 if not exact */
static int load(int t, const void *buf, size_t i, double *x) {
    switch (t) {
    case T_FLOAT32: *x = ((const float *)buf)[i]; return 0;
    case T_FLOAT64: *x = ((const double *)buf)[i]; return 0;
    case T_INT8: *x = ((const int8_t *)buf)[i]; return 0;
    case T_UINT8: *x = ((const uint8_t *)buf)[i]; return 0;
    case T_INT16: *x = ((const int16_t *)buf)[i]; return 0;
    case T_UINT16: *x = ((const uint16_t *)buf)[i]; return 0;
    case T_INT32: *x = ((const int32_t *)buf)[i]; return 0;
    case T_UINT32: *x = ((const uint32_t *)buf)[i]; return 0;
    case T_INT64: {
        int64_t v = ((const int64_t *)buf)[i];
        *x = (double)v;
        return v > (int64_t)TWO53 || v < -(int64_t)TWO53;
    }
    case T_UINT64: {
        uint64_t v = ((const uint64_t *)buf)[i];
        *x = (double)v;
        return v > (uint64_t)TWO53;
    }
    case T_BOOLEAN: *x = ((const bool *)buf)[i] ? 1.0 : 0.0; return 0;
    }
    return 1;
}

static int integral_in(double x, double lo, double hi) {
    return x == floor(x) && x >= lo && x <= hi;
}

/* x into element i of a buffer of type t; 1 if x is not a value of that type (with
 * ``round``, a Float32 takes the nearest one, unless x is beyond its range) */
static int store(int t, void *buf, size_t i, double x, int round) {
    switch (t) {
    case T_FLOAT32: {
        float f = (float)x;
        ((float *)buf)[i] = f;
        if (round) return isinf(f) && !isinf(x);
        return !((double)f == x || isnan(x));
    }
    case T_FLOAT64: ((double *)buf)[i] = x; return 0;
    case T_INT8: ((int8_t *)buf)[i] = (int8_t)x; return !integral_in(x, -128, 127);
    case T_UINT8: ((uint8_t *)buf)[i] = (uint8_t)x; return !integral_in(x, 0, 255);
    case T_INT16: ((int16_t *)buf)[i] = (int16_t)x; return !integral_in(x, -32768, 32767);
    case T_UINT16: ((uint16_t *)buf)[i] = (uint16_t)x; return !integral_in(x, 0, 65535);
    case T_INT32:
        if (!integral_in(x, -2147483648.0, 2147483647.0)) return 1;
        ((int32_t *)buf)[i] = (int32_t)x;
        return 0;
    case T_UINT32:
        if (!integral_in(x, 0, 4294967295.0)) return 1;
        ((uint32_t *)buf)[i] = (uint32_t)x;
        return 0;
    case T_INT64:
        if (!integral_in(x, -TWO53, TWO53)) return 1;
        ((int64_t *)buf)[i] = (int64_t)x;
        return 0;
    case T_UINT64:
        if (!integral_in(x, 0, TWO53)) return 1;
        ((uint64_t *)buf)[i] = (uint64_t)x;
        return 0;
    case T_BOOLEAN: ((bool *)buf)[i] = x != 0.0; return 0;
    }
    return 1;
}

static int failed(A3 *a, int t, int set, int reason, unsigned vr, int status) {
    a->failed_type = t;
    a->failed_set = set;
    a->failed_reason = reason;
    a->failed_vr = vr;
    return status;
}

/* Get n scalars (adapter value references vvr) as doubles into out; kind: 0 Real, 1 Integer
 * (out is int *), 2 Boolean (int *). Consecutive scalars of one type are one fmi3Get call,
 * consecutive elements of one array one call for the whole array. */
static int get_values(A3 *a, const unsigned *vvr, size_t n, void *out, int kind) {
    size_t i = 0;
    while (i < n) {
        const A3Var *v = &a->vars[vvr[i]];
        int t = v->type;
        size_t j = i + 1, first = 0, count;
        if (v->size == 1) {
            a->vr_scratch[0] = v->vr;
            while (j < n && a->vars[vvr[j]].size == 1 && a->vars[vvr[j]].type == t) {
                a->vr_scratch[j - i] = a->vars[vvr[j]].vr;
                j++;
            }
            count = j - i;
            if (kind == 0 && t == T_FLOAT64) {  /* straight into the signal vector */
                int st = ((GetFn)a->get[t])(a->instance, a->vr_scratch, count,
                                            (double *)out + i, count);
                if (st > 1) return failed(a, t, 0, 0, vvr[i], st);
                i = j;
                continue;
            }
            int st = ((GetFn)a->get[t])(a->instance, a->vr_scratch, count, a->scratch, count);
            if (st > 1) return failed(a, t, 0, 0, vvr[i], st);
        } else {
            while (j < n && a->vars[vvr[j]].vr == v->vr && a->vars[vvr[j]].type == t &&
                   a->vars[vvr[j]].elem == v->elem + (j - i))
                j++;
            count = j - i;
            first = v->elem;
            int st = ((GetFn)a->get[t])(a->instance, &v->vr, 1, a->scratch, v->size);
            if (st > 1) return failed(a, t, 0, 0, vvr[i], st);
        }
        for (size_t k = 0; k < count; k++) {
            double x;
            if (load(t, a->scratch, first + k, &x)) return failed(a, t, 0, 1, vvr[i + k], 3);
            if (kind == 0) {
                ((double *)out)[i + k] = x;
            } else {
                if (!integral_in(x, -2147483648.0, 2147483647.0))
                    return failed(a, t, 0, 1, vvr[i + k], 3);
                ((int *)out)[i + k] = (int)x;
            }
        }
        i = j;
    }
    return 0;
}

static int set_values(A3 *a, const unsigned *vvr, size_t n, const void *src, int kind) {
    size_t i = 0;
    while (i < n) {
        const A3Var *v = &a->vars[vvr[i]];
        int t = v->type;
        size_t j = i + 1;
        if (v->size == 1) {
            a->vr_scratch[0] = v->vr;
            while (j < n && a->vars[vvr[j]].size == 1 && a->vars[vvr[j]].type == t) {
                a->vr_scratch[j - i] = a->vars[vvr[j]].vr;
                j++;
            }
            if (kind == 0 && t == T_FLOAT64) {  /* straight from the signal vector */
                int st = ((SetFn)a->set[t])(a->instance, a->vr_scratch, j - i,
                                            (const double *)src + i, j - i);
                if (st > 1) return failed(a, t, 1, 0, vvr[i], st);
                i = j;
                continue;
            }
            for (size_t k = i; k < j; k++) {
                double x = kind == 0 ? ((const double *)src)[k] : (double)((const int *)src)[k];
                if (store(t, a->scratch, k - i, x, a->vars[vvr[k]].round))
                    return failed(a, t, 1, 1, vvr[k], 3);
            }
            int st = ((SetFn)a->set[t])(a->instance, a->vr_scratch, j - i, a->scratch, j - i);
            if (st > 1) return failed(a, t, 1, 0, vvr[i], st);
        } else {
            /* the elements asked for into the shadow, then the whole array from it */
            for (; j <= n; j++) {
                const A3Var *e = &a->vars[vvr[j - 1]];
                double x = kind == 0 ? ((const double *)src)[j - 1]
                                     : (double)((const int *)src)[j - 1];
                a->shadow[e->shadow + e->elem] = x;
                if (j == n || a->vars[vvr[j]].vr != v->vr) break;
            }
            const A3Var *first = v - v->elem;  /* an array's elements are consecutive */
            for (unsigned k = 0; k < v->size; k++)
                if (store(t, a->scratch, k, a->shadow[v->shadow + k], first[k].round))
                    return failed(a, t, 1, 1, vvr[i] - v->elem + k, 3);
            int st = ((SetFn)a->set[t])(a->instance, &v->vr, 1, a->scratch, v->size);
            if (st > 1) return failed(a, t, 1, 0, vvr[i], st);
        }
        i = j;
    }
    return 0;
}

/* One Float64 scalar (a single connection, a single output): straight through, no scratch. */
int a3_get_real(A3 *a, const unsigned *vr, size_t n, double *out) {
    if (n == 1) {
        const A3Var *v = &a->vars[vr[0]];
        if (v->type == T_FLOAT64 && v->size == 1) {
            int st = ((GetFn)a->get[T_FLOAT64])(a->instance, &v->vr, 1, out, 1);
            return st > 1 ? failed(a, T_FLOAT64, 0, 0, vr[0], st) : st;
        }
    }
    return get_values(a, vr, n, out, 0);
}
int a3_set_real(A3 *a, const unsigned *vr, size_t n, const double *src) {
    if (n == 1) {
        const A3Var *v = &a->vars[vr[0]];
        if (v->type == T_FLOAT64 && v->size == 1) {
            int st = ((SetFn)a->set[T_FLOAT64])(a->instance, &v->vr, 1, src, 1);
            return st > 1 ? failed(a, T_FLOAT64, 1, 0, vr[0], st) : st;
        }
    }
    return set_values(a, vr, n, src, 0);
}
int a3_get_integer(A3 *a, const unsigned *vr, size_t n, int *out) {
    return get_values(a, vr, n, out, 1);
}
int a3_set_integer(A3 *a, const unsigned *vr, size_t n, const int *src) {
    return set_values(a, vr, n, src, 1);
}
int a3_get_boolean(A3 *a, const unsigned *vr, size_t n, int *out) {
    return get_values(a, vr, n, out, 2);
}
int a3_set_boolean(A3 *a, const unsigned *vr, size_t n, const int *src) {
    return set_values(a, vr, n, src, 2);
}

int a3_do_step(A3 *a, double t, double h, int no_set_prior) {
    bool event = false, terminate = false, early = false;
    double last = t + h;
    int st = ((DoStepFn)a->do_step)(a->instance, t, h, no_set_prior != 0, &event, &terminate,
                                    &early, &last);
    a->event = event;
    a->terminate = terminate;
    a->early = early;
    a->last_time = last;
    if (st > 1) return failed(a, -1, 0, 0, 0, st);
    return event || terminate || early ? A3_EVENT : st;
}
