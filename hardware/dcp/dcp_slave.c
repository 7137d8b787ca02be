/* DCP 1.0 slave state machine: Table 63 (allowed PDUs per state), Table 107 (order of the
 * checks of a request), Tables 110-131 (order of the error codes per PDU), section 3.2.5
 * (transitions). Internal signals (SIG_prepared, SIG_configured, ...) follow synchronously
 * from the host's callbacks, so no PDU ever finds the slave in a transient state. */
#ifndef _POSIX_C_SOURCE
#define _POSIX_C_SOURCE 200809L /* clock_gettime */
#endif
#include "dcp_slave.h"

#include <stdlib.h>
#include <string.h>
#include <time.h>

#define MAX_STREAMS 16       /* data_ids in use at once */
#define MAX_ENTRIES 180      /* values per data PDU: (1472 - 5) / 8 float64 */
#define MAX_TARGETS 4        /* targets per output data_id */
#define OUTBOX 48            /* queued datagrams */

typedef struct {
    uint8_t set;
    uint64_t vr;
    uint8_t wire_type;       /* type on the wire (source_data_type / the output's type) */
    uint8_t var_type;        /* the variable's own type */
    uint32_t offset;         /* byte offset in the payload, fixed at STC_prepare */
} entry;

typedef struct {
    uint8_t used;
    uint16_t data_id;
    uint8_t has_scope, scope;
    uint32_t steps;                       /* CFG_steps; 0 = not set */
    /* inputs of this slave carried by the data_id */
    uint16_t n_in;
    entry in[MAX_ENTRIES];
    uint32_t in_size;
    uint8_t has_source;
    dcp_endpoint source;
    uint8_t have_latest, have_seq;
    uint16_t last_seq;
    uint32_t latest_len;
    uint8_t latest[DCP_MAX_PDU];
    /* outputs of this slave carried by the data_id */
    uint16_t n_out;
    entry out[MAX_ENTRIES];
    uint32_t out_size;
    uint8_t n_targets;
    dcp_endpoint target[MAX_TARGETS];
    uint16_t out_seq;
} stream;

typedef struct {
    dcp_endpoint to;
    uint16_t len;
    uint8_t buf[DCP_MAX_PDU + DCP_AUTH_TRAILER];
} outmsg;

struct dcp_slave {
    dcp_slave_config cfg;
    dcp_var *vars;
    uint8_t state, run_state, op_mode, slave_id;
    uint8_t registered;
    dcp_endpoint master;
    uint16_t last_seq;
    uint16_t error_code;
    uint32_t res_num, res_den;
    uint32_t prev_steps;
    uint8_t wd_armed, hb_armed;
    int64_t last_input_ns, wd_fired_ns, last_heartbeat_ns;
    int64_t unix_time_override;
    stream streams[MAX_STREAMS];
    outmsg out[OUTBOX];
    int out_head, out_count;
    dcp_slave_counters c;
    /* authenticated mode: this session's nonce, our counter, the master's counters taken */
    uint64_t session, tx_counter;
    dcp_auth_replay rx_window;
};

/* ---- small helpers ---- */

static int ep_equal(dcp_endpoint a, dcp_endpoint b) { return a.ip == b.ip && a.port == b.port; }

static uint16_t le16(const uint8_t *p) { return (uint16_t)(p[0] | (p[1] << 8)); }

static const dcp_var *find_var(const dcp_slave *s, uint64_t vr, uint8_t causality)
{
    for (uint32_t i = 0; i < s->cfg.n_vars; i++)
        if (s->vars[i].vr == vr && s->vars[i].causality == causality) return &s->vars[i];
    return NULL;
}

static stream *find_stream(dcp_slave *s, uint16_t data_id)
{
    for (int i = 0; i < MAX_STREAMS; i++)
        if (s->streams[i].used && s->streams[i].data_id == data_id) return &s->streams[i];
    return NULL;
}

