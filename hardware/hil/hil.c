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
    int64_t longest_gap_ns;
    FILE *steps_log;
    char error[600];
} Hil;

#define LOGE(h, ...) fmu_log(&(h)->log, fmi2Error, "logStatusError", __VA_ARGS__)

static int64_t now_ns(void) { return dcp_now_ns(); }

/* ---- values ---------------------------------------------------------------------------- */

static double slave_value(const Hil *h, const HilSlaveVar *v)
{
    if (v->fmi == 'R') return h->r[v->vr];
    if (v->fmi == 'I') return h->iv[v->vr];
    return h->bv[v->vr] ? 1.0 : 0.0;
}

static void set_slave_value(Hil *h, const HilSlaveVar *v, double x)
{
    if (v->fmi == 'R') h->r[v->vr] = x;
    else if (v->fmi == 'I') h->iv[v->vr] = (int)x;
    else h->bv[v->vr] = x != 0.0;
}

/* One value as `type` (a native C value) into its little-endian wire bytes. */
static void to_wire(uint8_t type, double x, uint8_t *wire)
{
    union { uint8_t u8; uint16_t u16; uint32_t u32; uint64_t u64; int8_t i8; int16_t i16;
            int32_t i32; int64_t i64; float f32; double f64; } n;
    switch (type) {
    case DCP_UINT8: n.u8 = (uint8_t)x; break;
    case DCP_UINT16: n.u16 = (uint16_t)x; break;
    case DCP_UINT32: n.u32 = (uint32_t)x; break;
    case DCP_UINT64: n.u64 = (uint64_t)x; break;
    case DCP_INT8: n.i8 = (int8_t)x; break;
    case DCP_INT16: n.i16 = (int16_t)x; break;
    case DCP_INT32: n.i32 = (int32_t)x; break;
    case DCP_INT64: n.i64 = (int64_t)x; break;
    case DCP_FLOAT32: n.f32 = (float)x; break;
    default: n.f64 = x; break;
    }
    dcp_value_to_wire(type, &n, wire);
}

static double from_wire(uint8_t type, const uint8_t *wire)
{
    union { uint8_t u8; uint16_t u16; uint32_t u32; uint64_t u64; int8_t i8; int16_t i16;
            int32_t i32; int64_t i64; float f32; double f64; } n;
    dcp_value_from_wire(type, wire, &n);
    switch (type) {
    case DCP_UINT8: return n.u8;
    case DCP_UINT16: return n.u16;
    case DCP_UINT32: return n.u32;
    case DCP_UINT64: return (double)n.u64;
    case DCP_INT8: return n.i8;
    case DCP_INT16: return n.i16;
    case DCP_INT32: return n.i32;
    case DCP_INT64: return (double)n.i64;
    case DCP_FLOAT32: return n.f32;
    default: return n.f64;
    }
}

static uint32_t payload_size(const HilSlaveVar *vars, int n)
{
    uint32_t len = 0;
    for (int k = 0; k < n; k++) len += (uint32_t)dcp_type_size(vars[k].dcp_type);
    return len;
}

/* ---- failures -------------------------------------------------------------------------- */

/* The link is gone for this instance: say why once, in one line naming the link. */
static fmi2Status link_failed(Hil *h, const char *fmt, ...)
{
    char what[400];
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(what, sizeof what, fmt, ap);
    va_end(ap);
    snprintf(h->error, sizeof h->error, "%s: %s", h->where, what);
    h->failed = 1;
    LOGE(h, "%s", h->error);
    return fmi2Error;
}

static const char *nack_hint(int code)
{
    switch (code) {
    case DCP_E_PROTOCOL_ERROR_PDU_NOT_ALLOWED_IN_THIS_STATE:
        return " (is it serving another master, or in its safe hold? reset or restart it)";
    case DCP_E_INVALID_UUID:
        return " (the slave is not the one this FMU was built for: rebuild it from the "
               "slave's .dcpx, cosim build hil --dcpx FILE)";
    case DCP_E_INVALID_VALUE_REFERENCE:
    case DCP_E_INVALID_SOURCE_DATA_TYPE:
        return " (its variables differ from the .dcpx this FMU was built from)";
    case DCP_E_INVALID_OP_MODE:
        return " (the slave does not support this dcp_mode)";
    case DCP_E_PROTOCOL_ERROR_GENERIC:
        return " (a slave in the authenticated mode refuses a master without its key: give "
               "this FMU the slave's key file, dcp_key_file)";
    default:
        return "";
    }
}

