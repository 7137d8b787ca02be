/* Pulse-echo ultrasonic thickness gauge, FMI 2.0 Co-Simulation slave.
 *
 * The plant says what the transducer sees: the back-wall echo's round-trip time from the probe
 * face and its amplitude (fmus/plant/README.md, "Ultrasonic echo"). The gauge converts the time
 * with the velocity it is set to, as a real one does, and decides when to read.
 *
 * Every sample period T_s, with the inputs held over the communication step:
 *   acceptable  = in_contact >= 0.5 and contact_normal_force >= force_min and |probe_tilt| <= tilt_max
 *                 and echo_time > 0 and echo_amplitude >= amplitude_min
 *   the force's exponentially weighted mean and variance (time constant settling_time / 3) are
 *   tracked from the first acceptable sample on; steady = their std dev <= force_std_max;
 *   settled     = acceptable for at least settling_time and steady;
 *   a reading is taken when settled and (first reading, or measurement_interval since the last):
 *       reading     = v_cal echo_time / 2 + zero_offset + sigma N(0, 1), rounded to resolution
 *       v_cal       = sound_velocity (1 + velocity_calibration_error)
 *       sigma       = (noise_std + noise_tilt |tilt| / tilt_max + noise_force std(F) /
 *                      force_std_max) / echo_amplitude        (timing jitter grows as 1 / SNR)
 *   leaving the acceptable region restarts settling and clears `valid`.
 * Outputs change only inside fmi2DoStep, so none depends directly on an input.
 */
#include "fmi2Functions.h"
#include "fmi2_common.h"
#include "gauge_config.h"
#include "slave_support.h"
#include "fmu_rng.h"

typedef struct {
    double r[N_REAL];
    int32_t i[N_INT];
    double time;
    long settle_count;    /* acceptable samples in a row */
    long since_reading;   /* samples since the last reading */
    double f_mean, f_var; /* exponentially weighted force statistics, N and N^2 */
    double alpha;         /* their update weight per sample */
    int valid;
    FmuRng rng;
    FmuPhase phase;
} GaugeState;

typedef struct {
    GaugeState s;
    FmuLogger log;
} Gauge;

static void state_defaults(GaugeState *s) {
    memset(s, 0, sizeof *s);
    for (int k = 0; k < N_REAL; k++) s->r[k] = REAL_START[k];
    for (int k = 0; k < N_INT; k++) s->i[k] = INT_START[k];
    s->phase = FMU_INSTANTIATED;
}

/* Whole samples are counted, so durations carry no rounding drift. */
static int elapsed(long count, double ts, double duration) {
    return (double)count * ts >= duration - 1e-9 * (1.0 + duration);
}

static void take_reading(GaugeState *s, double tilt, double force_std) {
    double *r = s->r;
    double v_cal = r[R_sound_velocity] * (1.0 + r[R_velocity_calibration_error]);
    double tof = r[R_echo_time];
    double sigma = (r[R_noise_std_mm] + r[R_noise_tilt_mm] * fabs(tilt) / r[R_tilt_max] +
                    r[R_noise_force_mm] * force_std / r[R_force_std_max]) / r[R_echo_amplitude];
    double mm = v_cal * tof / 2.0 * 1e3 + r[R_zero_offset_mm] + sigma * fmu_rng_normal(&s->rng);
    double res = r[R_resolution_mm];
    r[R_thickness_mm] = fmax(0.0, round(mm / res) * res);
    r[R_time_of_flight] = tof;
    r[R_n_valid] += 1.0;
    r[R_new_reading] = 1.0;
    s->since_reading = 0;
    s->valid = 1;
}

static void gauge_sample(GaugeState *s) {
    double *r = s->r;
    double force = r[R_contact_normal_force], tilt = r[R_probe_tilt];
    int acceptable = r[R_in_contact] >= 0.5 && force >= r[R_force_min] &&
                     fabs(tilt) <= r[R_tilt_max] && r[R_echo_time] > 0.0 &&
                     r[R_echo_amplitude] >= r[R_amplitude_min] && r[R_echo_amplitude] > 0.0;
    s->since_reading++;
    if (!acceptable) {
        s->settle_count = 0;
        s->valid = 0;
        r[R_settled] = 0.0;
        return;
    }
    if (s->settle_count == 0) {
        s->f_mean = force;
        s->f_var = 0.0;
    } else {
        double dev = force - s->f_mean;
        s->f_mean += s->alpha * dev;
        s->f_var = (1.0 - s->alpha) * (s->f_var + s->alpha * dev * dev);
    }
    s->settle_count++;
    double force_std = sqrt(s->f_var);
    int steady = force_std <= r[R_force_std_max];
    if (!steady) s->valid = 0;
    int settled = steady && elapsed(s->settle_count, r[R_T_s], r[R_settling_time]);
    r[R_settled] = settled ? 1.0 : 0.0;
    int due = r[R_n_valid] == 0.0 ||
              elapsed(s->since_reading, r[R_T_s], r[R_measurement_interval]);
    if (settled && due) take_reading(s, tilt, force_std);
}

