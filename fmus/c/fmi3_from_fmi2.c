/* An FMI 3.0 Co-Simulation interface over one of the project's FMI 2.0 slaves, compiled into
 * the same binary (fmus/fmi3_wrap.py): these fmi3* functions call the slave's fmi2* ones (the
 * binary exports both; an FMI 3.0 importer looks up only the fmi3* names). The model is the
 * same C code in both versions, so an FMI 2.0 and an FMI 3.0 build of a block give the same
 * numbers bit for bit.
 *
 * Value references (fmus/fmi3_wrap.py writes the modelDescription with the same ones):
 *   Real r keeps r (Float64: passed through unchanged, the hot path);
 *   VR_INT + i: Integer or Enumeration i (Int32, or Int64 for an Enumeration);
 *   VR_BOOL + b: Boolean b;   VR_STRING + s: String s;   VR_TIME: the independent time.
 * The slave's fmi2Discard with fmi2Terminated becomes fmi3Discard with terminateSimulation.
 * No event mode, no early return, no FMU state (the slaves declare none of them here).
 */
#include <stdarg.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmi3Functions.h"

#define VR_TIME 0x7fffffffu  /* the independent variable */
#define VR_INT (1u << 20)     /* Reals keep their FMI 2.0 value references, below this */
#define VR_BOOL (2u << 20)
#define VR_STRING (3u << 20)
#define VR_END (4u << 20)
#define CHUNK 256  /* value references translated per slave call (small: no stack probing) */

typedef struct {
    fmi2Component slave;
    fmi2CallbackFunctions cb;
    fmi3InstanceEnvironment env;
    fmi3LogMessageCallback log;
    double time;
} Wrap;

static void wrap_logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status,
                        fmi2String category, fmi2String message, ...) {
    Wrap *w = (Wrap *)env;
    (void)name;
    if (!w || !w->log) return;
    char msg[1024];
    va_list ap;
    va_start(ap, message);
    vsnprintf(msg, sizeof msg, message ? message : "", ap);
    va_end(ap);
    w->log(w->env, (fmi3Status)status, category ? category : "", msg);
}

static fmi3Status say(Wrap *w, fmi3Status st, const char *msg, unsigned vr) {
    char text[256];
    snprintf(text, sizeof text, msg, vr);
    if (w->log) w->log(w->env, st, "logStatusError", text);
    return st;
}

/* Check that every vr[] is of the type [base, end); 0 (and logged) if one is not. */
static inline int of_type(Wrap *w, const char *call, const fmi3ValueReference vr[], size_t nvr,
                   size_t nValues, unsigned base, unsigned end) {
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] < base || vr[i] >= end) {
            char text[160];
            snprintf(text, sizeof text, "%s: no variable of this type with value reference %u",
                     call, vr[i]);
            if (w->log) w->log(w->env, fmi3Error, "logStatusError", text);
            return 0;
        }
    }
    if (nValues != nvr) {
        say(w, fmi3Error, "nValues must equal nValueReferences (%u)", (unsigned)nValues);
        return 0;
    }
    return 1;
}

/* The slave call CALL on chunks of vr[] translated by -base, with per-chunk conversion code
 * PRE (before: values -> tmp) and POST (after: tmp -> values), k the index in the chunk. */
#define CHUNKED(base, TMP_T, PRE, CALL, POST) \
    fmi2Status worst = fmi2OK; \
    for (size_t off = 0; off < nvr; off += CHUNK) { \
        size_t m = nvr - off < CHUNK ? nvr - off : CHUNK; \
        fmi2ValueReference refs[CHUNK]; \
        TMP_T tmp[CHUNK]; \
        (void)tmp; \
        for (size_t k = 0; k < m; k++) refs[k] = vr[off + k] - (base); \
        for (size_t k = 0; k < m; k++) { PRE; } \
        fmi2Status st = CALL; \
        if (st > worst) worst = st; \
        if (st > fmi2Warning) break; \
        for (size_t k = 0; k < m; k++) { POST; } \
    } \
    return (fmi3Status)worst

