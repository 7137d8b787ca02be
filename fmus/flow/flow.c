/* Water-current disturbance, FMI 2.0 Co-Simulation slave.
 *
 * Output v_current_B[1..3] (m/s), the current in the base frame {B} (z up), sampled every T_s:
 *
 *     v(t) = r(t) * ( U(t) d + g(t) d + x_k )            (no series file)
 *     v(t) = r(t) * ( S(t)   + g(t) d + x_k )            (series file; S(t) = speed * d or a vector)
 *
 *   d     direction_B normalised;
 *   r(t)  ramp: min(1, (t - t0) / ramp_time), 1 when ramp_time = 0 (t0 = the start time);
 *   U(t)  mean_speed, or step_speed from step_time on (step_time < 0: no step);
 *   g(t)  gust_amplitude * sin(2 pi (t - t0) / gust_period);
 *   x_k   per-axis first-order Gauss-Markov turbulence, advanced once per sample with the exact
 *         discretisation x_{k+1} = a x_k + sigma sqrt(1 - a^2) w_k, a = exp(-T_s / tau), so its
 *         standard deviation (sigma) and correlation time (tau) do not depend on T_s; x_0 is
 *         drawn from the stationary distribution (no start-up transient).
 *
 * Also output: the turbulent part r(t) x_k alone, its standard deviation r(t) sigma, its
 * correlation time and integral length scale, which the plant uses to make the turbulence of
 * each arm body partially coherent with the probe's (fmus/plant/README.md).
 * The output depends on time and state only (no inputs). Outputs are meaningful after
 * fmi2ExitInitializationMode, where parameters are checked and the series file is read.
 */
#include "fmi2Functions.h"
#include "fmi2_common.h"
#include "flow_config.h"
#include "slave_support.h"
#include "fmu_rng.h"
#include "fmu_uri.h"

#include <ctype.h>
#include <errno.h>

typedef struct {
    int n;          /* rows */
    int vector;     /* 1: rows are t,vx,vy,vz; 0: rows are t,speed along d */
    double *t;      /* n times, strictly increasing */
    double *v;      /* 3 n values (speed in v[3i] when !vector) */
} Series;

typedef struct {
    double r[N_REAL];
    int32_t i[N_INT];
    char *str[N_STRING];
    Series series;
    double time, t0;
    double x[3];      /* turbulence state, m/s */
    double dir[3];    /* unit direction */
    double a, b;      /* turbulence recursion coefficients */
    FmuRng rng;
    FmuPhase phase;
} FlowState;

typedef struct {
    FlowState s;
    FmuLogger log;
    char *resources;  /* folder path decoded from the resource URI, or NULL */
} Flow;

/* ---- state life cycle (the snapshot is a deep copy) ----------------------------------- */

static void series_free(Series *se) {
    free(se->t);
    free(se->v);
    memset(se, 0, sizeof *se);
}

static void state_free(FlowState *s) {
    for (int k = 0; k < N_STRING; k++) {
        free(s->str[k]);
        s->str[k] = NULL;
    }
    series_free(&s->series);
}

static int state_copy(FlowState *dst, const FlowState *src) {
    *dst = *src;
    for (int k = 0; k < N_STRING; k++) dst->str[k] = NULL;
    dst->series.t = dst->series.v = NULL;
    for (int k = 0; k < N_STRING; k++)
        if (!(dst->str[k] = fmu_strdup(src->str[k]))) return 0;
    if (src->series.n) {
        size_t n = (size_t)src->series.n;
        dst->series.t = (double *)malloc(n * sizeof(double));
        dst->series.v = (double *)malloc(3 * n * sizeof(double));
        if (!dst->series.t || !dst->series.v) return 0;
        memcpy(dst->series.t, src->series.t, n * sizeof(double));
        memcpy(dst->series.v, src->series.v, 3 * n * sizeof(double));
    }
    return 1;
}

static void state_defaults(FlowState *s) {
    memset(s, 0, sizeof *s);
    for (int k = 0; k < N_REAL; k++) s->r[k] = REAL_START[k];
    for (int k = 0; k < N_INT; k++) s->i[k] = INT_START[k];
    for (int k = 0; k < N_STRING; k++) s->str[k] = fmu_strdup(STRING_START[k]);
    s->phase = FMU_INSTANTIATED;
}

/* ---- the series file ------------------------------------------------------------------- */

/* Open name: absolute as is; relative in resources/ first, then the working folder. */
static FILE *open_series(const Flow *f, const char *name, char *where, size_t nwhere) {
    FILE *fp = NULL;
    if (name[0] == '/') {
        snprintf(where, nwhere, "%s", name);
        return fopen(name, "r");
    }
    if (f->resources) {
        snprintf(where, nwhere, "%s/%s", f->resources, name);
        if ((fp = fopen(where, "r"))) return fp;
    }
    snprintf(where, nwhere, "%s", name);
    fp = fopen(name, "r");
    if (!fp)
        snprintf(where, nwhere, "%s/%s or ./%s", f->resources ? f->resources : "(no resources)",
                 name, name);
    return fp;
}

