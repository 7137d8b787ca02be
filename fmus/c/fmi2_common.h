/* Shared pieces of the project's hand-written FMI 2.0 Co-Simulation slaves.
 *
 * Include once, after "fmi2Functions.h", in the FMU's single C file that defines the FMI
 * functions. It provides:
 *   - fmu_log(): printf-style logging through the importer's callback (respects loggingOn);
 *   - the life-cycle state machine values used by every slave;
 *   - the optional FMI functions this project does not support (directional derivatives,
 *     serialisation, input derivatives, asynchronous stepping), answering fmi2Error;
 *   - the checks, get/set loops and FMI function bodies that are the same in every slave.
 */
#ifndef FMU_COMMON_H
#define FMU_COMMON_H

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <math.h>

typedef enum { FMU_INSTANTIATED, FMU_INITIALIZING, FMU_STEPPING, FMU_TERMINATED } FmuPhase;

typedef struct {
    const fmi2CallbackFunctions *cb;
    char *name;
    int logging_on;
} FmuLogger;

static void fmu_log(const FmuLogger *lg, fmi2Status status, const char *category,
                    const char *fmt, ...) {
    if (!lg || !lg->cb || !lg->cb->logger) return;
    if (!lg->logging_on && status < fmi2Warning) return;
    char msg[1024];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    /* the message goes through "%s" so that '%' in it is never read as a format */
    lg->cb->logger(lg->cb->componentEnvironment, lg->name, status, category, "%s", msg);
}

static char *fmu_strdup(const char *s) {
    size_t n = strlen(s ? s : "") + 1;
    char *d = (char *)malloc(n);
    if (d) memcpy(d, s ? s : "", n);
    return d;
}

/* True when h is n >= 1 whole sample periods ts (to 1e-6 of ts); n is returned. */
static int fmu_whole_steps(double h, double ts, long *n) {
    if (!(ts > 0.0) || !(h > 0.0)) return 0;
    long k = lround(h / ts);
    *n = k;
    return k >= 1 && fabs((double)k * ts - h) <= 1e-6 * ts;
}

/* ---- shared checks and FMI function bodies --------------------------------------------- */

/* Variable kinds of a slave's Real table (what its generated config header writes). */
enum { FMU_KIND_PARAMETER = 0, FMU_KIND_INPUT = 1, FMU_KIND_OUTPUT = 2 };

/* A slave's variable tables, for the shared set loops. Value references are 0 .. n-1. */
typedef struct {
    size_t n_real, n_int;
    const char *const *real_names;
    const int *real_kind;            /* FMU_KIND_* */
    const char *const *int_names;    /* every Integer is a parameter */
    const int *int_min, *int_max;    /* Integer range, or NULL for none */
    const char *locked_format;       /* logged with the name for a parameter set too late */
} FmuVariables;

static int fmu_parameters_locked(FmuPhase phase) {
    return phase == FMU_STEPPING || phase == FMU_TERMINATED;
}

static fmi2Status fmu_unknown_vr(const FmuLogger *lg, const char *type, fmi2ValueReference vr) {
    fmu_log(lg, fmi2Error, "logStatusError", "no %s with value reference %u", type, vr);
    return fmi2Error;
}

/* fmi2Instantiate's common checks; 0 (and logged) when the instance is refused. */
static int fmu_instance_accepted(const fmi2CallbackFunctions *cb, fmi2String name, fmi2Type type,
                                 fmi2String guid, const char *model_guid, fmi2Boolean logging_on) {
    FmuLogger lg = {cb, (char *)name, logging_on};
    if (type != fmi2CoSimulation) {
        fmu_log(&lg, fmi2Error, "logStatusError", "only Co-Simulation is supported");
        return 0;
    }
    if (!guid || strcmp(guid, model_guid) != 0) {
        fmu_log(&lg, fmi2Error, "logStatusError", "GUID %s does not match %s",
                guid ? guid : "(null)", model_guid);
        return 0;
    }
    return 1;
}

static void fmu_logger_init(FmuLogger *lg, const fmi2CallbackFunctions *cb, fmi2String name,
                            fmi2Boolean logging_on) {
    lg->cb = cb;
    lg->name = fmu_strdup(name);
    lg->logging_on = logging_on;
}

static fmi2Status fmu_get_reals(const FmuLogger *lg, size_t n, const double *r,
                                const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    for (size_t k = 0; k < nvr; k++) {
        if (vr[k] >= n) return fmu_unknown_vr(lg, "Real", vr[k]);
        value[k] = r[vr[k]];
    }
    return fmi2OK;
}

