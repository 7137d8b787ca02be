/* The HIL FMU: an FMI 2.0 Co-Simulation slave that is the DCP 1.0 master of one DCP slave (a
 * robot's real-time PC or the emulator) over UDP/IPv4, and that slave's data peer: it sends
 * the slave's inputs and receives its outputs itself, on hardware/dcp's master link.
 *
 * Life cycle (hardware/README.md has the PDUs):
 *   the first output read in initialization mode (or fmi2ExitInitializationMode): register,
 *     configure (time resolution, scopes, inputs, outputs, network information, the slave
 *     parameters the importer set), prepare, configure, the inputs, initialize, send_outputs:
 *     the initial outputs (re-initialized up to 3 times if that data PDU is lost);
 *   fmi2ExitInitializationMode: the inputs, STC_run twice -> RUNNING;
 *   fmi2DoStep(t, h), h = n resolution steps:
 *     NRT: the inputs, STC_do_step(n) -> COMPUTED, STC_send_outputs -> the outputs;
 *     SRT: the inputs and a round-trip probe (INF_state), then the outputs of the slave's tick
 *       due for this step: the slave publishes once per tick, the data sequence id numbers its
 *       ticks, and the due time of tick i is anchor + i P on this machine's clock, the anchor
 *       being the earliest arrival seen (a leaky minimum: it rises by P/1000 per step, so a
 *       slave clock up to 0.1 % slow is followed). The step returns with the newest outputs
 *       of that tick or a later one; if none came by due + dcp_step_timeout it holds the last
 *       outputs and counts a deadline miss. The co-simulation is paced by the slave's clock.
 *   fmi2Terminate: STC_stop, STC_deregister, then the datagrams still in flight are taken.
 * A link failure (no data for dcp_watchdog, more than dcp_max_missed misses in a row, the
 * slave in its Error superstate, the slave's port closed (ICMP port unreachable: its process
 * is gone, told apart from silence), a key mode not shared (dcp_key_file), a socket error)
 * makes fmi2DoStep return fmi2Error naming the link, and every later call too; the slave is left as it is (its own watchdog holds it safe
 * until a master resets it).
 */
#define _POSIX_C_SOURCE 200809L /* sockets */
#include "fmi2Functions.h"
#include "fmi2_common.h"

#include <arpa/inet.h>
#include <limits.h>
#include <netinet/in.h>
#include <stdint.h>
#include <sys/socket.h>
#include <unistd.h>

#include "dcp.h"
#include "dcp_master.h"
#include "dcp_udp.h"

typedef struct {
    char fmi;                 /* 'R', 'I', 'B': the FMI type of the FMU's variable */
    unsigned vr;              /* its FMI value reference */
    unsigned long long dcp_vr;
    uint8_t dcp_type;
} HilSlaveVar;

#include "hil_config.h"

#define IN_DATA_ID 1
#define OUT_DATA_ID 2
#define SETUP_TIMEOUT_US 500000L   /* a configuration request (3 attempts) */
#define WORK_TIMEOUT_US 10000000L  /* a transition during which the slave does model work */
#define INIT_ATTEMPTS 3
enum { MODE_SRT = 1, MODE_NRT = 2 };

typedef struct {
    FmuLogger log;
    FmuPhase phase;
    double time;                   /* end of the last successful step */
    /* + 1: a slave may have no variable of a type (no zero-length arrays in C99) */
    double r[N_REAL + 1];
    int iv[N_INT + 1];
    fmi2Boolean bv[N_BOOL + 1];
    char *sv[N_STRING + 1];
    /* which slave parameters the importer set (only those are sent, as CFG_parameter) */
    unsigned char r_set[N_REAL + 1], i_set[N_INT + 1], b_set[N_BOOL + 1];
    char where[200];               /* "DCP slave 'plant' at 127.0.0.1:8080", for messages */
    dcp_link *link;
    int up, running, failed, mode;
    int64_t period_ns;
    /* SRT: the slave's tick grid on this machine's clock */
    int have_target;
    uint64_t target, run_count, seen_count;
    int64_t anchor_ns, last_rx_ns;
    /* health */
    uint64_t steps, missed, late, consec_missed, max_consec_missed, rtt_samples;
    /* input data PDUs sent: the sequence id of the next one (unwrapped), the emulator logs
     * the id it applied at each tick, so a log can say which step's inputs a tick used */
    uint64_t inputs_sent;
    int64_t longest_gap_ns;
    FILE *steps_log;
    char error[600];
} Hil;