/* A failure of the link itself: the slave's port closed (a dead slave answers with ICMP port
 * unreachable, unlike a cut link, which is silent), the authenticated mode not agreed, or a
 * socket error. */
static fmi2Status link_io_failed(Hil *h, int rc, const char *what)
{
    if (rc == DCP_LINK_PORT_CLOSED)
        return link_failed(h, "the slave's port is closed (ICMP port unreachable): the slave "
                           "process is not running");
    if (rc == DCP_LINK_AUTH_MISMATCH)
        return link_failed(h, "the authenticated mode does not match during %s: the slave "
                           "answered without a valid MAC or refused ours (give both sides the "
                           "same key file, dcp_key_file here, or neither)", what);
    return link_failed(h, "socket error during %s", what);
}

/* A failed request: no answer, an error state, a socket error, or a refusal (RSP_nack). */
static fmi2Status request_failed(Hil *h, const char *what, int rc, long timeout_us)
{
    if (rc == DCP_LINK_TIMEOUT)
        return link_failed(h, "no answer to %s within %.3g s", what, timeout_us * 1e-6);
    if (rc == DCP_LINK_IO || rc == DCP_LINK_PORT_CLOSED || rc == DCP_LINK_AUTH_MISMATCH)
        return link_io_failed(h, rc, what);
    if (rc == DCP_LINK_SLAVE_ERROR)
        return link_failed(h, "the slave went to %s during %s",
                           dcp_state_name(dcp_link_slave_state(h->link)), what);
    if (rc < 0) return link_failed(h, "%s could not be sent (code %d)", what, rc);
    return link_failed(h, "refused %s: RSP_nack %s%s", what, dcp_error_name((uint16_t)rc),
                       nack_hint(rc));
}

/* ---- the link -------------------------------------------------------------------------- */

/* The local address that routes to ip (connect(2) on a UDP socket sends nothing). */
static int local_address_towards(uint32_t ip, uint16_t port, char out[16])
{
    int fd = socket(AF_INET, SOCK_DGRAM, 0);
    if (fd < 0) return -1;
    struct sockaddr_in sa;
    memset(&sa, 0, sizeof sa);
    sa.sin_family = AF_INET;
    sa.sin_port = htons(port);
    sa.sin_addr.s_addr = htonl(ip);
    socklen_t n = sizeof sa;
    int ok = connect(fd, (struct sockaddr *)&sa, sizeof sa) == 0 &&
             getsockname(fd, (struct sockaddr *)&sa, &n) == 0;
    close(fd);
    if (!ok) return -1;
    dcp_format_ipv4(ntohl(sa.sin_addr.s_addr), out);
    return 0;
}

static int send_inputs(Hil *h)
{
    uint8_t payload[DCP_MAX_PDU];
    uint32_t off = 0;
    for (int k = 0; k < N_SLAVE_IN; k++) {
        to_wire(SLAVE_IN[k].dcp_type, slave_value(h, &SLAVE_IN[k]), payload + off);
        off += (uint32_t)dcp_type_size(SLAVE_IN[k].dcp_type);
    }
    if (!N_SLAVE_IN) return DCP_LINK_OK;
    return dcp_link_send_data(h->link, IN_DATA_ID, payload, off);
}

/* The newest output payload into the FMU's output variables. */
static void take_outputs(Hil *h)
{
    uint8_t payload[DCP_MAX_PDU];
    int n = dcp_link_data(h->link, OUT_DATA_ID, payload, sizeof payload, NULL, NULL);
    if (n <= 0) return;
    uint32_t off = 0;
    for (int k = 0; k < N_SLAVE_OUT; k++) {
        set_slave_value(h, &SLAVE_OUT[k], from_wire(SLAVE_OUT[k].dcp_type, payload + off));
        off += (uint32_t)dcp_type_size(SLAVE_OUT[k].dcp_type);
    }
}