/* Parses "a, b, c" into vals; returns the count, or -1 on a malformed field. */
static int parse_row(char *line, double *vals, int max) {
    int n = 0;
    char *p = line;
    for (;;) {
        while (*p == ' ' || *p == '\t') p++;
        char *end;
        errno = 0;
        double v = strtod(p, &end);
        if (end == p || errno == ERANGE || !isfinite(v)) return -1;
        if (n < max) vals[n] = v;
        n++;
        p = end;
        while (*p == ' ' || *p == '\t' || *p == '\r' || *p == '\n') p++;
        if (*p == '\0') return n;
        if (*p != ',') return -1;
        p++;
    }
}

static int is_blank_or_comment(const char *line) {
    while (isspace((unsigned char)*line)) line++;
    return *line == '\0' || *line == '#';
}

/* A header line: every comma-separated field starts with a letter and is not a number
 * ("t, vx, vy, vz"; but "nan, 1" is a malformed data row). */
static int is_header(const char *line) {
    for (const char *p = line;;) {
        while (*p == ' ' || *p == '\t') p++;
        char *end;
        strtod(p, &end);
        if (!isalpha((unsigned char)*p) || end != p) return 0;
        p = strchr(p, ',');
        if (!p) return 1;
        p++;
    }
}

static fmi2Status load_series(Flow *f) {
    FlowState *s = &f->s;
    series_free(&s->series);
    const char *name = s->str[S_series_file];
    if (!name || !name[0]) return fmi2OK;
    char where[4096];
    FILE *fp = open_series(f, name, where, sizeof where);
    if (!fp) {
        fmu_log(&f->log, fmi2Error, "logStatusError",
                "series_file '%s': cannot open %s (%s)", name, where, strerror(errno));
        return fmi2Error;
    }
    char line[4096];
    int lineno = 0, cap = 0, ncol = 0, data_rows = 0;
    Series se = {0};
    fmi2Status st = fmi2OK;
    while (fgets(line, sizeof line, fp)) {
        lineno++;
        if (!strchr(line, '\n') && !feof(fp)) {
            fmu_log(&f->log, fmi2Error, "logStatusError", "series_file %s line %d: longer than %d "
                    "characters", where, lineno, (int)sizeof line - 2);
            st = fmi2Error;
            break;
        }
        if (is_blank_or_comment(line)) continue;
        double vals[5];
        int n = parse_row(line, vals, 5);
        if (n < 0 && data_rows == 0 && ncol == 0 && is_header(line)) {
            ncol = -1;  /* a header line: accepted once, before the data */
            continue;
        }
        if (n != 2 && n != 4) {
            fmu_log(&f->log, fmi2Error, "logStatusError",
                    "series_file %s line %d: expected 2 (t, speed) or 4 (t, vx, vy, vz) "
                    "comma-separated finite numbers", where, lineno);
            st = fmi2Error;
            break;
        }
        if (data_rows == 0) {
            se.vector = n == 4;
        } else if ((n == 4) != se.vector) {
            fmu_log(&f->log, fmi2Error, "logStatusError",
                    "series_file %s line %d: %d columns, earlier rows have %d", where, lineno, n,
                    se.vector ? 4 : 2);
            st = fmi2Error;
            break;
        }
        if (data_rows > 0 && !(vals[0] > se.t[data_rows - 1])) {
            fmu_log(&f->log, fmi2Error, "logStatusError",
                    "series_file %s line %d: time %g does not increase (previous %g)", where,
                    lineno, vals[0], se.t[data_rows - 1]);
            st = fmi2Error;
            break;
        }
        if (data_rows == cap) {
            cap = cap ? 2 * cap : 64;
            double *t = (double *)realloc(se.t, (size_t)cap * sizeof(double));
            if (t) se.t = t;
            double *v = (double *)realloc(se.v, 3 * (size_t)cap * sizeof(double));
            if (v) se.v = v;
            if (!t || !v) {
                fmu_log(&f->log, fmi2Error, "logStatusError", "series_file %s: out of memory",
                        where);
                st = fmi2Error;
                break;
            }
        }
        se.t[data_rows] = vals[0];
        for (int k = 0; k < 3; k++) se.v[3 * data_rows + k] = se.vector ? vals[1 + k] : 0.0;
        if (!se.vector) se.v[3 * data_rows] = vals[1];
        data_rows++;
        if (ncol == 0) ncol = n;
    }
    fclose(fp);
    if (st == fmi2OK && data_rows == 0) {
        fmu_log(&f->log, fmi2Error, "logStatusError", "series_file %s: no data rows (%d lines)",
                where, lineno);
        st = fmi2Error;
    }
    if (st != fmi2OK) {
        series_free(&se);
        return st;
    }
    se.n = data_rows;
    s->series = se;
    fmu_log(&f->log, fmi2OK, "logEvents", "series_file %s: %d rows, %s", where, se.n,
            se.vector ? "vectors in {B}" : "speeds along direction_B");
    return fmi2OK;
}

