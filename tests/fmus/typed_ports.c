/* A test FMU (FMI 2.0 Co-Simulation) with ports of every FMI 2.0 type, for the scenario checks
 * of tests/test_scenario_checks.py. Its interface is typed_ports_interface() in that module;
 * the value references below follow it (per type, in declaration order).
 *
 *   h     Real output, initial="exact" (start 1): a state, h += rate * dt in each step
 *   y     Real output = 2 h;  rate Real parameter;  u Real input (unused)
 *   count Integer output: steps taken;  k_in Integer input;  mode Integer parameter
 *   flag  Boolean output: count is odd;  b_in Boolean input
 *   label String parameter;  name_out String output = label;  s_in String input (optional:
 *   typed_ports_interface(string_input=False) leaves it out of the model description)
 */
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"

enum { R_RATE, R_U, R_H, R_Y, N_R };
enum { I_MODE, I_K_IN, I_COUNT, N_I };
enum { B_B_IN, B_FLAG, N_B };
enum { S_LABEL, S_NAME_OUT, S_S_IN, N_S };  /* s_in last: it may be left out */
enum { INSTANTIATED, INITIALIZING, STEPPING };

typedef struct {
    double r[N_R];
    int i[N_I];
    int b[N_B];
    char *s[N_S];
    double time;
    int phase;
    const fmi2CallbackFunctions *cb;
    char *name;
} Inst;

static char *dup(const char *s) {
    size_t n = strlen(s ? s : "") + 1;
    char *d = malloc(n);
    if (d) memcpy(d, s ? s : "", n);
    return d;
}

static fmi2Status refuse(Inst *c, const char *what) {
    if (c->cb && c->cb->logger)
        c->cb->logger(c->cb->componentEnvironment, c->name, fmi2Error, "logStatusError", "%s",
                      what);
    return fmi2Error;
}

FMI2_Export const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
FMI2_Export const char *fmi2GetVersion(void) { return fmi2Version; }
FMI2_Export fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n,
                                           const fmi2String cats[]) {
    (void)c; (void)on; (void)n; (void)cats; return fmi2OK; }

FMI2_Export fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                                          fmi2String resources, const fmi2CallbackFunctions *cb,
                                          fmi2Boolean visible, fmi2Boolean logging) {
    (void)guid; (void)resources; (void)visible; (void)logging;
    if (type != fmi2CoSimulation) return NULL;
    Inst *c = calloc(1, sizeof(Inst));
    if (!c) return NULL;
    c->cb = cb;
    c->name = dup(name);
    c->r[R_RATE] = 0.5;
    c->r[R_H] = 1.0;
    c->i[I_MODE] = 1;
    c->s[S_LABEL] = dup("typed");
    c->s[S_S_IN] = dup("");
    c->s[S_NAME_OUT] = dup("typed");
    return c;
}

FMI2_Export void fmi2FreeInstance(fmi2Component c) {
    Inst *x = c;
    if (!x) return;
    for (int k = 0; k < N_S; k++) free(x->s[k]);
    free(x->name);
    free(x);
}

FMI2_Export fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_on, fmi2Real tol,
                                           fmi2Real t0, fmi2Boolean stop_on, fmi2Real t1) {
    (void)tol_on; (void)tol; (void)stop_on; (void)t1;
    ((Inst *)c)->time = t0;
    return fmi2OK;
}
FMI2_Export fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    ((Inst *)c)->phase = INITIALIZING; return fmi2OK; }
FMI2_Export fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Inst *x = c;
    x->phase = STEPPING;
    free(x->s[S_NAME_OUT]);
    x->s[S_NAME_OUT] = dup(x->s[S_LABEL]);
    return fmi2OK;
}
FMI2_Export fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
FMI2_Export fmi2Status fmi2Reset(fmi2Component c) { (void)c; return fmi2Error; }