static fmi2Status fmu_get_ints(const FmuLogger *lg, size_t n, const fmi2Integer *iv,
                               const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    for (size_t k = 0; k < nvr; k++) {
        if (vr[k] >= n) return fmu_unknown_vr(lg, "Integer", vr[k]);
        value[k] = iv[vr[k]];
    }
    return fmi2OK;
}

/* Refuses unknown references, non-finite values, outputs, and parameters after initialisation;
 * stops at the first refused value, as the earlier ones are already written. */
static fmi2Status fmu_set_reals(const FmuLogger *lg, const FmuVariables *vars, FmuPhase phase,
                                double *r, const fmi2ValueReference vr[], size_t nvr,
                                const fmi2Real value[]) {
    for (size_t k = 0; k < nvr; k++) {
        fmi2ValueReference i = vr[k];
        if (i >= vars->n_real) return fmu_unknown_vr(lg, "Real", i);
        const char *name = vars->real_names[i];
        if (!isfinite(value[k])) {
            fmu_log(lg, fmi2Error, "logStatusError", "%s: non-finite value %g refused", name,
                    value[k]);
            return fmi2Error;
        }
        if (vars->real_kind[i] == FMU_KIND_OUTPUT) {
            fmu_log(lg, fmi2Error, "logStatusError", "%s cannot be set (it is an output)", name);
            return fmi2Error;
        }
        if (vars->real_kind[i] == FMU_KIND_PARAMETER && fmu_parameters_locked(phase)) {
            fmu_log(lg, fmi2Error, "logStatusError", vars->locked_format, name);
            return fmi2Error;
        }
        r[i] = value[k];
    }
    return fmi2OK;
}

static fmi2Status fmu_set_ints(const FmuLogger *lg, const FmuVariables *vars, FmuPhase phase,
                               fmi2Integer *iv, const fmi2ValueReference vr[], size_t nvr,
                               const fmi2Integer value[]) {
    for (size_t k = 0; k < nvr; k++) {
        fmi2ValueReference i = vr[k];
        if (i >= vars->n_int) return fmu_unknown_vr(lg, "Integer", i);
        const char *name = vars->int_names[i];
        if (fmu_parameters_locked(phase)) {
            fmu_log(lg, fmi2Error, "logStatusError", vars->locked_format, name);
            return fmi2Error;
        }
        if (vars->int_min && (value[k] < vars->int_min[i] || value[k] > vars->int_max[i])) {
            fmu_log(lg, fmi2Error, "logStatusError", "%s = %d is outside [%d, %d]", name,
                    value[k], vars->int_min[i], vars->int_max[i]);
            return fmi2Error;
        }
        iv[i] = value[k];
    }
    return fmi2OK;
}

static fmi2Status fmu_require_stepping(const FmuLogger *lg, FmuPhase phase) {
    if (phase == FMU_STEPPING) return fmi2OK;
    fmu_log(lg, fmi2Error, "logStatusError", "fmi2DoStep outside step mode");
    return fmi2Error;
}

/* fmu_whole_steps() for a sampled slave, logging the refusal. */
static fmi2Status fmu_sample_steps(const FmuLogger *lg, double t, double h, double ts, long *n) {
    if (fmu_whole_steps(h, ts, n)) return fmi2OK;
    fmu_log(lg, fmi2Error, "logStatusError",
            "communication step %.17g s at t = %.17g s is not a whole multiple of the "
            "sample period T_s = %.17g s", h, t, ts);
    return fmi2Error;
}

/* The start of a sampled slave's fmi2DoStep: in step mode, and h a whole number *n of its
 * sample period ts; logs the refusal. */
static fmi2Status fmu_begin_sampled_step(const FmuLogger *lg, FmuPhase phase, double t, double h,
                                         double ts, long *n) {
    if (fmu_require_stepping(lg, phase) != fmi2OK) return fmi2Error;
    return fmu_sample_steps(lg, t, h, ts, n);
}

/* fmi2DoStep of a sampled slave: an instance T (see FMU_COMMON_FUNCTIONS) whose state holds its
 * sample period in r[TS]; after the checks, ADVANCE(inst, t, h, n) takes the n samples of the
 * step and sets the time. */
#define FMU_SAMPLED_DO_STEP(T, TS, ADVANCE)                                                    \
    FMI2_Export fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h,                \
                                      fmi2Boolean noSetFMUStatePriorToCurrentPoint) {         \
        (void)noSetFMUStatePriorToCurrentPoint;                                                \
        T *inst = (T *)c;                                                                      \
        long n;                                                                                \
        if (fmu_begin_sampled_step(&inst->log, inst->s.phase, t, h, inst->s.r[TS], &n) != fmi2OK) \
            return fmi2Error;                                                                  \
        ADVANCE(inst, t, h, n);                                                                \
        return fmi2OK;                                                                         \
    }

