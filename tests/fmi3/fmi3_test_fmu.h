/* The FMI 3.0 Co-Simulation functions of the tests' own FMI 3 FMUs (tests/fmi3_fmus.py).
 *
 * tests/fmi3_fmus.py writes, from one Python declaration per model, its modelDescription.xml
 * and a header "vars.h" with the struct Vars (one field per variable, arrays at their declared
 * size), VARS[] (value reference, type, offset, element count, causality) and
 * vars_start(Vars *) (the start values). A model file defines
 *     typedef struct { ... } ModelState;     its own state beside the variables
 * includes this header and defines
 *     static void model_start(Inst *m);      state at instantiation and fmi3Reset
 *     static void model_calc(Inst *m);       outputs from inputs, parameters and state
 *     static fmi3Status model_step(Inst *m, double t, double h, Step *r);
 *     static void model_update(Inst *m, bool *again, bool *terminate);   (event mode)
 *
 * Unlike a production FMU these check the importer: a call the FMI 3.0 state machine does not
 * allow is logged "Illegal call sequence" and answered fmi3Error, a wrong value reference,
 * type or value count is an fmi3Error with a message.
 */
#ifndef FMI3_TEST_FMU_H
#define FMI3_TEST_FMU_H

#include <stdarg.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"

/* variable types of VARS[].type (Enumerations are Int64 in the API) */
enum { T_FLOAT32, T_FLOAT64, T_INT8, T_UINT8, T_INT16, T_UINT16, T_INT32, T_UINT32, T_INT64,
       T_UINT64, T_BOOLEAN, T_STRING, T_BINARY };
enum { C_PARAMETER, C_STRUCTURAL, C_INPUT, C_OUTPUT, C_LOCAL, C_CALCULATED };
typedef struct {
    fmi3ValueReference vr;
    int type;
    size_t offset;  /* in Vars */
    size_t count;   /* elements (1: scalar) */
    int causality;
    const char *name;
} VarDesc;

#define STRING_CAP 256
#define BINARY_CAP 256
typedef struct { char data[STRING_CAP]; } Str;
typedef struct { fmi3Byte data[BINARY_CAP]; size_t size; } Bin;

#include "vars.h"

typedef enum { S_INSTANTIATED, S_INIT, S_STEP, S_EVENT, S_TERMINATED, S_ERROR } TState;
static const char *const STATE_NAMES[] = {"Instantiated", "InitializationMode", "StepMode",
                                          "EventMode", "Terminated", "Error"};
#define M(s) (1u << (s))

typedef struct {
    bool event, terminate, early;
    double last_time;
} Step;

typedef struct {
    Vars v;
    ModelState s;
    TState state;
    double time;
    bool logging, event_mode_used, early_return_allowed;
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
    char name[128];
} Inst;

static void logf_(Inst *m, fmi3Status status, const char *fmt, ...) {
    char msg[512];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(msg, sizeof msg, fmt, ap);
    va_end(ap);
    if (m->log && (m->logging || status > fmi3OK))
        m->log(m->env, status, status >= fmi3Error ? "logStatusError" : "logEvents", msg);
}

static fmi3Status fail_(Inst *m, const char *fmt, const char *call, unsigned long x) {
    logf_(m, fmi3Error, fmt, call, x);
    return fmi3Error;
}

static bool allowed(Inst *m, const char *call, unsigned states) {
    if (m->state != S_ERROR && (M(m->state) & states)) return true;
    logf_(m, fmi3Error, "%s: Illegal call sequence (state %s)", call, STATE_NAMES[m->state]);
    m->state = S_ERROR;
    return false;
}

static const VarDesc *find_var(fmi3ValueReference vr) {
    const size_t n = sizeof VARS / sizeof VARS[0];
    if (vr < n && VARS[vr].vr == vr) return &VARS[vr];  /* the generator numbers them so */
    for (size_t i = 0; i < n; i++)
        if (VARS[i].vr == vr) return &VARS[i];
    return NULL;
}

static void model_start(Inst *m);
static void model_calc(Inst *m);
static fmi3Status model_step(Inst *m, double t, double h, Step *r);
static void model_update(Inst *m, bool *again, bool *terminate);

#define GETTABLE (M(S_INIT) | M(S_STEP) | M(S_EVENT) | M(S_TERMINATED))
#define SETTABLE (M(S_INSTANTIATED) | M(S_INIT) | M(S_STEP) | M(S_EVENT))