#define LOGE(h, ...) fmu_log(&(h)->log, fmi2Error, "logStatusError", __VA_ARGS__)

static int64_t now_ns(void) { return dcp_now_ns(); }

#include "hil_link.h"
#include "hil_stepping.h"

/* ---- FMI: life cycle ------------------------------------------------------------------- */

static void set_defaults(Hil *h)
{
    for (int k = 0; k < N_REAL; k++) h->r[k] = REAL_START[k];
    for (int k = 0; k < N_INT; k++) h->iv[k] = INT_START[k];
    for (int k = 0; k < N_BOOL; k++) h->bv[k] = BOOL_START[k] ? fmi2True : fmi2False;
    for (int k = 0; k < N_STRING; k++) {
        free(h->sv[k]);
        h->sv[k] = fmu_strdup(STRING_START[k]);
    }
    memset(h->r_set, 0, sizeof h->r_set);
    memset(h->i_set, 0, sizeof h->i_set);
    memset(h->b_set, 0, sizeof h->b_set);
    h->failed = h->have_target = 0;
    h->steps = h->missed = h->late = h->consec_missed = h->max_consec_missed = h->rtt_samples = 0;
    h->longest_gap_ns = 0;
    h->error[0] = 0;
    h->time = 0.0;
    snprintf(h->where, sizeof h->where, "DCP slave '%s'", HIL_SLAVE_NAME);
}

FMI2_Export fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                                          fmi2String resources, const fmi2CallbackFunctions *cb,
                                          fmi2Boolean visible, fmi2Boolean logging_on)
{
    (void)resources; (void)visible;
    if (!fmu_instance_accepted(cb, name, type, guid, HIL_GUID, logging_on)) return NULL;
    Hil *h = (Hil *)calloc(1, sizeof *h);
    if (!h) return NULL;
    fmu_logger_init(&h->log, cb, name, logging_on);
    set_defaults(h);
    h->phase = FMU_INSTANTIATED;
    return h;
}

FMI2_Export void fmi2FreeInstance(fmi2Component c)
{
    Hil *h = (Hil *)c;
    if (!h) return;
    link_close(h);
    for (int k = 0; k < N_STRING; k++) free(h->sv[k]);
    free(h->log.name);
    free(h);
}