/* fmi2FreeFMUstate's body; release(snapshot) frees what the snapshot owns (NULL: nothing). */
static fmi2Status fmu_free_snapshot(fmi2FMUstate *state, void (*release)(void *)) {
    if (state && *state) {
        if (release) release(*state);
        free(*state);
        *state = NULL;
    }
    return fmi2OK;
}

/* fmi2Get/SetBoolean of a slave with Boolean variables: values b[] (0/1) checked against its
 * kinds (FMU_KIND_*); a Boolean parameter cannot change after initialisation. */
static fmi2Status fmu_get_bools(const FmuLogger *lg, size_t n, const int *b,
                                const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    for (size_t k = 0; k < nvr; k++) {
        if (vr[k] >= n) return fmu_unknown_vr(lg, "Boolean", vr[k]);
        value[k] = b[vr[k]] ? fmi2True : fmi2False;
    }
    return fmi2OK;
}

static fmi2Status fmu_set_bools(const FmuLogger *lg, size_t n, const char *const *names,
                                const int *kind, const char *locked_format, FmuPhase phase,
                                int *b, const fmi2ValueReference vr[], size_t nvr,
                                const fmi2Boolean value[]) {
    for (size_t k = 0; k < nvr; k++) {
        fmi2ValueReference i = vr[k];
        if (i >= n) return fmu_unknown_vr(lg, "Boolean", i);
        if (kind[i] == FMU_KIND_OUTPUT) {
            fmu_log(lg, fmi2Error, "logStatusError", "%s cannot be set (it is an output)",
                    names[i]);
            return fmi2Error;
        }
        if (kind[i] == FMU_KIND_PARAMETER && fmu_parameters_locked(phase)) {
            fmu_log(lg, fmi2Error, "logStatusError", locked_format, names[i]);
            return fmi2Error;
        }
        b[i] = value[k] ? 1 : 0;
    }
    return fmi2OK;
}

/* The FMI functions whose body is the same in every slave. T is the instance type: a struct
 * with `FmuLogger log` and a state `s` holding `FmuPhase phase` and `double time`.
 * FMU_COMMON_FUNCTIONS is these and the Boolean functions of a slave without Booleans. */
#define FMU_COMMON_FUNCTIONS(T) FMU_LIFECYCLE_FUNCTIONS(T) FMU_NO_BOOLEAN_FUNCTIONS

#define FMU_LIFECYCLE_FUNCTIONS(T)                                                             \
    FMI2_Export fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n,     \
                                               const fmi2String cats[]) {                     \
        (void)n; (void)cats;                                                                   \
        ((T *)c)->log.logging_on = on;                                                         \
        return fmi2OK; }                                                                       \
    FMI2_Export fmi2Status fmi2EnterInitializationMode(fmi2Component c) {                     \
        ((T *)c)->s.phase = FMU_INITIALIZING;                                                  \
        return fmi2OK; }                                                                       \
    FMI2_Export fmi2Status fmi2Terminate(fmi2Component c) {                                   \
        ((T *)c)->s.phase = FMU_TERMINATED;                                                    \
        return fmi2OK; }                                                                       \
    FMI2_Export fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k,         \
                                             fmi2Real *v) {                                    \
        if (k != fmi2LastSuccessfulTime) return fmi2Discard;                                   \
        *v = ((T *)c)->s.time;                                                                 \
        return fmi2OK; }

/* For a slave without Boolean variables. */
#define FMU_NO_BOOLEAN_FUNCTIONS                                                               \
    FMI2_Export fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[],     \
                                          size_t nvr, fmi2Boolean value[]) {                   \
        (void)c; (void)vr; (void)value; return nvr ? fmi2Error : fmi2OK; }                     \
    FMI2_Export fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[],     \
                                          size_t nvr, const fmi2Boolean value[]) {             \
        (void)c; (void)vr; (void)value; return nvr ? fmi2Error : fmi2OK; }

/* fmi2Get/SetReal and fmi2Get/SetInteger of an instance T (see FMU_COMMON_FUNCTIONS) whose
 * state holds r[] (Reals) and IV[] (Integers), checked against the FmuVariables VARS. */
