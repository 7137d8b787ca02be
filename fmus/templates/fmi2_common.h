/* Shared pieces of the project's hand-written FMI 2.0 Co-Simulation slaves.
 *
 * Include once, after "fmi2Functions.h", in the FMU's single C file that defines the FMI
 * functions. It provides:
 *   - fmu_log(): printf-style logging through the importer's callback (respects loggingOn);
 *   - the life-cycle state machine values used by every slave;
 *   - the optional FMI functions this project does not support (directional derivatives,
 *     serialisation, input derivatives, asynchronous stepping), answering fmi2Error.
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