/* May variable d be set in the current state? Inputs always (where setting is allowed),
 * parameters before initialisation ends or in event mode (tunable ones), structural
 * parameters and outputs' start values (initial="exact") before initialisation. */
static bool settable(Inst *m, const VarDesc *d) {
    if (d->causality == C_INPUT) return true;
    if (d->causality == C_PARAMETER) return m->state != S_STEP;
    if (d->causality == C_STRUCTURAL || d->causality == C_OUTPUT)
        return m->state == S_INSTANTIATED;
    return false;
}

#define GETSET(T, CT, TC) \
FMI3_Export fmi3Status fmi3Get##T(fmi3Instance instance, const fmi3ValueReference vr[], \
                                  size_t nvr, CT values[], size_t nValues) { \
    Inst *m = instance; size_t k = 0; \
    if (!allowed(m, "fmi3Get" #T, GETTABLE)) return fmi3Error; \
    m->v.time = m->time; \
    model_calc(m); \
    for (size_t i = 0; i < nvr; i++) { \
        const VarDesc *d = find_var(vr[i]); \
        if (!d || d->type != TC) return fail_(m, "%s: no variable of this type with value " \
                                              "reference %lu", "fmi3Get" #T, vr[i]); \
        if (k + d->count > nValues) return fail_(m, "%s: nValues too small (%lu)", \
                                                 "fmi3Get" #T, nValues); \
        const CT *src_ = (const CT *)((const char *)&m->v + d->offset); \
        if (d->count == 1) values[k] = *src_; \
        else memcpy(values + k, src_, d->count * sizeof(CT)); \
        k += d->count; \
    } \
    if (k != nValues) return fail_(m, "%s: nValues is %lu, not the variables' element count", \
                                   "fmi3Get" #T, nValues); \
    return fmi3OK; \
} \
FMI3_Export fmi3Status fmi3Set##T(fmi3Instance instance, const fmi3ValueReference vr[], \
                                  size_t nvr, const CT values[], size_t nValues) { \
    Inst *m = instance; size_t k = 0; \
    if (!allowed(m, "fmi3Set" #T, SETTABLE)) return fmi3Error; \
    for (size_t i = 0; i < nvr; i++) { \
        const VarDesc *d = find_var(vr[i]); \
        if (!d || d->type != TC) return fail_(m, "%s: no variable of this type with value " \
                                              "reference %lu", "fmi3Set" #T, vr[i]); \
        if (!settable(m, d)) return fail_(m, "%s: variable %lu cannot be set now", \
                                          "fmi3Set" #T, vr[i]); \
        if (k + d->count > nValues) return fail_(m, "%s: nValues too small (%lu)", \
                                                 "fmi3Set" #T, nValues); \
        CT *dst_ = (CT *)((char *)&m->v + d->offset); \
        if (d->count == 1) *dst_ = values[k]; \
        else memcpy(dst_, values + k, d->count * sizeof(CT)); \
        k += d->count; \
    } \
    if (k != nValues) return fail_(m, "%s: nValues is %lu, not the variables' element count", \
                                   "fmi3Set" #T, nValues); \
    return fmi3OK; \
}

GETSET(Float32, fmi3Float32, T_FLOAT32)
GETSET(Float64, fmi3Float64, T_FLOAT64)
GETSET(Int8, fmi3Int8, T_INT8)
GETSET(UInt8, fmi3UInt8, T_UINT8)
GETSET(Int16, fmi3Int16, T_INT16)
GETSET(UInt16, fmi3UInt16, T_UINT16)
GETSET(Int32, fmi3Int32, T_INT32)
GETSET(UInt32, fmi3UInt32, T_UINT32)
GETSET(Int64, fmi3Int64, T_INT64)
GETSET(UInt64, fmi3UInt64, T_UINT64)
GETSET(Boolean, fmi3Boolean, T_BOOLEAN)

FMI3_Export fmi3Status fmi3GetString(fmi3Instance instance, const fmi3ValueReference vr[],
                                     size_t nvr, fmi3String values[], size_t nValues) {
    Inst *m = instance;
    if (!allowed(m, "fmi3GetString", GETTABLE)) return fmi3Error;
    if (nvr != nValues) return fail_(m, "%s: nValues %lu != nValueReferences", "fmi3GetString",
                                     nValues);
    for (size_t i = 0; i < nvr; i++) {
        const VarDesc *d = find_var(vr[i]);
        if (!d || d->type != T_STRING) return fail_(m, "%s: no String %lu", "fmi3GetString",
                                                    vr[i]);
        values[i] = ((Str *)((char *)&m->v + d->offset))->data;
    }
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3SetString(fmi3Instance instance, const fmi3ValueReference vr[],
                                     size_t nvr, const fmi3String values[], size_t nValues) {
    Inst *m = instance;
    if (!allowed(m, "fmi3SetString", SETTABLE)) return fmi3Error;
    if (nvr != nValues) return fail_(m, "%s: nValues %lu != nValueReferences", "fmi3SetString",
                                     nValues);
    for (size_t i = 0; i < nvr; i++) {
        const VarDesc *d = find_var(vr[i]);
        if (!d || d->type != T_STRING || !settable(m, d))
            return fail_(m, "%s: no settable String %lu", "fmi3SetString", vr[i]);
        Str *s = (Str *)((char *)&m->v + d->offset);
        snprintf(s->data, STRING_CAP, "%s", values[i] ? values[i] : "");
    }
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference vr[],
                                     size_t nvr, size_t sizes[], fmi3Binary values[],
                                     size_t nValues) {
    Inst *m = instance;
    if (!allowed(m, "fmi3GetBinary", GETTABLE)) return fmi3Error;
    if (nvr != nValues) return fail_(m, "%s: nValues %lu != nValueReferences", "fmi3GetBinary",
                                     nValues);
    for (size_t i = 0; i < nvr; i++) {
        const VarDesc *d = find_var(vr[i]);
        if (!d || d->type != T_BINARY) return fail_(m, "%s: no Binary %lu", "fmi3GetBinary",
                                                    vr[i]);
        Bin *b = (Bin *)((char *)&m->v + d->offset);
        values[i] = b->data;
        sizes[i] = b->size;
    }
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference vr[],
                                     size_t nvr, const size_t sizes[],
                                     const fmi3Binary values[], size_t nValues) {
    Inst *m = instance;
    if (!allowed(m, "fmi3SetBinary", SETTABLE)) return fmi3Error;
    if (nvr != nValues) return fail_(m, "%s: nValues %lu != nValueReferences", "fmi3SetBinary",
                                     nValues);
    for (size_t i = 0; i < nvr; i++) {
        const VarDesc *d = find_var(vr[i]);
        if (!d || d->type != T_BINARY || !settable(m, d) || sizes[i] > BINARY_CAP)
            return fail_(m, "%s: no settable Binary %lu of that size", "fmi3SetBinary", vr[i]);
        Bin *b = (Bin *)((char *)&m->v + d->offset);
        memcpy(b->data, values[i], sizes[i]);
        b->size = sizes[i];
    }
    return fmi3OK;
}

/* ------------------------------------------------------------------ life cycle */

FMI3_Export const char *fmi3GetVersion(void) { return fmi3Version; }

FMI3_Export fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn,
                                           size_t nCategories, const fmi3String categories[]) {
    (void)nCategories; (void)categories;
    ((Inst *)instance)->logging = loggingOn;
    return fmi3OK;
}

static void start(Inst *m) {
    memset(&m->v, 0, sizeof m->v);
    vars_start(&m->v);
    memset(&m->s, 0, sizeof m->s);
    m->time = 0.0;
    model_start(m);
}

FMI3_Export fmi3Instance fmi3InstantiateCoSimulation(
        fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
        fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
        fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
        size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
        fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate) {
    (void)resourcePath; (void)visible; (void)requiredIntermediateVariables;
    (void)nRequiredIntermediateVariables; (void)intermediateUpdate;
    if (!instantiationToken || strcmp(instantiationToken, MODEL_TOKEN) != 0) {
        if (logMessage) logMessage(instanceEnvironment, fmi3Error, "logStatusError",
                                   "wrong instantiationToken");
        return NULL;
    }
    Inst *m = calloc(1, sizeof(Inst));
    if (!m) return NULL;
    snprintf(m->name, sizeof m->name, "%s", instanceName ? instanceName : "");
    m->logging = loggingOn;
    m->event_mode_used = eventModeUsed;
    m->early_return_allowed = earlyReturnAllowed;
    m->env = instanceEnvironment;
    m->log = logMessage;
    m->state = S_INSTANTIATED;
    start(m);
    return m;
}

FMI3_Export fmi3Instance fmi3InstantiateModelExchange(
        fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
        fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
        fmi3LogMessageCallback logMessage) {
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible;
    (void)loggingOn; (void)instanceEnvironment; (void)logMessage;
    return NULL;  /* Co-Simulation only */
}

FMI3_Export fmi3Instance fmi3InstantiateScheduledExecution(
        fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
        fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
        fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
        fmi3LockPreemptionCallback lockPreemption,
        fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible;
    (void)loggingOn; (void)instanceEnvironment; (void)logMessage; (void)clockUpdate;
    (void)lockPreemption; (void)unlockPreemption;
    return NULL;
}

FMI3_Export void fmi3FreeInstance(fmi3Instance instance) { free(instance); }

FMI3_Export fmi3Status fmi3EnterInitializationMode(fmi3Instance instance,
        fmi3Boolean toleranceDefined, fmi3Float64 tolerance, fmi3Float64 startTime,
        fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    Inst *m = instance;
    (void)toleranceDefined; (void)tolerance; (void)stopTimeDefined; (void)stopTime;
    if (!allowed(m, "fmi3EnterInitializationMode", M(S_INSTANTIATED))) return fmi3Error;
    m->time = startTime;
    m->state = S_INIT;
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    Inst *m = instance;
    if (!allowed(m, "fmi3ExitInitializationMode", M(S_INIT))) return fmi3Error;
    /* with event mode used, initialisation ends in event mode (FMI 3.0, 4.2.2) */
    m->state = m->event_mode_used ? S_EVENT : S_STEP;
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3EnterEventMode(fmi3Instance instance) {
    Inst *m = instance;
    if (!allowed(m, "fmi3EnterEventMode", M(S_STEP))) return fmi3Error;
    if (!m->event_mode_used) return fail_(m, "%s: event mode was not asked for at "
                                          "instantiation%lu", "fmi3EnterEventMode", 0);
    m->state = S_EVENT;
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance,
        fmi3Boolean *discreteStatesNeedUpdate, fmi3Boolean *terminateSimulation,
        fmi3Boolean *nominalsOfContinuousStatesChanged,
        fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
        fmi3Float64 *nextEventTime) {
    Inst *m = instance;
    if (!allowed(m, "fmi3UpdateDiscreteStates", M(S_EVENT))) return fmi3Error;
    bool again = false, terminate = false;
    model_update(m, &again, &terminate);
    *discreteStatesNeedUpdate = again;
    *terminateSimulation = terminate;
    *nominalsOfContinuousStatesChanged = false;
    *valuesOfContinuousStatesChanged = false;
    *nextEventTimeDefined = false;
    *nextEventTime = 0.0;
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3EnterStepMode(fmi3Instance instance) {
    Inst *m = instance;
    if (!allowed(m, "fmi3EnterStepMode", M(S_EVENT))) return fmi3Error;
    m->state = S_STEP;
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 t, fmi3Float64 h,
        fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *eventHandlingNeeded,
        fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn,
        fmi3Float64 *lastSuccessfulTime) {
    Inst *m = instance;
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!allowed(m, "fmi3DoStep", M(S_STEP))) return fmi3Error;
    Step r = {false, false, false, t + h};
    fmi3Status st = model_step(m, t, h, &r);
    if (st <= fmi3Warning) m->time = r.last_time;
    if (st >= fmi3Error) m->state = S_ERROR;
    *eventHandlingNeeded = r.event && m->event_mode_used;
    *terminateSimulation = r.terminate;
    *earlyReturn = r.early;
    *lastSuccessfulTime = r.last_time;
    return st;
}

FMI3_Export fmi3Status fmi3Terminate(fmi3Instance instance) {
    Inst *m = instance;
    if (!allowed(m, "fmi3Terminate", M(S_STEP) | M(S_EVENT))) return fmi3Error;
    m->state = S_TERMINATED;
    return fmi3OK;
}

FMI3_Export fmi3Status fmi3Reset(fmi3Instance instance) {
    Inst *m = instance;
    start(m);
    m->state = S_INSTANTIATED;
    return fmi3OK;
}

/* ------------------------------------------------------------------ not supported */

static fmi3Status unsupported(fmi3Instance instance, const char *call) {
    logf_((Inst *)instance, fmi3Error, "%s is not supported by this FMU", call);
    return fmi3Error;
}
#define UNSUPPORTED(name, ...) \
    FMI3_Export fmi3Status name(fmi3Instance instance, __VA_ARGS__) { \
        return unsupported(instance, #name); }
#define UNSUPPORTED0(name) \
    FMI3_Export fmi3Status name(fmi3Instance instance) { return unsupported(instance, #name); }

UNSUPPORTED(fmi3GetClock, const fmi3ValueReference v[], size_t n, fmi3Clock c[])
UNSUPPORTED(fmi3SetClock, const fmi3ValueReference v[], size_t n, const fmi3Clock c[])
UNSUPPORTED(fmi3GetNumberOfVariableDependencies, fmi3ValueReference v, size_t *n)
UNSUPPORTED(fmi3GetVariableDependencies, fmi3ValueReference d, size_t a[],
            fmi3ValueReference b[], size_t c[], fmi3DependencyKind k[], size_t n)
UNSUPPORTED(fmi3GetFMUState, fmi3FMUState *s)
UNSUPPORTED(fmi3SetFMUState, fmi3FMUState s)
UNSUPPORTED(fmi3FreeFMUState, fmi3FMUState *s)
UNSUPPORTED(fmi3SerializedFMUStateSize, fmi3FMUState s, size_t *n)
UNSUPPORTED(fmi3SerializeFMUState, fmi3FMUState s, fmi3Byte b[], size_t n)
UNSUPPORTED(fmi3DeserializeFMUState, const fmi3Byte b[], size_t n, fmi3FMUState *s)
UNSUPPORTED(fmi3GetDirectionalDerivative, const fmi3ValueReference u[], size_t nu,
            const fmi3ValueReference k[], size_t nk, const fmi3Float64 s[], size_t ns,
            fmi3Float64 o[], size_t no)
UNSUPPORTED(fmi3GetAdjointDerivative, const fmi3ValueReference u[], size_t nu,
            const fmi3ValueReference k[], size_t nk, const fmi3Float64 s[], size_t ns,
            fmi3Float64 o[], size_t no)
UNSUPPORTED0(fmi3EnterConfigurationMode)
UNSUPPORTED0(fmi3ExitConfigurationMode)
UNSUPPORTED(fmi3GetIntervalDecimal, const fmi3ValueReference v[], size_t n, fmi3Float64 i[],
            fmi3IntervalQualifier q[])
UNSUPPORTED(fmi3GetIntervalFraction, const fmi3ValueReference v[], size_t n, fmi3UInt64 c[],
            fmi3UInt64 r[], fmi3IntervalQualifier q[])
UNSUPPORTED(fmi3GetShiftDecimal, const fmi3ValueReference v[], size_t n, fmi3Float64 s[])
UNSUPPORTED(fmi3GetShiftFraction, const fmi3ValueReference v[], size_t n, fmi3UInt64 c[],
            fmi3UInt64 r[])
UNSUPPORTED(fmi3SetIntervalDecimal, const fmi3ValueReference v[], size_t n,
            const fmi3Float64 i[])
UNSUPPORTED(fmi3SetIntervalFraction, const fmi3ValueReference v[], size_t n,
            const fmi3UInt64 c[], const fmi3UInt64 r[])
UNSUPPORTED(fmi3SetShiftDecimal, const fmi3ValueReference v[], size_t n, const fmi3Float64 s[])
UNSUPPORTED(fmi3SetShiftFraction, const fmi3ValueReference v[], size_t n,
            const fmi3UInt64 c[], const fmi3UInt64 r[])
UNSUPPORTED0(fmi3EvaluateDiscreteStates)
UNSUPPORTED0(fmi3EnterContinuousTimeMode)
UNSUPPORTED(fmi3CompletedIntegratorStep, fmi3Boolean a, fmi3Boolean *b, fmi3Boolean *c)
UNSUPPORTED(fmi3SetTime, fmi3Float64 t)
UNSUPPORTED(fmi3SetContinuousStates, const fmi3Float64 x[], size_t n)
UNSUPPORTED(fmi3GetContinuousStateDerivatives, fmi3Float64 x[], size_t n)
UNSUPPORTED(fmi3GetEventIndicators, fmi3Float64 x[], size_t n)
UNSUPPORTED(fmi3GetContinuousStates, fmi3Float64 x[], size_t n)
UNSUPPORTED(fmi3GetNominalsOfContinuousStates, fmi3Float64 x[], size_t n)
UNSUPPORTED(fmi3GetNumberOfEventIndicators, size_t *n)
UNSUPPORTED(fmi3GetNumberOfContinuousStates, size_t *n)
UNSUPPORTED(fmi3GetOutputDerivatives, const fmi3ValueReference v[], size_t n,
            const fmi3Int32 o[], fmi3Float64 x[], size_t nx)
UNSUPPORTED(fmi3ActivateModelPartition, fmi3ValueReference c, fmi3Float64 t)

#endif
