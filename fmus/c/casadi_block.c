/* FMI 2.0 Co-Simulation wrapper around one CasADi-generated discrete-time block
 *
 *     x[k+1], y[k] = f(x[k], u[k], p, t_k)
 *
 * "block_config.h" (written by controllers/block_export.py) lays out every variable in one array
 * r[] indexed by value reference: parameters, then states (FMI locals), inputs, outputs, and one
 * hidden slot holding the sample time t_k. CasADi's arguments point straight into r[].
 *
 * Semantics (the contract the master relies on):
 *   - outputs reflect the current state and the inputs last set (direct feedthrough is
 *     recomputed lazily on fmi2GetReal after any fmi2SetReal);
 *   - fmi2DoStep(t, h) runs h / T_s sub-steps with the inputs held; h must be a whole multiple
 *     of the sample period T_s, otherwise fmi2Error with a logged reason;
 *   - non-finite values are refused on fmi2SetReal with fmi2Error naming the variable.
 * One evaluation of f gives both y[k] and x[k+1]; a doStep right after the outputs were read
 * with unchanged inputs reuses it, so a 1 kHz block costs one evaluation per step.
 *
 * The subexpressions of f that depend on parameters only are a function of their own
 * (controllers/block_export.py: split_parametric), evaluated into pre[] at the first evaluation
 * after initialisation and after any parameter was set (fmi2SetReal of a parameter,
 * fmi2SetInteger); f reads them from there. A block specialised on an enumeration (a choice of
 * law) has one f and one pre per item, BLOCK_EVALS[v] and BLOCK_PRES[v]: block_variant() picks
 * v from the enumeration values whenever pre[] is evaluated.
 */
#include "fmi2Functions.h"
#include "fmi2_common.h"
#include "block_gen.h"
#include "block_config.h"

typedef struct {
    double r[N_SLOTS];
    double xnext[N_STATE + 1];
    double pre[N_PRE + 1];  /* the parameter-only subexpressions (BLOCK_PRES) */
    int dirty;          /* outputs must be recomputed before they are read */
    int pre_dirty;      /* a parameter changed since pre[] was evaluated */
    int variant;        /* which f the enumeration values select (valid with pre[]) */
    double time;
    FmuPhase phase;
} BlockState;

typedef struct {
    BlockState s;
    FmuLogger log;
    /* CasADi's argument and result pointers, into s (whose address never changes): set once
     * (block_pointers), as the generated SX code does not write them */
    const casadi_real *arg[BLOCK_SZ_ARG + 1];
    casadi_real *res[BLOCK_SZ_RES + 1];
    casadi_real *res_pre[BLOCK_SZ_RES + 1];
    casadi_int iw[BLOCK_SZ_IW + 1];
    casadi_real w[BLOCK_SZ_W + 1];
} Block;

static void block_pointers(Block *b) {
    for (int i = 0; i < BLOCK_N_IN; i++) b->arg[i] = b->s.r + ARG_SLOT[i];
    b->arg[BLOCK_N_IN] = b->s.pre;
    for (int j = 0; j < BLOCK_N_OUT; j++)
        b->res[j] = RES_IS_STATE[j] ? b->s.xnext + RES_SLOT[j] : b->s.r + RES_SLOT[j];
    b->res_pre[0] = b->s.pre;
}

static void block_defaults(Block *b) {
    memset(&b->s, 0, sizeof b->s);
    for (int i = 0; i < N_REAL; i++) b->s.r[i] = START[i];
    b->s.dirty = 1;
    b->s.phase = FMU_INSTANTIATED;
    b->s.pre_dirty = 1;
}

static int block_eval(Block *b) {
    if (b->s.pre_dirty) {
        b->s.variant = block_variant(b->s.r);
        if (BLOCK_PRES[b->s.variant](b->arg, b->res_pre, b->iw, b->w, 0)) return 1;
        b->s.pre_dirty = 0;
    }
    return BLOCK_EVALS[b->s.variant](b->arg, b->res, b->iw, b->w, 0);
}

static fmi2Status block_refresh(Block *b) {
    if (!b->s.dirty) return fmi2OK;
    if (block_eval(b)) {
        fmu_log(&b->log, fmi2Error, "logStatusError", "evaluation of " BLOCK_NAME " failed");
        return fmi2Error;
    }
    b->s.dirty = 0;
    return fmi2OK;
}

FMI2_Export fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType,
                                          fmi2String guid, fmi2String resources,
                                          const fmi2CallbackFunctions *cb, fmi2Boolean visible,
                                          fmi2Boolean loggingOn) {
    (void)resources; (void)visible;
    if (!fmu_instance_accepted(cb, instanceName, fmuType, guid, BLOCK_GUID, loggingOn))
        return NULL;
    Block *b = (Block *)calloc(1, sizeof(Block));
    if (!b) return NULL;
    fmu_logger_init(&b->log, cb, instanceName, loggingOn);
    block_defaults(b);
    block_pointers(b);
    return b;
}

FMI2_Export void fmi2FreeInstance(fmi2Component c) {
    Block *b = (Block *)c;
    if (!b) return;
    free(b->log.name);
    free(b);
}