static stream *get_stream(dcp_slave *s, uint16_t data_id)
{
    stream *st = find_stream(s, data_id);
    if (st) return st;
    for (int i = 0; i < MAX_STREAMS; i++)
        if (!s->streams[i].used) {
            st = &s->streams[i];
            memset(st, 0, sizeof *st);
            st->used = 1;
            st->data_id = data_id;
            return st;
        }
    return NULL;
}

/* Queue a PDU; in the authenticated mode with its trailer unless `plain` (the one-line
 * refusal of a master without the key, which cannot check a trailer). */
static void enqueue_pdu(dcp_slave *s, const dcp_pdu *p, dcp_endpoint to, int plain)
{
    if (s->out_count >= OUTBOX) { s->c.tx_overflow++; return; }
    outmsg *m = &s->out[(s->out_head + s->out_count) % OUTBOX];
    int n = dcp_encode(p, m->buf, DCP_MAX_PDU);
    if (n > 0 && s->cfg.auth.enabled && !plain)
        n = dcp_auth_seal(&s->cfg.auth, DCP_AUTH_TO_MASTER, m->buf, (size_t)n, sizeof m->buf,
                          s->session, ++s->tx_counter);
    if (n <= 0) { s->c.tx_overflow++; return; }
    m->len = (uint16_t)n;
    m->to = to;
    s->out_count++;
}

static void enqueue(dcp_slave *s, const dcp_pdu *p, dcp_endpoint to) { enqueue_pdu(s, p, to, 0); }

/* A new session: PDUs recorded in an earlier one fail the session check. */
static void new_session(dcp_slave *s)
{
    s->session = s->cfg.auth.enabled ? dcp_auth_nonce() : 0;
    memset(&s->rx_window, 0, sizeof s->rx_window);
}

static void send_ack(dcp_slave *s, uint16_t seq)
{
    dcp_pdu p;
    memset(&p, 0, sizeof p);
    p.type_id = DCP_RSP_ACK;
    p.seq = seq;
    p.node = s->slave_id;
    enqueue(s, &p, s->master);
    s->c.acks++;
}

static void send_nack(dcp_slave *s, uint16_t seq, uint8_t sender, uint16_t code, dcp_endpoint to)
{
    dcp_pdu p;
    memset(&p, 0, sizeof p);
    p.type_id = DCP_RSP_NACK;
    p.seq = seq;
    p.node = sender;
    /* the expected id only to the owner: anyone else learns nothing of its session */
    if (s->registered && ep_equal(to, s->master)) p.exp_seq_id = (uint16_t)(s->last_seq + 1);
    p.error_code = code;
    enqueue(s, &p, to);
    s->c.nacks++;
}

static void set_state(dcp_slave *s, uint8_t state)
{
    s->state = state;
    dcp_pdu p;
    memset(&p, 0, sizeof p);
    p.type_id = DCP_NTF_STATE_CHANGED;
    p.node = s->slave_id;
    p.state_id = state;
    if (s->registered) enqueue(s, &p, s->master);
}

static void clear_configuration(dcp_slave *s)
{
    memset(s->streams, 0, sizeof s->streams);
    s->res_num = s->cfg.res_numerator;
    s->res_den = s->cfg.res_denominator;
    s->prev_steps = 0;
    s->wd_armed = 0;
    s->hb_armed = 0;
    s->error_code = DCP_E_NONE;
}

static int in_run(uint8_t st) { return st >= DCP_SYNCHRONIZING && st <= DCP_SENDING_D; }
static int in_initialization(uint8_t st) { return st >= DCP_CONFIGURED && st <= DCP_SENDING_I; }

/* Is a data_id's configuration active in this state (section 3.4.6)? */
static int scope_active(const stream *st, uint8_t state)
{
    if (st->scope == DCP_SCOPE_ALL) return in_initialization(state) || in_run(state);
    if (st->scope == DCP_SCOPE_INITIALIZATION) return in_initialization(state);
    return in_run(state);
}

static void enter_error(dcp_slave *s, uint16_t code)
{
    if (s->state == DCP_ALIVE || s->state == DCP_ERRORHANDLING || s->state == DCP_ERRORRESOLVED)
        return;
    s->error_code = code;
    s->wd_armed = 0;
    s->hb_armed = 0;
    set_state(s, DCP_ERRORHANDLING);
    int rc = s->cfg.ops.error ? s->cfg.ops.error(s->cfg.ops.ctx, code) : 0;
    if (rc == 0) set_state(s, DCP_ERRORRESOLVED);
}