static void update_health_outputs(Hil *h)
{
    dcp_link_stats st;
    dcp_link_get_stats(h->link, &st);
    h->iv[I_LINK_LOST] = (int)st.data_lost;
    h->iv[I_LINK_DUPLICATE] = (int)st.data_duplicate;
    h->iv[I_LINK_OUT_OF_ORDER] = (int)st.data_out_of_order;
    h->iv[I_LINK_LATE] = (int)h->late;
    h->iv[I_LINK_MISSED] = (int)h->missed;
}

static int open_steps_log(Hil *h)
{
    const char *prefix = h->sv[S_DCP_LOG];
    if (!prefix || !prefix[0]) return 0;
    char path[4096];
    snprintf(path, sizeof path, "%s.steps.csv", prefix);
    h->steps_log = fopen(path, "w");
    if (!h->steps_log) {
        LOGE(h, "dcp_log: cannot write %s", path);
        return -1;
    }
    /* written out every ~10000 steps, not in the loop's hot path */
    setvbuf(h->steps_log, NULL, _IOFBF, 1 << 20);
    fprintf(h->steps_log, "step,t_s,target,position,sent_ns,returned_ns,due_ns,held,rtt_ns\n");
    return 0;
}

static int param_set(const Hil *h, const HilSlaveVar *v)
{
    return v->fmi == 'R' ? h->r_set[v->vr] : v->fmi == 'I' ? h->i_set[v->vr] : h->b_set[v->vr];
}

static const char *slave_var_name(const HilSlaveVar *v)
{
    return v->fmi == 'R' ? REAL_NAMES[v->vr] : v->fmi == 'I' ? INT_NAMES[v->vr] : BOOL_NAMES[v->vr];
}

/* A state change of the slave during which it may do model work; a failure loses the link. */
static fmi2Status transition(Hil *h, uint8_t type, uint8_t state, const char *what)
{
    int rc = dcp_link_transition(h->link, type, 0, 0, state, WORK_TIMEOUT_US);
    return rc ? request_failed(h, what, rc, WORK_TIMEOUT_US) : fmi2OK;
}