FMI3_Export const char *fmi3GetVersion(void) { return fmi3Version; }

FMI3_Export fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn,
                                           size_t nCategories, const fmi3String categories[]) {
    return (fmi3Status)fmi2SetDebugLogging(((Wrap *)instance)->slave, loggingOn,
                                               nCategories, categories);
}

FMI3_Export fmi3Instance fmi3InstantiateCoSimulation(
        fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
        fmi3Boolean visible, fmi3Boolean loggingOn, fmi3Boolean eventModeUsed,
        fmi3Boolean earlyReturnAllowed, const fmi3ValueReference requiredIntermediateVariables[],
        size_t nRequiredIntermediateVariables, fmi3InstanceEnvironment instanceEnvironment,
        fmi3LogMessageCallback logMessage, fmi3IntermediateUpdateCallback intermediateUpdate) {
    (void)eventModeUsed; (void)earlyReturnAllowed; (void)requiredIntermediateVariables;
    (void)nRequiredIntermediateVariables; (void)intermediateUpdate;
    Wrap *w = (Wrap *)calloc(1, sizeof(Wrap));
    if (!w) return NULL;
    w->env = instanceEnvironment;
    w->log = logMessage;
    w->cb.logger = wrap_logger;
    w->cb.allocateMemory = calloc;
    w->cb.freeMemory = free;
    w->cb.componentEnvironment = w;
    /* FMI 2.0 takes the resources as a file URI, FMI 3.0 as a path */
    char uri[4096];
    snprintf(uri, sizeof uri, "file://%s", resourcePath ? resourcePath : "");
    w->slave = fmi2Instantiate(instanceName, fmi2CoSimulation, instantiationToken, uri,
                                   &w->cb, visible, loggingOn);
    if (!w->slave) {
        free(w);
        return NULL;
    }
    return w;
}

FMI3_Export fmi3Instance fmi3InstantiateModelExchange(
        fmi3String instanceName, fmi3String instantiationToken, fmi3String resourcePath,
        fmi3Boolean visible, fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
        fmi3LogMessageCallback logMessage) {
    (void)instanceName; (void)instantiationToken; (void)resourcePath; (void)visible;
    (void)loggingOn; (void)instanceEnvironment; (void)logMessage;
    return NULL;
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

FMI3_Export void fmi3FreeInstance(fmi3Instance instance) {
    Wrap *w = (Wrap *)instance;
    if (!w) return;
    fmi2FreeInstance(w->slave);
    free(w);
}

FMI3_Export fmi3Status fmi3EnterInitializationMode(fmi3Instance instance,
        fmi3Boolean toleranceDefined, fmi3Float64 tolerance, fmi3Float64 startTime,
        fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    Wrap *w = (Wrap *)instance;
    fmi2Status st = fmi2SetupExperiment(w->slave, toleranceDefined, tolerance, startTime,
                                            stopTimeDefined, stopTime);
    if (st > fmi2Warning) return (fmi3Status)st;
    w->time = startTime;
    return (fmi3Status)fmi2EnterInitializationMode(w->slave);
}

FMI3_Export fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    return (fmi3Status)fmi2ExitInitializationMode(((Wrap *)instance)->slave);
}

FMI3_Export fmi3Status fmi3Terminate(fmi3Instance instance) {
    return (fmi3Status)fmi2Terminate(((Wrap *)instance)->slave);
}

FMI3_Export fmi3Status fmi3Reset(fmi3Instance instance) {
    return (fmi3Status)fmi2Reset(((Wrap *)instance)->slave);
}

FMI3_Export fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference vr[],
                                      size_t nvr, fmi3Float64 values[], size_t nValues) {
    Wrap *w = (Wrap *)instance;
    if (nvr == 1 && vr[0] == VR_TIME && nValues == 1) {
        values[0] = w->time;
        return fmi3OK;
    }
    if (!of_type(w, "fmi3GetFloat64", vr, nvr, nValues, 0, VR_INT)) return fmi3Error;
    return (fmi3Status)fmi2GetReal(w->slave, vr, nvr, values);  /* the same references */
}