/* A host callback's failure is a fault of the slave: Error superstate (Table 55). */
static int host_ok(dcp_slave *s, int rc)
{
    if (rc != 0) enter_error(s, DCP_E_PROTOCOL_ERROR_GENERIC);
    return rc == 0;
}

static int64_t unix_now(const dcp_slave *s)
{
    return s->unix_time_override >= 0 ? s->unix_time_override : (int64_t)time(NULL);
}

static int64_t unix_now_ns(const dcp_slave *s)
{
    if (s->unix_time_override >= 0) return s->unix_time_override * 1000000000LL;
    struct timespec t;
    clock_gettime(CLOCK_REALTIME, &t);
    return (int64_t)t.tv_sec * 1000000000LL + t.tv_nsec;
}

/* ---- Table 63: which requests a slave may receive in which state ---- */

static int request_allowed(const dcp_slave *s, uint8_t type)
{
    uint8_t st = s->state;
    int nrt = s->op_mode == DCP_OPMODE_NRT;
    switch (type) {
    case DCP_STC_REGISTER: return st == DCP_ALIVE;
    case DCP_STC_DEREGISTER:
        return st == DCP_CONFIGURATION || st == DCP_STOPPED || st == DCP_ERRORRESOLVED;
    case DCP_STC_PREPARE: return st == DCP_CONFIGURATION;
    case DCP_STC_CONFIGURE: return st == DCP_PREPARED;
    case DCP_STC_INITIALIZE: return st == DCP_CONFIGURED;
    /* CONFIGURED -> SYNCHRONIZING, SYNCHRONIZ(ING|ED) -> RUNNING (sections 3.2.5.12/20,
     * 3.3.7.6; the reference library sends the second STC_run in SYNCHRONIZED) */
    case DCP_STC_RUN:
        return st == DCP_CONFIGURED || st == DCP_SYNCHRONIZING || st == DCP_SYNCHRONIZED;
    case DCP_STC_DO_STEP:
        return nrt && (st == DCP_SYNCHRONIZING || st == DCP_SYNCHRONIZED || st == DCP_RUNNING);
    case DCP_STC_SEND_OUTPUTS: return st == DCP_INITIALIZED || (nrt && st == DCP_COMPUTED);
    case DCP_STC_STOP: return st >= DCP_PREPARING && st <= DCP_SENDING_D;
    case DCP_STC_RESET: return st == DCP_STOPPED || st == DCP_ERRORRESOLVED;
    case DCP_INF_STATE: return 1;
    case DCP_INF_ERROR: return st == DCP_ERRORHANDLING || st == DCP_ERRORRESOLVED;
    case DCP_INF_LOG: return st != DCP_ALIVE;
    case DCP_CFG_STEPS: return st == DCP_CONFIGURATION && !nrt;
    default:
        if (type >= 0x20 && type <= 0x7F) return st == DCP_CONFIGURATION;
        return 0;
    }
}

/* Defined by DCP 1.0 but not implemented by this slave (logging, tunable parameters). */
static int request_supported(uint8_t type)
{
    return !(type == DCP_INF_LOG || type == DCP_CFG_LOGGING || type == DCP_CFG_TUNABLE_PARAMETER ||
             type == DCP_CFG_PARAM_NETWORK_INFORMATION);
}

#include "dcp_slave_data.h"
#include "dcp_slave_requests.h"

/* ---- host interface ---- */

dcp_slave *dcp_slave_new(const dcp_slave_config *cfg)
{
    if (!cfg || (cfg->n_vars && !cfg->vars)) return NULL;
    dcp_slave *s = calloc(1, sizeof *s);
    if (!s) return NULL;
    s->cfg = *cfg;
    if (cfg->n_vars) {
        s->vars = malloc(cfg->n_vars * sizeof *s->vars);
        if (!s->vars) { free(s); return NULL; }
        memcpy(s->vars, cfg->vars, cfg->n_vars * sizeof *s->vars);
    }
    s->cfg.vars = s->vars;
    s->state = DCP_ALIVE;
    s->last_seq = 0xFFFF;
    s->wd_fired_ns = -1;
    s->unix_time_override = -1;
    clear_configuration(s);
    new_session(s);
    return s;
}