/* Register and configure the slave and take its initial outputs (the slave ends CONFIGURED). */
static fmi2Status slave_up(Hil *h)
{
    if (h->failed) return fmi2Error;
    if (h->up) return fmi2OK;
    const char *host = h->sv[S_DCP_HOST];
    int port = h->iv[I_DCP_PORT];
    snprintf(h->where, sizeof h->where, "DCP slave '%s' at %s:%d", HIL_SLAVE_NAME, host, port);
    uint32_t ip;
    if (dcp_parse_ipv4(host, &ip) != 0)
        return link_failed(h, "dcp_host '%s' is not an IPv4 address (a.b.c.d)", host);
    h->mode = h->iv[I_DCP_MODE];
    if (open_steps_log(h) != 0) return fmi2Error;
    char local[16], err[256];
    if (local_address_towards(ip, (uint16_t)port, local) != 0)
        return link_failed(h, "no route to the slave from this machine");
    h->link = dcp_link_new(local, 0, host, (uint16_t)port, 1, err, sizeof err);
    if (!h->link) return link_failed(h, "%s", err);
    const char *key_file = h->sv[S_DCP_KEY_FILE];
    if (key_file && key_file[0] && dcp_link_load_key(h->link, key_file, err, sizeof err) != 0)
        return link_failed(h, "dcp_key_file: %s", err);

    int rc = dcp_link_register(h->link, HIL_UUID, (uint8_t)h->mode, SETUP_TIMEOUT_US);
    if (rc) return request_failed(h, "STC_register", rc, SETUP_TIMEOUT_US * 3);

    uint64_t in_vr[N_SLAVE_IN + 1], out_vr[N_SLAVE_OUT + 1];
    uint8_t in_type[N_SLAVE_IN + 1], out_type[N_SLAVE_OUT + 1];
    for (int k = 0; k < N_SLAVE_IN; k++) {
        in_vr[k] = SLAVE_IN[k].dcp_vr;
        in_type[k] = SLAVE_IN[k].dcp_type;
    }
    for (int k = 0; k < N_SLAVE_OUT; k++) {
        out_vr[k] = SLAVE_OUT[k].dcp_vr;
        out_type[k] = SLAVE_OUT[k].dcp_type;
    }
    dcp_link_io io;
    memset(&io, 0, sizeof io);
    io.in_data_id = IN_DATA_ID;
    io.n_in = N_SLAVE_IN;
    io.in_vr = in_vr;
    io.in_type = in_type;
    io.out_data_id = OUT_DATA_ID;
    io.n_out = N_SLAVE_OUT;
    io.out_vr = out_vr;
    io.out_type = out_type;
    io.res_numerator = HIL_RES_NUM;
    io.res_denominator = HIL_RES_DEN;
    io.steps = h->mode == MODE_SRT ? 1 : 0; /* outputs every tick */
    /* the slave's input port: dcp_data_port when given (inputs still go to dcp_host:dcp_port,
     * e.g. a relay), else the .dcpx's own data port (inputs go there), else the control port */
    if (h->iv[I_DCP_DATA_PORT]) {
        io.slave_data.port = (uint16_t)h->iv[I_DCP_DATA_PORT];
    } else if (HIL_DATA_PORT) {
        io.slave_data.port = HIL_DATA_PORT;
        io.data_to.port = HIL_DATA_PORT;
    } else {
        io.slave_data.port = (uint16_t)port;
    }
    const char *reply = h->sv[S_DCP_REPLY_HOST];
    if (reply && reply[0]) {
        if (dcp_parse_ipv4(reply, &io.reply.ip) != 0)
            return link_failed(h, "dcp_reply_host '%s' is not an IPv4 address (a.b.c.d)", reply);
        io.reply.port = (uint16_t)h->iv[I_DCP_REPLY_PORT];
        if (!io.reply.port) {
            dcp_endpoint me;
            dcp_link_local(h->link, &me);
            io.reply.port = me.port;
        }
    }
    rc = dcp_link_configure(h->link, &io, SETUP_TIMEOUT_US);
    if (rc) return request_failed(h, "the configuration of inputs and outputs (CFG_*)", rc,
                                  SETUP_TIMEOUT_US * 3);
    for (int k = 0; k < N_SLAVE_PARAM; k++) {
        const HilSlaveVar *v = &SLAVE_PARAM[k];
        if (!param_set(h, v)) continue; /* the slave keeps its own start value */
        union { uint8_t u8; uint16_t u16; uint32_t u32; uint64_t u64; int8_t i8; int16_t i16;
                int32_t i32; int64_t i64; float f32; double f64; } native;
        uint8_t wire[8];
        to_wire(v->dcp_type, slave_value(h, v), wire);
        dcp_value_from_wire(v->dcp_type, wire, &native);
        rc = dcp_link_set_parameter(h->link, v->dcp_vr, v->dcp_type, &native, SETUP_TIMEOUT_US);
        if (rc) {
            char what[200];
            snprintf(what, sizeof what, "CFG_parameter %s", slave_var_name(v));
            return request_failed(h, what, rc, SETUP_TIMEOUT_US * 3);
        }
    }
    if (transition(h, DCP_STC_PREPARE, DCP_PREPARED, "STC_prepare") != fmi2OK ||
        transition(h, DCP_STC_CONFIGURE, DCP_CONFIGURED, "STC_configure") != fmi2OK)
        return fmi2Error;
    for (int attempt = 1;; attempt++) {
        if ((rc = send_inputs(h)) != DCP_LINK_OK) return link_io_failed(h, rc, "DAT_input_output");
        if (transition(h, DCP_STC_INITIALIZE, DCP_INITIALIZED, "STC_initialize") != fmi2OK)
            return fmi2Error;
        dcp_link_rx_info info;
        dcp_link_data_info(h->link, OUT_DATA_ID, &info);
        if (transition(h, DCP_STC_SEND_OUTPUTS, DCP_CONFIGURED, "STC_send_outputs") != fmi2OK)
            return fmi2Error;
        rc = dcp_link_wait_data(h->link, OUT_DATA_ID, info.count, SETUP_TIMEOUT_US);
        if (rc == DCP_LINK_OK) break;
        /* the initial outputs were lost: initialize again (CONFIGURED -> INITIALIZING) */
        if (rc != DCP_LINK_TIMEOUT || attempt == INIT_ATTEMPTS)
            return request_failed(h, "the initial outputs (DAT_input_output)", rc,
                                  SETUP_TIMEOUT_US);
    }
    take_outputs(h);
    h->up = 1;
    return fmi2OK;
}