static fmi2Status gauge_check_parameters(Gauge *g) {
    const double *r = g->s.r;
    const FmuLogger *lg = &g->log;
    int ok =
        sv_require(lg, r[R_T_s] > 0.0, "T_s", r[R_T_s], "> 0") &&
        sv_require(lg, r[R_sound_velocity] > 0.0, "sound_velocity", r[R_sound_velocity], "> 0") &&
        sv_require(lg, r[R_velocity_calibration_error] > -1.0, "velocity_calibration_error",
                   r[R_velocity_calibration_error], "> -1") &&
        sv_require(lg, r[R_amplitude_min] >= 0.0, "amplitude_min", r[R_amplitude_min], ">= 0") &&
        sv_require(lg, r[R_force_min] >= 0.0, "force_min", r[R_force_min], ">= 0") &&
        sv_require(lg, r[R_force_std_max] > 0.0, "force_std_max", r[R_force_std_max], "> 0") &&
        sv_require(lg, r[R_settling_time] >= 0.0, "settling_time", r[R_settling_time], ">= 0") &&
        sv_require(lg, r[R_tilt_max] > 0.0 && r[R_tilt_max] < 1.5707963267948966, "tilt_max",
                   r[R_tilt_max], "in (0, pi/2)") &&
        sv_require(lg, r[R_measurement_interval] >= 0.0, "measurement_interval",
                   r[R_measurement_interval], ">= 0") &&
        sv_require(lg, r[R_noise_std_mm] >= 0.0, "noise_std_mm", r[R_noise_std_mm], ">= 0") &&
        sv_require(lg, r[R_noise_tilt_mm] >= 0.0, "noise_tilt_mm", r[R_noise_tilt_mm], ">= 0") &&
        sv_require(lg, r[R_noise_force_mm] >= 0.0, "noise_force_mm", r[R_noise_force_mm],
                   ">= 0") &&
        sv_require(lg, r[R_resolution_mm] > 0.0, "resolution_mm", r[R_resolution_mm], "> 0");
    return ok ? fmi2OK : fmi2Error;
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
    (void)resources; (void)visible;
    if (!fmu_instance_accepted(cb, instanceName, fmuType, guid, MODEL_GUID, loggingOn))
        return NULL;
    Gauge *g = (Gauge *)calloc(1, sizeof(Gauge));
    if (!g) return NULL;
    fmu_logger_init(&g->log, cb, instanceName, loggingOn);
    state_defaults(&g->s);
    return g;
}

FMI2_Export void fmi2FreeInstance(fmi2Component c) {
    Gauge *g = (Gauge *)c;
    if (!g) return;
    free(g->log.name);
    free(g);
}

FMI2_Export fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDefined, fmi2Real tol,
                                           fmi2Real start, fmi2Boolean stopDefined,
                                           fmi2Real stop) {
    (void)tolDefined; (void)tol; (void)stopDefined; (void)stop;
    ((Gauge *)c)->s.time = start;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    Gauge *g = (Gauge *)c;
    GaugeState *s = &g->s;
    if (gauge_check_parameters(g) != fmi2OK) return fmi2Error;
    double tau = s->r[R_settling_time] / 3.0;
    s->alpha = tau > 0.0 ? 1.0 - exp(-s->r[R_T_s] / tau) : 1.0;
    fmu_rng_seed(&s->rng, s->i[I_seed], 0x6a46);
    s->phase = FMU_STEPPING;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2Reset(fmi2Component c) {
    state_defaults(&((Gauge *)c)->s);
    return fmi2OK;
}

static void gauge_advance(Gauge *g, double t, double h, long n) {
    GaugeState *s = &g->s;
    s->r[R_new_reading] = 0.0;
    for (long k = 0; k < n; k++) gauge_sample(s);
    s->r[R_valid] = s->valid ? 1.0 : 0.0;
    s->time = t + h;
}

FMU_SAMPLED_DO_STEP(Gauge, R_T_s, gauge_advance)
FMU_COMMON_FUNCTIONS(Gauge)
FMU_TABLE_FUNCTIONS(Gauge, VARS, i)
FMU_NO_STRING_FUNCTIONS
/* The state holds no pointers (the random generator is a plain struct in it): a snapshot is a
 * copy. */
FMU_PLAIN_STATE_FUNCTIONS(Gauge, GaugeState)
FMU_UNSUPPORTED_FUNCTIONS