FMI3_Export fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference vr[],
                                      size_t nvr, const fmi3Float64 values[], size_t nValues) {
    Wrap *w = (Wrap *)instance;
    if (!of_type(w, "fmi3SetFloat64", vr, nvr, nValues, 0, VR_INT)) return fmi3Error;
    return (fmi3Status)fmi2SetReal(w->slave, vr, nvr, values);
}

FMI3_Export fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference vr[],
                                    size_t nvr, fmi3Int32 values[], size_t nValues) {
    Wrap *w = (Wrap *)instance;
    if (!of_type(w, "fmi3GetInt32", vr, nvr, nValues, VR_INT, VR_BOOL)) return fmi3Error;
    CHUNKED(VR_INT, int, , fmi2GetInteger(w->slave, refs, m, values + off), );
}

FMI3_Export fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference vr[],
                                    size_t nvr, const fmi3Int32 values[], size_t nValues) {
    Wrap *w = (Wrap *)instance;
    if (!of_type(w, "fmi3SetInt32", vr, nvr, nValues, VR_INT, VR_BOOL)) return fmi3Error;
    CHUNKED(VR_INT, int, , fmi2SetInteger(w->slave, refs, m, values + off), );
}

/* Enumerations are Int64 in FMI 3.0, fmi2Integer in the slave */
FMI3_Export fmi3Status fmi3GetInt64(fmi3Instance instance, const fmi3ValueReference vr[],
                                    size_t nvr, fmi3Int64 values[], size_t nValues) {
    Wrap *w = (Wrap *)instance;
    if (!of_type(w, "fmi3GetInt64", vr, nvr, nValues, VR_INT, VR_BOOL)) return fmi3Error;
    CHUNKED(VR_INT, fmi2Integer, , fmi2GetInteger(w->slave, refs, m, tmp),
            values[off + k] = tmp[k]);
}

FMI3_Export fmi3Status fmi3SetInt64(fmi3Instance instance, const fmi3ValueReference vr[],
                                    size_t nvr, const fmi3Int64 values[], size_t nValues) {
    Wrap *w = (Wrap *)instance;
    if (!of_type(w, "fmi3SetInt64", vr, nvr, nValues, VR_INT, VR_BOOL)) return fmi3Error;
    for (size_t i = 0; i < nvr; i++)
        if (values[i] < INT32_MIN || values[i] > INT32_MAX)
            return say(w, fmi3Error, "fmi3SetInt64: the value of %u is out of range", vr[i]);
    CHUNKED(VR_INT, fmi2Integer, tmp[k] = (fmi2Integer)values[off + k],
            fmi2SetInteger(w->slave, refs, m, tmp), );
}

FMI3_Export fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference vr[],
                                      size_t nvr, fmi3Boolean values[], size_t nValues) {
    Wrap *w = (Wrap *)instance;
    if (!of_type(w, "fmi3GetBoolean", vr, nvr, nValues, VR_BOOL, VR_STRING)) return fmi3Error;
    CHUNKED(VR_BOOL, fmi2Boolean, , fmi2GetBoolean(w->slave, refs, m, tmp),
            values[off + k] = tmp[k] != 0);
}

FMI3_Export fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference vr[],
                                      size_t nvr, const fmi3Boolean values[], size_t nValues) {
    Wrap *w = (Wrap *)instance;
    if (!of_type(w, "fmi3SetBoolean", vr, nvr, nValues, VR_BOOL, VR_STRING)) return fmi3Error;
    CHUNKED(VR_BOOL, fmi2Boolean, tmp[k] = values[off + k] ? fmi2True : fmi2False,
            fmi2SetBoolean(w->slave, refs, m, tmp), );
}