static fmi2Status slave_run(Hil *h)
{
    if (slave_up(h) != fmi2OK) return fmi2Error;
    int rc = send_inputs(h);
    if (rc != DCP_LINK_OK) return link_io_failed(h, rc, "DAT_input_output");
    if (transition(h, DCP_STC_RUN, DCP_SYNCHRONIZED, "STC_run (to SYNCHRONIZED)") != fmi2OK ||
        transition(h, DCP_STC_RUN, DCP_RUNNING, "STC_run (to RUNNING)") != fmi2OK)
        return fmi2Error;
    dcp_link_rx_info info;
    dcp_link_data_info(h->link, OUT_DATA_ID, &info);
    h->run_count = h->seen_count = info.count;
    h->period_ns = (int64_t)((double)HIL_RES_NUM / HIL_RES_DEN * 1e9 + 0.5);
    h->have_target = 0;
    h->last_rx_ns = now_ns();
    h->running = 1;
    return fmi2OK;
}

/* Stop and deregister a slave that is running normally, then take what is still in flight
 * (so that the link's counters hold every datagram that reached this machine). */
static void slave_down(Hil *h)
{
    if (!h->link) return;
    if (h->up && !h->failed) {
        int rc = dcp_link_transition(h->link, DCP_STC_STOP, 0, 0, DCP_STOPPED, WORK_TIMEOUT_US);
        if (rc == DCP_LINK_OK)
            rc = dcp_link_transition(h->link, DCP_STC_DEREGISTER, 0, 0, DCP_ALIVE,
                                     SETUP_TIMEOUT_US);
        if (rc != DCP_LINK_OK)
            fmu_log(&h->log, fmi2Warning, "logStatusWarning", "%s: could not stop and "
                    "deregister the slave (code %d)", h->where, rc);
    }
    int64_t end = now_ns() + 300000000LL;
    while (now_ns() < end && dcp_link_poll(h->link, 20000) > 0) {}
    update_health_outputs(h);
}

static void write_link_summary(Hil *h)
{
    const char *prefix = h->sv[S_DCP_LOG];
    if (!prefix || !prefix[0] || !h->link) return;
    char path[4096];
    snprintf(path, sizeof path, "%s.link.json", prefix);
    FILE *f = fopen(path, "w");
    if (!f) return;
    dcp_link_stats st;
    dcp_link_get_stats(h->link, &st);
    fprintf(f, "{\"slave\": \"%s\", \"where\": \"%s\", \"mode\": \"%s\", \"period_s\": %.17g,\n",
            HIL_SLAVE_NAME, h->where, h->mode == MODE_SRT ? "SRT" : "NRT", h->period_ns * 1e-9);
    fprintf(f, " \"steps\": %llu, \"missed\": %llu, \"late\": %llu, "
               "\"max_consecutive_missed\": %llu, \"longest_gap_s\": %.9g, "
               "\"rtt_samples\": %llu, \"slave_state\": \"%s\",\n",
            (unsigned long long)h->steps, (unsigned long long)h->missed,
            (unsigned long long)h->late, (unsigned long long)h->max_consec_missed,
            h->longest_gap_ns * 1e-9, (unsigned long long)h->rtt_samples,
            dcp_state_name(dcp_link_slave_state(h->link)));
    fprintf(f, " \"error\": ");
    if (h->failed) {
        fputc('"', f);
        for (const char *c = h->error; *c; c++) {
            if (*c == '"' || *c == '\\') fputc('\\', f);
            fputc(*c, f);
        }
        fputc('"', f);
    } else {
        fprintf(f, "null");
    }
    const uint64_t *vals = (const uint64_t *)&st;
    static const char *const names[] = {"rx", "rx_foreign", "rx_invalid", "requests",
        "retransmits", "timeouts", "nacks", "stale_responses", "notifications", "data_sent",
        "data_rx", "data_lost", "data_duplicate", "data_out_of_order", "data_bad", "probes",
        "probes_answered", "probes_lost"};
    fprintf(f, ",\n \"link\": {");
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++)
        fprintf(f, "%s\"%s\": %llu", i ? ", " : "", names[i], (unsigned long long)vals[i]);
    fprintf(f, "}}\n");
    fclose(f);
}