FMI2_Export fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDefined,
                                           fmi2Real tol, fmi2Real start, fmi2Boolean stopDefined,
                                           fmi2Real stop) {
    (void)tolDefined; (void)tol; (void)stopDefined; (void)stop;
    Block *b = (Block *)c;
    b->s.time = start;
    b->s.r[TIME_SLOT] = start;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Block *b = (Block *)c;
    if (!(b->s.r[TS_VR] > 0.0)) {
        fmu_log(&b->log, fmi2Error, "logStatusError", "T_s = %g: the sample period must be > 0",
                b->s.r[TS_VR]);
        return fmi2Error;
    }
    b->s.phase = FMU_STEPPING;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2Reset(fmi2Component c) {
    block_defaults((Block *)c);
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                   fmi2Real value[]) {
    Block *b = (Block *)c;
    if (nvr && block_refresh(b) != fmi2OK) return fmi2Error;
    return fmu_get_reals(&b->log, N_REAL, b->s.r, vr, nvr, value);
}

static fmi2Status block_set(Block *b, fmi2ValueReference vr, double v) {
    if (vr >= N_REAL) return fmu_unknown_vr(&b->log, "Real", vr);
    if (!isfinite(v)) {
        fmu_log(&b->log, fmi2Error, "logStatusError", "%s: non-finite value %g refused",
                NAMES[vr], v);
        return fmi2Error;
    }
    int is_input = vr >= INPUT_BEGIN && vr < INPUT_END;
    int is_output = vr >= OUTPUT_BEGIN && vr < OUTPUT_END;
    int is_fixed = vr == TS_VR || (vr >= STATE_BEGIN && vr < STATE_END);
    if (is_output || (is_fixed && b->s.phase == FMU_STEPPING)) {
        fmu_log(&b->log, fmi2Error, "logStatusError", "%s cannot be set %s", NAMES[vr],
                is_output ? "(it is an output)" : "after initialization");
        return fmi2Error;
    }
    (void)is_input;
    b->s.r[vr] = v;
    b->s.dirty = 1;
    if (vr < N_PARAM_REAL) b->s.pre_dirty = 1;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                   const fmi2Real value[]) {
    Block *b = (Block *)c;
    for (size_t i = 0; i < nvr; i++) {
        /* the master's every-step call: a finite value for an input (anything else is checked
         * and refused with its reason by block_set) */
        if (vr[i] >= INPUT_BEGIN && vr[i] < INPUT_END && isfinite(value[i])) {
            b->s.r[vr[i]] = value[i];
            b->s.dirty = 1;
        } else if (block_set(b, vr[i], value[i]) != fmi2OK) {
            return fmi2Error;
        }
    }
    return fmi2OK;
}

/* Integer parameters (e.g. a controller's mode) live in r[] as doubles for CasADi. */
FMI2_Export fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                      fmi2Integer value[]) {
    Block *b = (Block *)c;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] >= N_INT) return fmi2Error;
        value[i] = (fmi2Integer)lround(b->s.r[INT_SLOT[vr[i]]]);
    }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                      const fmi2Integer value[]) {
    Block *b = (Block *)c;
    for (size_t i = 0; i < nvr; i++) {
        if (vr[i] >= N_INT) return fmu_unknown_vr(&b->log, "Integer", vr[i]);
        int k = vr[i];
        if (value[i] < INT_MIN_V[k] || value[i] > INT_MAX_V[k]) {
            fmu_log(&b->log, fmi2Error, "logStatusError", "%s = %d is outside [%d, %d]",
                    INT_NAMES[k], value[i], INT_MIN_V[k], INT_MAX_V[k]);
            return fmi2Error;
        }
        b->s.r[INT_SLOT[k]] = (double)value[i];
        b->s.dirty = 1;
        b->s.pre_dirty = 1;  /* every Integer is a parameter */
    }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h,
                                  fmi2Boolean noSetFMUStatePriorToCurrentPoint) {
    (void)noSetFMUStatePriorToCurrentPoint;
    Block *b = (Block *)c;
    double ts = b->s.r[TS_VR];
    long n;
    if (fmu_sample_steps(&b->log, t, h, ts, &n) != fmi2OK) return fmi2Error;
    for (long k = 0; k < n; k++) {
        double tk = t + (double)k * ts;
        /* The outputs read at t (fmi2GetReal after the last input change) came from the same
         * evaluation f(x, u, t) that this sub-step needs: reuse its x_next. */
        int cached = k == 0 && !b->s.dirty && fabs(b->s.r[TIME_SLOT] - tk) <= 1e-9 * ts;
        b->s.r[TIME_SLOT] = tk;
        if (!cached && block_eval(b)) {
            fmu_log(&b->log, fmi2Error, "logStatusError", "evaluation failed at t = %g", t);
            return fmi2Error;
        }
        for (int i = 0; i < N_STATE; i++) {
            if (!isfinite(b->s.xnext[i])) {
                fmu_log(&b->log, fmi2Error, "logStatusError",
                        "state %s became non-finite at t = %.9g s", NAMES[STATE_BEGIN + i],
                        b->s.r[TIME_SLOT]);
                return fmi2Error;
            }
            b->s.r[STATE_BEGIN + i] = b->s.xnext[i];
        }
    }
    b->s.time = t + h;
    b->s.r[TIME_SLOT] = b->s.time;
    b->s.dirty = 1;
    return fmi2OK;
}

FMU_COMMON_FUNCTIONS(Block)
FMU_NO_STRING_FUNCTIONS
FMU_PLAIN_STATE_FUNCTIONS(Block, BlockState)
FMU_UNSUPPORTED_FUNCTIONS