void dcp_slave_free(dcp_slave *s)
{
    if (!s) return;
    free(s->vars);
    free(s);
}

int dcp_slave_pop(dcp_slave *s, uint8_t *buf, size_t cap, dcp_endpoint *to)
{
    if (!s->out_count) return 0;
    outmsg *m = &s->out[s->out_head];
    if (m->len > cap) return DCP_ERR_SPACE;
    memcpy(buf, m->buf, m->len);
    if (to) *to = m->to;
    s->out_head = (s->out_head + 1) % OUTBOX;
    s->out_count--;
    return m->len;
}

int dcp_slave_tick(dcp_slave *s, int64_t now_ns)
{
    if (!(s->state >= DCP_RUNNING && s->state <= DCP_SENDING_D)) return 0;
    if (s->hb_armed && now_ns - s->last_heartbeat_ns > s->cfg.heartbeat_ns) {
        s->wd_fired_ns = now_ns;
        enter_error(s, DCP_E_PROTOCOL_ERROR_HEARTBEAT_MISSED);
        return 1;
    }
    if (!s->wd_armed) return 0;
    if (now_ns - s->last_input_ns <= s->cfg.watchdog_ns) return 0;
    s->wd_fired_ns = now_ns;
    enter_error(s, DCP_E_PROTOCOL_ERROR_GENERIC);
    return 1;
}

void dcp_slave_fail(dcp_slave *s, uint16_t code) { enter_error(s, code); }
void dcp_slave_set_unix_time(dcp_slave *s, int64_t seconds) { s->unix_time_override = seconds; }
uint8_t dcp_slave_state(const dcp_slave *s) { return s->state; }
uint8_t dcp_slave_op_mode(const dcp_slave *s) { return s->op_mode; }
uint8_t dcp_slave_id(const dcp_slave *s) { return s->slave_id; }
uint16_t dcp_slave_error_code(const dcp_slave *s) { return s->error_code; }
int64_t dcp_slave_watchdog_fired_ns(const dcp_slave *s) { return s->wd_fired_ns; }
void dcp_slave_get_counters(const dcp_slave *s, dcp_slave_counters *out) { *out = s->c; }

uint32_t dcp_slave_data_window(const dcp_slave *s)
{
    if (s->cfg.data_window) return s->cfg.data_window;
    if (s->cfg.watchdog_ns <= 0 || !s->res_num || !s->res_den) return 256;
    double step_ns = 1e9 * s->res_num / s->res_den;
    double steps = (double)s->cfg.watchdog_ns / step_ns;
    if (steps < 1) return 1;
    return steps > 32767 ? 32767 : (uint32_t)(steps + 0.999999);
}

int dcp_slave_master(const dcp_slave *s, dcp_endpoint *master)
{
    if (master) *master = s->master;
    return s->registered;
}

void dcp_slave_resolution(const dcp_slave *s, uint32_t *numerator, uint32_t *denominator)
{
    if (numerator) *numerator = s->res_num;
    if (denominator) *denominator = s->res_den;
}

uint32_t dcp_slave_output_steps(const dcp_slave *s)
{
    uint32_t best = 0;
    for (int i = 0; i < MAX_STREAMS; i++) {
        const stream *st = &s->streams[i];
        if (st->used && st->n_out && st->steps && (!best || st->steps < best)) best = st->steps;
    }
    return best ? best : 1;
}

int dcp_slave_source_endpoints(const dcp_slave *s, dcp_endpoint *out, int max)
{
    int n = 0;
    for (int i = 0; i < MAX_STREAMS && n < max; i++)
        if (s->streams[i].used && s->streams[i].n_in && s->streams[i].has_source)
            out[n++] = s->streams[i].source;
    return n;
}