static void link_close(Hil *h)
{
    if (!h->link) return;
    slave_down(h);
    write_link_summary(h);
    if (h->steps_log) fclose(h->steps_log);
    h->steps_log = NULL;
    dcp_link_free(h->link);
    h->link = NULL;
    h->up = h->running = 0;
}

/* ---- stepping -------------------------------------------------------------------------- */

static void log_step(Hil *h, double t, int64_t target, int64_t position, int64_t sent,
                     int64_t returned, int64_t due, int held, int64_t rtt)
{
    if (!h->steps_log) return;
    fprintf(h->steps_log, "%llu,%.9f,%lld,%lld,%lld,%lld,%lld,%d,%lld\n",
            (unsigned long long)h->steps, t, (long long)target, (long long)position,
            (long long)sent, (long long)returned, (long long)due, held, (long long)rtt);
}

/* A new RTT sample since the last call, or -1. */
static int64_t new_rtt(Hil *h)
{
    int64_t rtt;
    uint64_t n = dcp_link_probe_rtt(h->link, &rtt);
    if (n == h->rtt_samples) return -1;
    h->rtt_samples = n;
    h->r[R_LINK_RTT] = rtt * 1e-9;
    return rtt;
}

static fmi2Status slave_error_state(Hil *h)
{
    uint8_t st = dcp_link_slave_state(h->link);
    return link_failed(h, "the slave reported %s%s", dcp_state_name(st),
                       st == DCP_ERRORRESOLVED ? " (safe hold)" : "");
}

static int in_error_state(const Hil *h)
{
    uint8_t st = dcp_link_slave_state(h->link);
    return st == DCP_ERRORHANDLING || st == DCP_ERRORRESOLVED;
}

static fmi2Status step_nrt(Hil *h, double t, long n)
{
    int64_t sent = now_ns();
    int sent_rc = send_inputs(h);
    if (sent_rc != DCP_LINK_OK) return link_io_failed(h, sent_rc, "DAT_input_output");
    long wait_us = (long)(h->r[R_DCP_WATCHDOG] * 1e6);
    int rc = dcp_link_transition(h->link, DCP_STC_DO_STEP, (uint32_t)n, 0, DCP_COMPUTED, wait_us);
    if (rc) return request_failed(h, "STC_do_step", rc, wait_us);
    h->r[R_LINK_RTT] = (now_ns() - sent) * 1e-9;
    h->rtt_samples++;
    dcp_link_rx_info before, after;
    dcp_link_data_info(h->link, OUT_DATA_ID, &before);
    rc = dcp_link_transition(h->link, DCP_STC_SEND_OUTPUTS, 0, 0, DCP_RUNNING, wait_us);
    if (rc) return request_failed(h, "STC_send_outputs", rc, wait_us);
    dcp_link_data_info(h->link, OUT_DATA_ID, &after);
    int held = after.count == before.count; /* the slave's NTF came, its data PDU did not */
    if (held) {
        h->missed++;
        if (++h->consec_missed > h->max_consec_missed) h->max_consec_missed = h->consec_missed;
    } else {
        take_outputs(h);
        h->consec_missed = 0;
    }
    h->r[R_LINK_LATENESS] = 0.0;
    log_step(h, t, (int64_t)after.count, (int64_t)after.position, sent, now_ns(), -1, held,
             (int64_t)(h->r[R_LINK_RTT] * 1e9));
    return fmi2OK;
}

/* Account for every new output PDU the last poll took: gaps, the grid anchor, lateness. */
static void account_new_data(Hil *h)
{
    dcp_link_rx_info info;
    dcp_link_data_info(h->link, OUT_DATA_ID, &info);
    if (info.count == h->seen_count) return;
    h->seen_count = info.count;
    int64_t gap = info.rx_ns - h->last_rx_ns;
    if (gap > h->longest_gap_ns && h->have_target) h->longest_gap_ns = gap;
    h->last_rx_ns = info.rx_ns;
    int64_t candidate = info.rx_ns - (int64_t)info.position * h->period_ns;
    if (!h->have_target || candidate < h->anchor_ns) h->anchor_ns = candidate;
    if (h->have_target && info.position < h->target) h->late++;
}

