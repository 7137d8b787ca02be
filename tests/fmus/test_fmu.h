/* The FMI 2.0 Co-Simulation functions of the conformance tests' FMUs (tests/test_conformance.py).
 *
 * A model file defines N_REAL, N_INT, N_BOOL, N_STRING (value references are 0 .. N-1 within
 * each type, as in its modelDescription.xml), includes this header and defines
 *     static void model_start(Inst *m);    start values (after fmi2Instantiate and fmi2Reset)
 *     static void model_outputs(Inst *m);  outputs from inputs and state
 *     static fmi2Status model_step(Inst *m, double t, double h);
 * MODEL_GUID comes from the build (-D), read from the modelDescription.xml.
 *
 * Unlike a production FMU, these check the importer: every call is checked against the FMI 2.0
 * state machine (an illegal one is logged "Illegal call sequence" and answered fmi2Error) and
 * noted in a call log, written to the file named by the String variable 0 ("call_log") when
 * it is not empty, so that a test can read which calls the master made, in order, even after
 * fmi2FreeInstance. Every model has "call_log" as String 0. The log holds every call except
 * the many fmi2Get/Set and fmi2DoStep calls of a run, which it holds only when they are
 * illegal or fail ("fmi2DoStep -> 3" for fmi2Error).
 */
#ifndef TEST_FMU_H
#define TEST_FMU_H

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"

typedef enum { S_INSTANTIATED, S_INITIALIZING, S_RUNNING, S_STEP_FAILED, S_TERMINATED,
               S_ERROR, S_FATAL } TState;
static const char *const STATE_NAMES[] = {"instantiated", "initializing", "running",
                                          "stepFailed", "terminated", "error", "fatal"};
/* state sets, as bit masks */
#define M(s) (1u << (s))
#define ANY_BUT_FATAL (M(S_INSTANTIATED) | M(S_INITIALIZING) | M(S_RUNNING) | \
                       M(S_STEP_FAILED) | M(S_TERMINATED) | M(S_ERROR))
#define SETTABLE (M(S_INSTANTIATED) | M(S_INITIALIZING) | M(S_RUNNING))
#define GETTABLE (M(S_INITIALIZING) | M(S_RUNNING) | M(S_STEP_FAILED) | M(S_TERMINATED))
#define INITIALISED (M(S_RUNNING) | M(S_STEP_FAILED))

typedef struct {
    const fmi2CallbackFunctions *cb;
    char name[128];
    int logging_on;
    TState state;
    char trace[16384]; /* the call log: one call per line */
    double time;
    int terminated; /* fmi2Terminated: the FMU asks to end the simulation */
    double r[N_REAL > 0 ? N_REAL : 1];
    fmi2Integer i[N_INT > 0 ? N_INT : 1];
    fmi2Boolean b[N_BOOL > 0 ? N_BOOL : 1];
    char *s[N_STRING];
} Inst;

static void model_start(Inst *m);
static void model_outputs(Inst *m);
static fmi2Status model_step(Inst *m, double t, double h);

static void say(Inst *m, fmi2Status status, const char *fmt, ...) {
    if (!m->cb || !m->cb->logger || (!m->logging_on && status < fmi2Warning)) return;
    char msg[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    const char *category = status >= fmi2Error     ? "logStatusError"
                           : status == fmi2Warning ? "logStatusWarning"
                                                   : "logAll";
    m->cb->logger(m->cb->componentEnvironment, m->name, status, category, "%s", msg);
}

static void write_trace(Inst *m) {
    const char *path = m->s[0];
    if (!path || !path[0]) return;
    FILE *f = fopen(path, "w");
    if (!f) return;
    fputs(m->trace, f);
    fclose(f);
}

static void note(Inst *m, const char *line) {
    size_t n = strlen(m->trace);
    snprintf(m->trace + n, sizeof m->trace - n, "%s\n", line);
    write_trace(m);
}

/* Check the call against the state machine; 0 (and fmi2Error from the caller) when it is
 * forbidden. Noted in the log unless `quiet` (the per-step calls) and legal. */
static int enter_call(Inst *m, const char *call, unsigned allowed, int quiet) {
    if (!(allowed & M(m->state))) {
        char line[160];
        snprintf(line, sizeof line, "ILLEGAL %s in state %s", call, STATE_NAMES[m->state]);
        note(m, line);
        say(m, fmi2Error, "Illegal call sequence: %s in state %s", call, STATE_NAMES[m->state]);
        return 0;
    }
    if (!quiet) note(m, call);
    return 1;
}
#define enter(m, call, allowed) enter_call(m, call, allowed, 0)

/* A per-step call that failed: "fmi2DoStep -> 3". */
static fmi2Status failed(Inst *m, const char *call, fmi2Status st) {
    char line[96];
    snprintf(line, sizeof line, "%s -> %d", call, (int)st);
    note(m, line);
    return st;
}

/* The state after a call that returned `st` (error and fatal are final until reset). */
static fmi2Status leave(Inst *m, fmi2Status st) {
    if (st == fmi2Error) m->state = S_ERROR;
    if (st == fmi2Fatal) m->state = S_FATAL;
    return st;
}

static char *copy_string(const char *s) {
    size_t n = strlen(s ? s : "") + 1;
    char *d = (char *)malloc(n);
    memcpy(d, s ? s : "", n);
    return d;
}

static void start_values(Inst *m) {
    for (int k = 1; k < N_STRING; k++) { free(m->s[k]); m->s[k] = NULL; }
    model_start(m); /* sets every variable; strings through set_string */
    m->time = 0.0;
    m->terminated = 0;
}

/* Strings other than the call log (which keeps its path across fmi2Reset). */
static void set_string(Inst *m, int vr, const char *value) {
    free(m->s[vr]);
    m->s[vr] = copy_string(value);
}

FMI2_Export const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
FMI2_Export const char *fmi2GetVersion(void) { return fmi2Version; }

FMI2_Export fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                                          fmi2String resources, const fmi2CallbackFunctions *cb,
                                          fmi2Boolean visible, fmi2Boolean logging_on) {
    (void)resources; (void)visible;
    Inst *m = (Inst *)calloc(1, sizeof(Inst));
    if (!m) return NULL;
    m->cb = cb;
    snprintf(m->name, sizeof m->name, "%s", name ? name : "");
    m->logging_on = logging_on;
    if (type != fmi2CoSimulation || !guid || strcmp(guid, MODEL_GUID) != 0) {
        say(m, fmi2Error, "wrong FMU type or GUID %s", guid ? guid : "(null)");
        free(m);
        return NULL;
    }
    m->s[0] = copy_string("");
    note(m, "fmi2Instantiate");
    start_values(m);
    m->state = S_INSTANTIATED;
    return m;
}