#define FMU_TABLE_FUNCTIONS(T, VARS, IV)                                                       \
    FMI2_Export fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[],        \
                                       size_t nvr, fmi2Real value[]) {                         \
        T *inst = (T *)c;                                                                      \
        return fmu_get_reals(&inst->log, (VARS).n_real, inst->s.r, vr, nvr, value); }          \
    FMI2_Export fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[],        \
                                       size_t nvr, const fmi2Real value[]) {                   \
        T *inst = (T *)c;                                                                      \
        return fmu_set_reals(&inst->log, &(VARS), inst->s.phase, inst->s.r, vr, nvr, value); } \
    FMI2_Export fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[],     \
                                          size_t nvr, fmi2Integer value[]) {                   \
        T *inst = (T *)c;                                                                      \
        return fmu_get_ints(&inst->log, (VARS).n_int, inst->s.IV, vr, nvr, value); }           \
    FMI2_Export fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[],     \
                                          size_t nvr, const fmi2Integer value[]) {             \
        T *inst = (T *)c;                                                                      \
        return fmu_set_ints(&inst->log, &(VARS), inst->s.phase, inst->s.IV, vr, nvr, value); }

/* For a slave without String variables. */
#define FMU_NO_STRING_FUNCTIONS                                                                \
    FMI2_Export fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[],      \
                                         size_t nvr, fmi2String value[]) {                     \
        (void)c; (void)vr; (void)value; return nvr ? fmi2Error : fmi2OK; }                     \
    FMI2_Export fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[],      \
                                         size_t nvr, const fmi2String value[]) {               \
        (void)c; (void)vr; (void)value; return nvr ? fmi2Error : fmi2OK; }

/* Get/Set/FreeFMUstate for an instance T whose whole state `s` (type S) holds no pointers:
 * a snapshot is a copy. */
#define FMU_PLAIN_STATE_FUNCTIONS(T, S)                                                        \
    FMI2_Export fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {            \
        T *inst = (T *)c;                                                                      \
        S *snap = *state ? (S *)*state : (S *)malloc(sizeof(S));                               \
        if (!snap) {                                                                           \
            fmu_log(&inst->log, fmi2Error, "logStatusError",                                   \
                    "out of memory saving the FMU state");                                     \
            return fmi2Error;                                                                  \
        }                                                                                      \
        *snap = inst->s;                                                                       \
        *state = snap;                                                                         \
        return fmi2OK; }                                                                       \
    FMI2_Export fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {             \
        if (!state) return fmi2Error;                                                          \
        ((T *)c)->s = *(S *)state;                                                             \
        return fmi2OK; }                                                                       \
    FMI2_Export fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {           \
        (void)c;                                                                               \
        return fmu_free_snapshot(state, NULL); }

#define FMU_UNSUPPORTED_FUNCTIONS                                                              \
    FMI2_Export const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }          \
    FMI2_Export const char *fmi2GetVersion(void) { return fmi2Version; }                      \
    FMI2_Export fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s,       \
                                                      size_t *n) {                           \
        (void)c; (void)s; (void)n; return fmi2Error; }                                         \
    FMI2_Export fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s,            \
                                                 fmi2Byte b[], size_t n) {                   \
        (void)c; (void)s; (void)b; (void)n; return fmi2Error; }                                \
    FMI2_Export fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[],      \
                                                   size_t n, fmi2FMUstate *s) {              \
        (void)c; (void)b; (void)n; (void)s; return fmi2Error; }                                \
    FMI2_Export fmi2Status fmi2GetDirectionalDerivative(                                      \
        fmi2Component c, const fmi2ValueReference u[], size_t nu,                             \
        const fmi2ValueReference z[], size_t nz, const fmi2Real dz[], fmi2Real dv[]) {        \
        (void)c; (void)u; (void)nu; (void)z; (void)nz; (void)dz; (void)dv; return fmi2Error; } \
    FMI2_Export fmi2Status fmi2SetRealInputDerivatives(fmi2Component c,                        \
        const fmi2ValueReference vr[], size_t nvr, const fmi2Integer o[], const fmi2Real v[]) { \
        (void)c; (void)vr; (void)nvr; (void)o; (void)v; return fmi2Error; }                    \
    FMI2_Export fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c,                       \
        const fmi2ValueReference vr[], size_t nvr, const fmi2Integer o[], fmi2Real v[]) {      \
        (void)c; (void)vr; (void)nvr; (void)o; (void)v; return fmi2Error; }                    \
    FMI2_Export fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }    \
    FMI2_Export fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k,            \
                                         fmi2Status *v) {                                    \
        (void)c; (void)k; (void)v; return fmi2Discard; }                                       \
    FMI2_Export fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k,     \
                                                fmi2Integer *v) {                            \
        (void)c; (void)k; (void)v; return fmi2Discard; }                                       \
    FMI2_Export fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k,     \
                                                fmi2Boolean *v) {                            \
        (void)c; (void)k; (void)v; return fmi2Discard; }                                       \
    FMI2_Export fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k,      \
                                               fmi2String *v) {                              \
        (void)c; (void)k; (void)v; return fmi2Discard; }

#endif