static fmi2Status step_srt(Hil *h, double t, long n)
{
    int64_t sent = now_ns();
    int sent_rc = send_inputs(h);
    if (sent_rc != DCP_LINK_OK) return link_io_failed(h, sent_rc, "DAT_input_output");
    int64_t probe_sent;
    int64_t watchdog_ns = (int64_t)(h->r[R_DCP_WATCHDOG] * 1e9);
    if (!dcp_link_probe_pending(h->link, &probe_sent) || sent - probe_sent > watchdog_ns)
        dcp_link_probe(h->link);
    dcp_link_rx_info info;
    if (!h->have_target) {
        /* the first step takes the slave's first output of RUNNING as its first tick */
        for (;;) {
            while (dcp_link_poll(h->link, 0) > 0) {} /* what came since STC_run, first */
            dcp_link_data_info(h->link, OUT_DATA_ID, &info);
            if (info.count > h->run_count) break;
            if (in_error_state(h)) return slave_error_state(h);
            int64_t left = h->last_rx_ns + watchdog_ns - now_ns();
            if (left <= 0)
                return link_failed(h, "no outputs from the slave within %.0f ms after STC_run "
                                   "(link watchdog dcp_watchdog)", watchdog_ns * 1e-6);
            int got = dcp_link_poll(h->link, (long)(left / 1000) + 1);
            if (got < 0) return link_io_failed(h, got, "the first outputs");
        }
        h->seen_count = info.count;
        h->last_rx_ns = info.rx_ns;
        h->anchor_ns = info.rx_ns - (int64_t)info.position * h->period_ns;
        h->target = info.position + (uint64_t)n - 1;
        h->have_target = 1;
    } else {
        h->target += (uint64_t)n;
        h->anchor_ns += n * h->period_ns / 1000; /* the leaky minimum (see the top) */
    }
    int64_t timeout_ns = (int64_t)(h->r[R_DCP_STEP_TIMEOUT] * 1e9);
    int held = 0;
    int64_t due;
    for (;;) {
        /* one datagram at a time, so that each output PDU is accounted for */
        int got;
        while ((got = dcp_link_poll(h->link, 0)) > 0) account_new_data(h);
        if (got < 0) return link_io_failed(h, got, "the step's outputs");
        if (in_error_state(h)) return slave_error_state(h);
        dcp_link_data_info(h->link, OUT_DATA_ID, &info);
        due = h->anchor_ns + (int64_t)h->target * h->period_ns;
        if (info.position >= h->target) break;
        int64_t now = now_ns();
        if (now - h->last_rx_ns > watchdog_ns)
            return link_failed(h, "no data from the slave for %.0f ms (link watchdog "
                               "dcp_watchdog = %.0f ms)", (now - h->last_rx_ns) * 1e-6,
                               watchdog_ns * 1e-6);
        int64_t until = due + timeout_ns;
        if (now >= until) { held = 1; break; }
        if (h->last_rx_ns + watchdog_ns < until) until = h->last_rx_ns + watchdog_ns + 1000;
        got = dcp_link_poll(h->link, (long)((until - now) / 1000) + 1);
        if (got < 0) return link_io_failed(h, got, "the step's outputs");
        if (got > 0) account_new_data(h);
    }
    int64_t returned = now_ns();
    if (held) {
        h->missed++;
        if (++h->consec_missed > h->max_consec_missed) h->max_consec_missed = h->consec_missed;
        long limit = h->iv[I_DCP_MAX_MISSED];
        if (limit > 0 && h->consec_missed > (uint64_t)limit)
            return link_failed(h, "%llu steps in a row without the slave's outputs (dcp_max_missed "
                               "= %ld)", (unsigned long long)h->consec_missed, limit);
    } else {
        take_outputs(h);
        h->consec_missed = 0;
    }
    h->r[R_LINK_LATENESS] = (returned - due) * 1e-9;
    log_step(h, t, (int64_t)h->target, held ? -1 : (int64_t)info.position, sent, returned, due,
             held, new_rtt(h));
    return fmi2OK;
}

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

static fmi2Status unknown(Hil *h, const char *type, fmi2ValueReference vr)
{
    LOGE(h, "no %s with value reference %u", type, vr);
    return fmi2Error;
}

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