FMI3_Export fmi3Status fmi3GetString(fmi3Instance instance, const fmi3ValueReference vr[],
                                     size_t nvr, fmi3String values[], size_t nValues) {
    Wrap *w = (Wrap *)instance;
    if (!of_type(w, "fmi3GetString", vr, nvr, nValues, VR_STRING, VR_END)) return fmi3Error;
    CHUNKED(VR_STRING, int, , fmi2GetString(w->slave, refs, m, values + off), );
}

FMI3_Export fmi3Status fmi3SetString(fmi3Instance instance, const fmi3ValueReference vr[],
                                     size_t nvr, const fmi3String values[], size_t nValues) {
    Wrap *w = (Wrap *)instance;
    if (!of_type(w, "fmi3SetString", vr, nvr, nValues, VR_STRING, VR_END)) return fmi3Error;
    CHUNKED(VR_STRING, int, , fmi2SetString(w->slave, refs, m, values + off), );
}

FMI3_Export fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 t, fmi3Float64 h,
        fmi3Boolean noSetFMUStatePriorToCurrentPoint, fmi3Boolean *eventHandlingNeeded,
        fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn,
        fmi3Float64 *lastSuccessfulTime) {
    Wrap *w = (Wrap *)instance;
    fmi2Status st = fmi2DoStep(w->slave, t, h, noSetFMUStatePriorToCurrentPoint);
    *eventHandlingNeeded = false;
    *earlyReturn = false;
    *terminateSimulation = false;
    *lastSuccessfulTime = st <= fmi2Warning ? t + h : t;
    if (st <= fmi2Warning) w->time = t + h;
    if (st == fmi2Discard) {
        fmi2Boolean terminated = fmi2False;
        if (fmi2GetBooleanStatus(w->slave, fmi2Terminated, &terminated) <= fmi2Warning)
            *terminateSimulation = terminated != fmi2False;
    }
    return (fmi3Status)st;
}

/* ------------------------------------------------------------------ not supported */

static fmi3Status unsupported(fmi3Instance instance, const char *call) {
    Wrap *w = (Wrap *)instance;
    if (w && w->log) w->log(w->env, fmi3Error, "logStatusError", call);
    return fmi3Error;
}
#define UNSUPPORTED(name, ...) \
    FMI3_Export fmi3Status name(fmi3Instance instance, __VA_ARGS__) { \
        return unsupported(instance, #name " is not supported"); }
#define UNSUPPORTED0(name) \
    FMI3_Export fmi3Status name(fmi3Instance instance) { \
        return unsupported(instance, #name " is not supported"); }
#define NO_TYPE(T, CT) \
    UNSUPPORTED(fmi3Get##T, const fmi3ValueReference v[], size_t n, CT x[], size_t nx) \
    UNSUPPORTED(fmi3Set##T, const fmi3ValueReference v[], size_t n, const CT x[], size_t nx)

NO_TYPE(Float32, fmi3Float32)
NO_TYPE(Int8, fmi3Int8)
NO_TYPE(UInt8, fmi3UInt8)
NO_TYPE(Int16, fmi3Int16)
NO_TYPE(UInt16, fmi3UInt16)
NO_TYPE(UInt32, fmi3UInt32)
NO_TYPE(UInt64, fmi3UInt64)
UNSUPPORTED(fmi3GetBinary, const fmi3ValueReference v[], size_t n, size_t s[], fmi3Binary x[],
            size_t nx)
UNSUPPORTED(fmi3SetBinary, const fmi3ValueReference v[], size_t n, const size_t s[],
            const fmi3Binary x[], size_t nx)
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
UNSUPPORTED(fmi3UpdateDiscreteStates, fmi3Boolean *a, fmi3Boolean *b, fmi3Boolean *c,
            fmi3Boolean *d, fmi3Boolean *e, fmi3Float64 *f)
UNSUPPORTED0(fmi3EnterEventMode)
UNSUPPORTED0(fmi3EnterStepMode)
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