/* Linear interpolation, held constant before the first and after the last row. */
static void series_at(const Series *se, double t, double out[3]) {
    int lo = 0, hi = se->n - 1;
    if (t <= se->t[0]) hi = 0;
    else if (t >= se->t[hi]) lo = hi;
    else {
        while (hi - lo > 1) {
            int mid = (lo + hi) / 2;
            if (se->t[mid] <= t) lo = mid;
            else hi = mid;
        }
    }
    double w = hi == lo ? 0.0 : (t - se->t[lo]) / (se->t[hi] - se->t[lo]);
    for (int k = 0; k < 3; k++) out[k] = (1.0 - w) * se->v[3 * lo + k] + w * se->v[3 * hi + k];
}

/* ---- the model ------------------------------------------------------------------------- */

static void flow_output(FlowState *s) {
    const double *r = s->r;
    double t = s->time, base[3];
    double ramp = r[R_ramp_time] > 0.0 ? fmin(1.0, fmax(0.0, (t - s->t0) / r[R_ramp_time])) : 1.0;
    double gust = r[R_gust_amplitude] *
                  sin(6.283185307179586 * (t - s->t0) / r[R_gust_period]);
    if (s->series.n) {
        series_at(&s->series, t, base);
        if (!s->series.vector) {
            double u = base[0];
            for (int k = 0; k < 3; k++) base[k] = u * s->dir[k];
        }
    } else {
        /* the 1e-9 s tolerance keeps a step at a sample instant on that sample */
        int stepped = r[R_step_time] >= 0.0 && t >= r[R_step_time] - 1e-9;
        double u = stepped ? r[R_step_speed] : r[R_mean_speed];
        for (int k = 0; k < 3; k++) base[k] = u * s->dir[k];
    }
    for (int k = 0; k < 3; k++) {
        s->r[R_v_current_B_1 + k] = ramp * (base[k] + gust * s->dir[k] + s->x[k]);
        s->r[R_v_turbulence_B_1 + k] = ramp * s->x[k];
    }
    /* the statistics the plant needs to decorrelate its bodies from the probe */
    s->r[R_turbulence_std] = ramp * r[R_turbulence_intensity];
    s->r[R_turbulence_correlation_time] = r[R_turbulence_time_constant];
    s->r[R_turbulence_length_scale] = r[R_integral_length_scale];
}

static fmi2Status flow_check_parameters(Flow *f) {
    const double *r = f->s.r;
    const FmuLogger *lg = &f->log;
    int ok = sv_require(lg, r[R_T_s] > 0.0, "T_s", r[R_T_s], "> 0") &&
             sv_require(lg, r[R_ramp_time] >= 0.0, "ramp_time", r[R_ramp_time], ">= 0") &&
             sv_require(lg, r[R_gust_period] > 0.0, "gust_period", r[R_gust_period], "> 0") &&
             sv_require(lg, r[R_turbulence_intensity] >= 0.0, "turbulence_intensity",
                        r[R_turbulence_intensity], ">= 0") &&
             sv_require(lg, r[R_turbulence_time_constant] > 0.0, "turbulence_time_constant",
                        r[R_turbulence_time_constant], "> 0") &&
             sv_require(lg, r[R_integral_length_scale] >= 0.0, "integral_length_scale",
                        r[R_integral_length_scale], ">= 0");
    if (!ok) return fmi2Error;
    double n = sqrt(r[R_direction_B_1] * r[R_direction_B_1] + r[R_direction_B_2] * r[R_direction_B_2] +
                    r[R_direction_B_3] * r[R_direction_B_3]);
    if (!(n > 1e-12)) {
        fmu_log(lg, fmi2Error, "logStatusError", "direction_B = (%g, %g, %g) refused: it must not "
                "be the zero vector", r[R_direction_B_1], r[R_direction_B_2], r[R_direction_B_3]);
        return fmi2Error;
    }
    for (int k = 0; k < 3; k++) f->s.dir[k] = r[R_direction_B_1 + k] / n;
    return fmi2OK;
}

/* ---- FMI functions --------------------------------------------------------------------- */

/* the variable tables behind FMU_TABLE_FUNCTIONS (Get/SetReal, Get/SetInteger) */
static const FmuVariables VARS = {
    N_REAL, N_INT, REAL_NAMES, REAL_KIND, INT_NAMES, NULL, NULL,
    "%s is a fixed parameter and cannot be set after initialization"};