FMI2_Export fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                   fmi2Real value[])
{
    Hil *h = (Hil *)c;
    for (size_t k = 0; k < nvr; k++) {
        if (vr[k] >= N_REAL) return unknown(h, "Real", vr[k]);
        if (REAL_KIND[vr[k]] == 2 && outputs_ready(h) != fmi2OK) return fmi2Error;
        value[k] = h->r[vr[k]];
    }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                      fmi2Integer value[])
{
    Hil *h = (Hil *)c;
    for (size_t k = 0; k < nvr; k++) {
        if (vr[k] >= N_INT) return unknown(h, "Integer", vr[k]);
        if (INT_KIND[vr[k]] == 2 && outputs_ready(h) != fmi2OK) return fmi2Error;
        value[k] = h->iv[vr[k]];
    }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                      fmi2Boolean value[])
{
    Hil *h = (Hil *)c;
    for (size_t k = 0; k < nvr; k++) {
        if (vr[k] >= N_BOOL) return unknown(h, "Boolean", vr[k]);
        if (BOOL_KIND[vr[k]] == 2 && outputs_ready(h) != fmi2OK) return fmi2Error;
        value[k] = h->bv[vr[k]];
    }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                     fmi2String value[])
{
    Hil *h = (Hil *)c;
    for (size_t k = 0; k < nvr; k++) {
        if (vr[k] >= N_STRING) return unknown(h, "String", vr[k]);
        value[k] = h->sv[vr[k]];
    }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                   const fmi2Real value[])
{
    Hil *h = (Hil *)c;
    for (size_t k = 0; k < nvr; k++) {
        fmi2ValueReference i = vr[k];
        if (i >= N_REAL) return unknown(h, "Real", i);
        if (!isfinite(value[k])) {
            LOGE(h, "%s: non-finite value %g refused", REAL_NAMES[i], value[k]);
            return fmi2Error;
        }
        if (!settable(h, REAL_KIND[i], REAL_NAMES[i])) return fmi2Error;
        if ((i == R_DCP_STEP_TIMEOUT && value[k] < 0.0) ||
            (i == R_DCP_WATCHDOG && value[k] <= 0.0)) {
            LOGE(h, "%s = %g refused: it must be %s", REAL_NAMES[i], value[k],
                 i == R_DCP_WATCHDOG ? "> 0 (the link is always watched)" : ">= 0");
            return fmi2Error;
        }
        h->r[i] = value[k];
        h->r_set[i] = 1;
    }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                      const fmi2Integer value[])
{
    Hil *h = (Hil *)c;
    for (size_t k = 0; k < nvr; k++) {
        fmi2ValueReference i = vr[k];
        if (i >= N_INT) return unknown(h, "Integer", i);
        if (!settable(h, INT_KIND[i], INT_NAMES[i])) return fmi2Error;
        /* declared ranges, and an Enumeration's items (dcp_mode: SRT, NRT) */
        if (value[k] < INT_MIN_V[i] || value[k] > INT_MAX_V[i]) {
            LOGE(h, "%s = %d is outside [%d, %d]", INT_NAMES[i], value[k], INT_MIN_V[i],
                 INT_MAX_V[i]);
            return fmi2Error;
        }
        h->iv[i] = value[k];
        h->i_set[i] = 1;
    }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                      const fmi2Boolean value[])
{
    Hil *h = (Hil *)c;
    for (size_t k = 0; k < nvr; k++) {
        fmi2ValueReference i = vr[k];
        if (i >= N_BOOL) return unknown(h, "Boolean", i);
        if (!settable(h, BOOL_KIND[i], BOOL_NAMES[i])) return fmi2Error;
        h->bv[i] = value[k] ? fmi2True : fmi2False;
        h->b_set[i] = 1;
    }
    return fmi2OK;
}

FMI2_Export fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                     const fmi2String value[])
{
    Hil *h = (Hil *)c;
    for (size_t k = 0; k < nvr; k++) {
        fmi2ValueReference i = vr[k];
        if (i >= N_STRING) return unknown(h, "String", i);
        if (!settable(h, STRING_KIND[i], STRING_NAMES[i])) return fmi2Error;
        char *copy = fmu_strdup(value[k]);
        if (!copy) return fmi2Error;
        free(h->sv[i]);
        h->sv[i] = copy;
    }
    return fmi2OK;
}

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