FMI2_Export void fmi2FreeInstance(fmi2Component c) {
    Inst *m = (Inst *)c;
    if (!m) return;
    note(m, "fmi2FreeInstance");
    for (int k = 0; k < N_STRING; k++) free(m->s[k]);
    free(m);
}

FMI2_Export fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n,
                                           const fmi2String cats[]) {
    (void)n; (void)cats;
    ((Inst *)c)->logging_on = on;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_defined,
                                           fmi2Real tol, fmi2Real start,
                                           fmi2Boolean stop_defined, fmi2Real stop) {
    Inst *m = (Inst *)c;
    (void)tol_defined; (void)tol; (void)stop_defined; (void)stop;
    if (!enter(m, "fmi2SetupExperiment", M(S_INSTANTIATED))) return fmi2Error;
    m->time = start;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    Inst *m = (Inst *)c;
    if (!enter(m, "fmi2EnterInitializationMode", M(S_INSTANTIATED))) return fmi2Error;
    m->state = S_INITIALIZING;
    return fmi2OK;
}

#ifndef MODEL_EXIT_INIT
#define MODEL_EXIT_INIT(m) fmi2OK
#endif

FMI2_Export fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Inst *m = (Inst *)c;
    if (!enter(m, "fmi2ExitInitializationMode", M(S_INITIALIZING))) return fmi2Error;
    fmi2Status st = MODEL_EXIT_INIT(m);
    if (st <= fmi2Warning) {
        m->state = S_RUNNING;
        return st;
    }
    return leave(m, failed(m, "fmi2ExitInitializationMode", st));
}