FMI2_Export fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                   fmi2Real v[]) {
    Inst *x = c;
    x->r[R_Y] = 2.0 * x->r[R_H];
    for (size_t k = 0; k < n; k++) {
        if (vr[k] >= N_R) return refuse(x, "unknown Real");
        v[k] = x->r[vr[k]];
    }
    return fmi2OK;
}
FMI2_Export fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                   const fmi2Real v[]) {
    Inst *x = c;
    for (size_t k = 0; k < n; k++) {
        if (vr[k] == R_Y || vr[k] >= N_R) return refuse(x, "y cannot be set");
        if (vr[k] == R_H && x->phase == STEPPING) return refuse(x, "h is set before the run only");
        x->r[vr[k]] = v[k];
    }
    return fmi2OK;
}
FMI2_Export fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                      fmi2Integer v[]) {
    Inst *x = c;
    for (size_t k = 0; k < n; k++) {
        if (vr[k] >= N_I) return refuse(x, "unknown Integer");
        v[k] = x->i[vr[k]];
    }
    return fmi2OK;
}
FMI2_Export fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                      const fmi2Integer v[]) {
    Inst *x = c;
    for (size_t k = 0; k < n; k++) {
        if (vr[k] == I_COUNT || vr[k] >= N_I) return refuse(x, "count cannot be set");
        x->i[vr[k]] = v[k];
    }
    return fmi2OK;
}
FMI2_Export fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                      fmi2Boolean v[]) {
    Inst *x = c;
    for (size_t k = 0; k < n; k++) {
        if (vr[k] >= N_B) return refuse(x, "unknown Boolean");
        v[k] = x->b[vr[k]];
    }
    return fmi2OK;
}
FMI2_Export fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                      const fmi2Boolean v[]) {
    Inst *x = c;
    for (size_t k = 0; k < n; k++) {
        if (vr[k] != B_B_IN) return refuse(x, "flag cannot be set");
        x->b[vr[k]] = v[k] != fmi2False;
    }
    return fmi2OK;
}
FMI2_Export fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                     fmi2String v[]) {
    Inst *x = c;
    for (size_t k = 0; k < n; k++) {
        if (vr[k] >= N_S) return refuse(x, "unknown String");
        v[k] = x->s[vr[k]];
    }
    return fmi2OK;
}
FMI2_Export fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                     const fmi2String v[]) {
    Inst *x = c;
    for (size_t k = 0; k < n; k++) {
        if (vr[k] == S_NAME_OUT || vr[k] >= N_S) return refuse(x, "name_out cannot be set");
        free(x->s[vr[k]]);
        x->s[vr[k]] = dup(v[k]);
    }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean prior) {
    Inst *x = c;
    (void)prior;
    if (x->phase != STEPPING) return refuse(x, "fmi2DoStep outside step mode");
    x->r[R_H] += x->r[R_RATE] * h;
    x->i[I_COUNT] += 1;
    x->b[B_FLAG] = x->i[I_COUNT] % 2;
    x->time = t + h;
    return fmi2OK;
}
FMI2_Export fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }

FMI2_Export fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)c; (void)s; return fmi2Error; }
FMI2_Export fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) {
    (void)c; (void)s; return fmi2Error; }
FMI2_Export fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) {
    (void)c; (void)s; return fmi2Error; }
FMI2_Export fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) {
    (void)c; (void)s; (void)n; return fmi2Error; }
FMI2_Export fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[],
                                             size_t n) {
    (void)c; (void)s; (void)b; (void)n; return fmi2Error; }
FMI2_Export fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n,
                                               fmi2FMUstate *s) {
    (void)c; (void)b; (void)n; (void)s; return fmi2Error; }
FMI2_Export fmi2Status fmi2GetDirectionalDerivative(fmi2Component c,
        const fmi2ValueReference u[], size_t nu, const fmi2ValueReference z[], size_t nz,
        const fmi2Real du[], fmi2Real dz[]) {
    (void)c; (void)u; (void)nu; (void)z; (void)nz; (void)du; (void)dz; return fmi2Error; }
FMI2_Export fmi2Status fmi2SetRealInputDerivatives(fmi2Component c,
        const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], const fmi2Real v[]) {
    (void)c; (void)vr; (void)n; (void)o; (void)v; return fmi2Error; }
FMI2_Export fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c,
        const fmi2ValueReference vr[], size_t n, const fmi2Integer o[], fmi2Real v[]) {
    (void)c; (void)vr; (void)n; (void)o; (void)v; return fmi2Error; }
FMI2_Export fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v) {
    (void)c; (void)k; (void)v; return fmi2Discard; }
FMI2_Export fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v) {
    if (k != fmi2LastSuccessfulTime) return fmi2Discard;
    *v = ((Inst *)c)->time;
    return fmi2OK;
}
FMI2_Export fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k,
                                            fmi2Integer *v) {
    (void)c; (void)k; (void)v; return fmi2Discard; }
FMI2_Export fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k,
                                            fmi2Boolean *v) {
    (void)c; (void)k; (void)v; return fmi2Discard; }
FMI2_Export fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k,
                                           fmi2String *v) {
    (void)c; (void)k; (void)v; return fmi2Discard; }