FMI2_Export fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n,
                                           const fmi2String cats[])
{
    (void)n; (void)cats;
    ((Hil *)c)->log.logging_on = on;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tol_defined,
                                           fmi2Real tol, fmi2Real start, fmi2Boolean stop_defined,
                                           fmi2Real stop)
{
    (void)tol_defined; (void)tol; (void)stop_defined; (void)stop;
    ((Hil *)c)->time = start;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    ((Hil *)c)->phase = FMU_INITIALIZING;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    Hil *h = (Hil *)c;
    if (slave_run(h) != fmi2OK) return fmi2Error;
    update_health_outputs(h);
    h->phase = FMU_STEPPING;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2Terminate(fmi2Component c)
{
    Hil *h = (Hil *)c;
    link_close(h);
    h->phase = FMU_TERMINATED;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2Reset(fmi2Component c)
{
    Hil *h = (Hil *)c;
    link_close(h);
    set_defaults(h);
    h->phase = FMU_INSTANTIATED;
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real step,
                                  fmi2Boolean no_prior)
{
    (void)no_prior;
    Hil *h = (Hil *)c;
    if (h->phase != FMU_STEPPING) {
        LOGE(h, "fmi2DoStep outside step mode");
        return fmi2Error;
    }
    if (h->failed) {
        LOGE(h, "%s", h->error);
        return fmi2Error;
    }
    long n;
    double res = (double)HIL_RES_NUM / HIL_RES_DEN;
    if (!fmu_whole_steps(step, res, &n)) {
        LOGE(h, "communication step %.17g s at t = %.17g s is not a whole multiple of the "
             "slave's time resolution %.17g s", step, t, res);
        return fmi2Error;
    }
    fmi2Status st = h->mode == MODE_NRT ? step_nrt(h, t, n) : step_srt(h, t, n);
    update_health_outputs(h);
    if (st != fmi2OK) return st;
    h->steps++;
    h->time = t + step;
    return fmi2OK;
}

/* ---- FMI: variables -------------------------------------------------------------------- */

/* Whether a variable of this kind may be set now; logs the refusal. */
static int settable(Hil *h, int kind, const char *name)
{
    if (kind == 2) {
        LOGE(h, "%s cannot be set (it is an output)", name);
        return 0;
    }
    if (kind == 0 && (fmu_parameters_locked(h->phase) || h->up)) {
        LOGE(h, "%s is a fixed parameter: it cannot be set after %s", name,
             h->up ? "the slave was configured (the first output read in initialization mode)"
                   : "initialization");
        return 0;
    }
    return 1;
}

/* An output read in initialization mode brings the slave up: its outputs are its own. */
static fmi2Status outputs_ready(Hil *h)
{
    if (h->phase == FMU_INITIALIZING && !h->up) return slave_up(h);
    return fmi2OK;
}

/* An output among vr[] (up to the first unknown reference, which the getter refuses) read in
 * initialization mode brings the slave up first. */
static fmi2Status outputs_ready_for(Hil *h, const unsigned char *kind, size_t n,
                                    const fmi2ValueReference vr[], size_t nvr)
{
    for (size_t k = 0; k < nvr && vr[k] < n; k++)
        if (kind[vr[k]] == 2) return outputs_ready(h);
    return fmi2OK;
}

/* The getters are fmi2_common.h's once the slave is up. */
#define HIL_GETTER(FN, T, N, KIND, GET_MANY, VALUES)                                           \
    FMI2_Export fmi2Status FN(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,     \
                              T value[])                                                       \
    {                                                                                          \
        Hil *h = (Hil *)c;                                                                     \
        if (outputs_ready_for(h, KIND, N, vr, nvr) != fmi2OK) return fmi2Error;               \
        return GET_MANY(&h->log, N, h->VALUES, vr, nvr, value);                                \
    }
HIL_GETTER(fmi2GetReal, fmi2Real, N_REAL, REAL_KIND, fmu_get_reals, r)
HIL_GETTER(fmi2GetInteger, fmi2Integer, N_INT, INT_KIND, fmu_get_ints, iv)
HIL_GETTER(fmi2GetBoolean, fmi2Boolean, N_BOOL, BOOL_KIND, fmu_get_bools, bv)

FMI2_Export fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                     fmi2String value[])
{
    Hil *h = (Hil *)c;
    for (size_t k = 0; k < nvr; k++) {
        if (vr[k] >= N_STRING) return fmu_unknown_vr(&h->log, "String", vr[k]);
        value[k] = h->sv[vr[k]];
    }
    return fmi2OK;
}

/* Whether value reference i of a type with n variables may be set now; logs the refusal. */
static int may_set(Hil *h, const char *type, fmi2ValueReference i, size_t n,
                   const unsigned char *kind, const char *const *names)
{
    if (i >= n) {
        fmu_unknown_vr(&h->log, type, i);
        return 0;
    }
    return settable(h, kind[i], names[i]);
}

/* The setters are the HIL FMU's own, not fmi2_common.h's: a parameter also locks once the slave
 * is configured (not only after initialization), each records that it was set (only those go
 * to the slave as CFG_parameter), and the link's timings have their ranges. One value each; the
 * loop over vr[] stops at the first refused value, the earlier ones being written. */
static fmi2Status set_real(Hil *h, fmi2ValueReference i, fmi2Real x)
{
    if (i < N_REAL && !isfinite(x)) {  /* refused before anything else */
        LOGE(h, "%s: non-finite value %g refused", REAL_NAMES[i], x);
        return fmi2Error;
    }
    if (!may_set(h, "Real", i, N_REAL, REAL_KIND, REAL_NAMES)) return fmi2Error;
    if ((i == R_DCP_STEP_TIMEOUT && x < 0.0) || (i == R_DCP_WATCHDOG && x <= 0.0)) {
        LOGE(h, "%s = %g refused: it must be %s", REAL_NAMES[i], x,
             i == R_DCP_WATCHDOG ? "> 0 (the link is always watched)" : ">= 0");
        return fmi2Error;
    }
    h->r[i] = x;
    h->r_set[i] = 1;
    return fmi2OK;
}

static fmi2Status set_integer(Hil *h, fmi2ValueReference i, fmi2Integer x)
{
    if (!may_set(h, "Integer", i, N_INT, INT_KIND, INT_NAMES)) return fmi2Error;
    /* declared ranges, and an Enumeration's items (dcp_mode: SRT, NRT) */
    if (x < INT_MIN_V[i] || x > INT_MAX_V[i]) {
        LOGE(h, "%s = %d is outside [%d, %d]", INT_NAMES[i], x, INT_MIN_V[i], INT_MAX_V[i]);
        return fmi2Error;
    }
    h->iv[i] = x;
    h->i_set[i] = 1;
    return fmi2OK;
}

static fmi2Status set_boolean(Hil *h, fmi2ValueReference i, fmi2Boolean x)
{
    if (!may_set(h, "Boolean", i, N_BOOL, BOOL_KIND, BOOL_NAMES)) return fmi2Error;
    h->bv[i] = x ? fmi2True : fmi2False;
    h->b_set[i] = 1;
    return fmi2OK;
}

static fmi2Status set_string(Hil *h, fmi2ValueReference i, fmi2String x)
{
    if (!may_set(h, "String", i, N_STRING, STRING_KIND, STRING_NAMES)) return fmi2Error;
    char *copy = fmu_strdup(x);
    if (!copy) return fmi2Error;
    free(h->sv[i]);
    h->sv[i] = copy;
    return fmi2OK;
}

#define HIL_SETTER(FN, T, SET_ONE)                                                             \
    FMI2_Export fmi2Status FN(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,     \
                              const T value[])                                                 \
    {                                                                                          \
        for (size_t k = 0; k < nvr; k++)                                                       \
            if (SET_ONE((Hil *)c, vr[k], value[k]) != fmi2OK) return fmi2Error;               \
        return fmi2OK;                                                                         \
    }
HIL_SETTER(fmi2SetReal, fmi2Real, set_real)
HIL_SETTER(fmi2SetInteger, fmi2Integer, set_integer)
HIL_SETTER(fmi2SetBoolean, fmi2Boolean, set_boolean)
HIL_SETTER(fmi2SetString, fmi2String, set_string)

FMI2_Export fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v)
{
    if (k != fmi2LastSuccessfulTime) return fmi2Discard;
    *v = ((Hil *)c)->time;
    return fmi2OK;
}

/* A slave's physical state cannot be saved or restored (canGetAndSetFMUstate="false"). */
FMI2_Export fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s)
{
    (void)s;
    LOGE((Hil *)c, "the state of a hardware-in-the-loop slave cannot be saved");
    return fmi2Error;
}

FMI2_Export fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s)
{
    (void)s;
    LOGE((Hil *)c, "the state of a hardware-in-the-loop slave cannot be restored");
    return fmi2Error;
}

FMI2_Export fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s)
{
    (void)c; (void)s;
    return fmi2OK;
}

FMU_UNSUPPORTED_FUNCTIONS