FMI2_Export fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType,
                                          fmi2String guid, fmi2String resources,
                                          const fmi2CallbackFunctions *cb, fmi2Boolean visible,
                                          fmi2Boolean loggingOn) {
    (void)visible;
    if (!fmu_instance_accepted(cb, instanceName, fmuType, guid, MODEL_GUID, loggingOn))
        return NULL;
    Flow *f = (Flow *)calloc(1, sizeof(Flow));
    if (!f) return NULL;
    fmu_logger_init(&f->log, cb, instanceName, loggingOn);
    f->resources = fmu_uri_to_path(resources);
    state_defaults(&f->s);
    return f;
}

FMI2_Export void fmi2FreeInstance(fmi2Component c) {
    Flow *f = (Flow *)c;
    if (!f) return;
    state_free(&f->s);
    free(f->resources);
    free(f->log.name);
    free(f);
}

FMI2_Export fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDefined, fmi2Real tol,
                                           fmi2Real start, fmi2Boolean stopDefined,
                                           fmi2Real stop) {
    (void)tolDefined; (void)tol; (void)stopDefined; (void)stop;
    Flow *f = (Flow *)c;
    f->s.t0 = f->s.time = start;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Flow *f = (Flow *)c;
    FlowState *s = &f->s;
    if (flow_check_parameters(f) != fmi2OK || load_series(f) != fmi2OK) return fmi2Error;
    double sigma = s->r[R_turbulence_intensity];
    s->a = exp(-s->r[R_T_s] / s->r[R_turbulence_time_constant]);
    s->b = sigma * sqrt(1.0 - s->a * s->a);
    fmu_rng_seed(&s->rng, s->i[I_seed], 0x7f10);
    for (int k = 0; k < 3; k++) s->x[k] = sigma * fmu_rng_normal(&s->rng);
    flow_output(s);
    s->phase = FMU_STEPPING;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2Reset(fmi2Component c) {
    Flow *f = (Flow *)c;
    state_free(&f->s);
    state_defaults(&f->s);
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                     fmi2String value[]) {
    Flow *f = (Flow *)c;
    for (size_t k = 0; k < nvr; k++) {
        if (vr[k] >= N_STRING) return fmu_unknown_vr(&f->log, "String", vr[k]);
        value[k] = f->s.str[vr[k]];
    }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                     const fmi2String value[]) {
    Flow *f = (Flow *)c;
    for (size_t k = 0; k < nvr; k++) {
        if (vr[k] >= N_STRING) return fmu_unknown_vr(&f->log, "String", vr[k]);
        if (fmu_parameters_locked(f->s.phase)) {
            fmu_log(&f->log, fmi2Error, "logStatusError", VARS.locked_format,
                    STRING_NAMES[vr[k]]);
            return fmi2Error;
        }
        char *copy = fmu_strdup(value[k]);
        if (!copy) return fmi2Error;
        free(f->s.str[vr[k]]);
        f->s.str[vr[k]] = copy;
    }
    return fmi2OK;
}

static void flow_advance(Flow *f, double t, double h, long n) {
    FlowState *s = &f->s;
    for (long k = 0; k < n; k++)
        for (int j = 0; j < 3; j++) s->x[j] = s->a * s->x[j] + s->b * fmu_rng_normal(&s->rng);
    s->time = t + h;
    flow_output(s);
}

FMU_SAMPLED_DO_STEP(Flow, R_T_s, flow_advance)

FMI2_Export fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *state) {
    Flow *f = (Flow *)c;
    FlowState *snap = (FlowState *)*state;
    if (snap) state_free(snap);
    else if (!(snap = (FlowState *)calloc(1, sizeof(FlowState)))) return fmi2Error;
    if (!state_copy(snap, &f->s)) {
        state_free(snap);
        free(snap);
        *state = NULL;
        fmu_log(&f->log, fmi2Error, "logStatusError", "out of memory saving the FMU state");
        return fmi2Error;
    }
    *state = snap;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate state) {
    Flow *f = (Flow *)c;
    if (!state) return fmi2Error;
    FlowState copy;
    if (!state_copy(&copy, (const FlowState *)state)) {
        state_free(&copy);
        fmu_log(&f->log, fmi2Error, "logStatusError", "out of memory restoring the FMU state");
        return fmi2Error;
    }
    state_free(&f->s);
    f->s = copy;
    return fmi2OK;
}

static void snapshot_release(void *snap) { state_free((FlowState *)snap); }

FMI2_Export fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *state) {
    (void)c;
    return fmu_free_snapshot(state, snapshot_release);
}

FMU_COMMON_FUNCTIONS(Flow)
FMU_TABLE_FUNCTIONS(Flow, VARS, i)
FMU_UNSUPPORTED_FUNCTIONS