FMI2_Export fmi2Status fmi2Terminate(fmi2Component c) {
    Inst *m = (Inst *)c;
    if (!enter(m, "fmi2Terminate", INITIALISED)) return fmi2Error;
    m->state = S_TERMINATED;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2Reset(fmi2Component c) {
    Inst *m = (Inst *)c;
    if (!enter(m, "fmi2Reset", ANY_BUT_FATAL)) return fmi2Error;
    start_values(m);
    m->state = S_INSTANTIATED;
    return fmi2OK;
}

#define GETTER(NAME, TYPE, ARR, COUNT, LABEL)                                                  \
    FMI2_Export fmi2Status NAME(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,   \
                                TYPE value[]) {                                                \
        Inst *m = (Inst *)c;                                                                   \
        if (!enter_call(m, #NAME, GETTABLE, 1)) return fmi2Error;                              \
        model_outputs(m);                                                                      \
        for (size_t k = 0; k < nvr; k++) {                                                     \
            if (vr[k] >= (COUNT)) {                                                            \
                say(m, fmi2Error, "no " LABEL " with value reference %u", vr[k]);              \
                return leave(m, failed(m, #NAME, fmi2Error));                                  \
            }                                                                                  \
            value[k] = m->ARR[vr[k]];                                                          \
        }                                                                                      \
        return fmi2OK; }

#define SETTER(NAME, TYPE, ARR, COUNT, LABEL)                                                  \
    FMI2_Export fmi2Status NAME(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,   \
                                const TYPE value[]) {                                          \
        Inst *m = (Inst *)c;                                                                   \
        if (!enter_call(m, #NAME, SETTABLE, 1)) return fmi2Error;                              \
        for (size_t k = 0; k < nvr; k++) {                                                     \
            if (vr[k] >= (COUNT)) {                                                            \
                say(m, fmi2Error, "no " LABEL " with value reference %u", vr[k]);              \
                return leave(m, failed(m, #NAME, fmi2Error));                                  \
            }                                                                                  \
            m->ARR[vr[k]] = value[k];                                                          \
        }                                                                                      \
        return fmi2OK; }

GETTER(fmi2GetReal, fmi2Real, r, N_REAL, "Real")
GETTER(fmi2GetInteger, fmi2Integer, i, N_INT, "Integer")
GETTER(fmi2GetBoolean, fmi2Boolean, b, N_BOOL, "Boolean")
SETTER(fmi2SetReal, fmi2Real, r, N_REAL, "Real")
SETTER(fmi2SetInteger, fmi2Integer, i, N_INT, "Integer")
SETTER(fmi2SetBoolean, fmi2Boolean, b, N_BOOL, "Boolean")

FMI2_Export fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[],
                                     size_t nvr, fmi2String value[]) {
    Inst *m = (Inst *)c;
    if (!enter_call(m, "fmi2GetString", GETTABLE, 1)) return fmi2Error;
    for (size_t k = 0; k < nvr; k++) {
        if (vr[k] >= N_STRING) return leave(m, fmi2Error);
        value[k] = m->s[vr[k]];
    }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[],
                                     size_t nvr, const fmi2String value[]) {
    Inst *m = (Inst *)c;
    if (!enter_call(m, "fmi2SetString", SETTABLE, 1)) return fmi2Error;
    for (size_t k = 0; k < nvr; k++) {
        if (vr[k] >= N_STRING || !value[k]) {
            say(m, fmi2Error, "fmi2SetString: bad value reference %u or NULL string", vr[k]);
            return leave(m, failed(m, "fmi2SetString", fmi2Error));
        }
        set_string(m, (int)vr[k], value[k]);
    }
    write_trace(m); /* the call log may just have been named */
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h,
                                  fmi2Boolean no_prior) {
    Inst *m = (Inst *)c;
    (void)no_prior;
    if (!enter_call(m, "fmi2DoStep", M(S_RUNNING), 1)) return fmi2Error;
    fmi2Status st = model_step(m, t, h);
    if (st <= fmi2Warning) {
        m->time = t + h;
        return st;
    }
    if (st == fmi2Discard) m->state = S_STEP_FAILED;
    return leave(m, failed(m, "fmi2DoStep", st));
}

FMI2_Export fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k,
                                            fmi2Boolean *v) {
    Inst *m = (Inst *)c;
    if (!enter(m, "fmi2GetBooleanStatus", INITIALISED)) return fmi2Error;
    if (k != fmi2Terminated) return fmi2Discard;
    *v = m->terminated ? fmi2True : fmi2False;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k,
                                         fmi2Real *v) {
    Inst *m = (Inst *)c;
    if (!enter(m, "fmi2GetRealStatus", INITIALISED)) return fmi2Error;
    if (k != fmi2LastSuccessfulTime) return fmi2Discard;
    *v = m->time;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v) {
    (void)c; (void)k; (void)v;
    return fmi2Discard;
}
FMI2_Export fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k,
                                            fmi2Integer *v) {
    (void)c; (void)k; (void)v;
    return fmi2Discard;
}
FMI2_Export fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k,
                                           fmi2String *v) {
    (void)c; (void)k; (void)v;
    return fmi2Discard;
}

/* not supported by the test FMUs (canGetAndSetFMUstate="false" and so on) */
FMI2_Export fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)c; (void)s; return fmi2Error;
}
FMI2_Export fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) {
    (void)c; (void)s; return fmi2Error;
}
FMI2_Export fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)c; (void)s; return fmi2Error;
}
FMI2_Export fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) {
    (void)c; (void)s; (void)n; return fmi2Error;
}
FMI2_Export fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[],
                                             size_t n) {
    (void)c; (void)s; (void)b; (void)n; return fmi2Error;
}
FMI2_Export fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n,
                                               fmi2FMUstate *s) {
    (void)c; (void)b; (void)n; (void)s; return fmi2Error;
}
FMI2_Export fmi2Status fmi2GetDirectionalDerivative(fmi2Component c,
                                                    const fmi2ValueReference u[], size_t nu,
                                                    const fmi2ValueReference z[], size_t nz,
                                                    const fmi2Real dz[], fmi2Real dv[]) {
    (void)c; (void)u; (void)nu; (void)z; (void)nz; (void)dz; (void)dv; return fmi2Error;
}
FMI2_Export fmi2Status fmi2SetRealInputDerivatives(fmi2Component c,
                                                   const fmi2ValueReference vr[], size_t nvr,
                                                   const fmi2Integer o[], const fmi2Real v[]) {
    (void)c; (void)vr; (void)nvr; (void)o; (void)v; return fmi2Error;
}
FMI2_Export fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c,
                                                    const fmi2ValueReference vr[], size_t nvr,
                                                    const fmi2Integer o[], fmi2Real v[]) {
    (void)c; (void)vr; (void)nvr; (void)o; (void)v; return fmi2Error;
}
FMI2_Export fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }

#endif
