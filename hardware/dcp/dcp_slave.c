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

/* ---- data exchange ---- */

int dcp_slave_apply_inputs(dcp_slave *s)
{
    int applied = 0;
    for (int i = 0; i < MAX_STREAMS; i++) {
        stream *st = &s->streams[i];
        if (!st->used || !st->n_in || !st->have_latest || !scope_active(st, s->state)) continue;
        for (uint16_t k = 0; k < st->n_in; k++) {
            const entry *e = &st->in[k];
            uint64_t wire_val = 0, var_val = 0;
            dcp_value_from_wire(e->wire_type, st->latest + e->offset, &wire_val);
            if (dcp_convert(e->wire_type, &wire_val, e->var_type, &var_val) != 0) continue;
            if (s->cfg.ops.set_value) s->cfg.ops.set_value(s->cfg.ops.ctx, e->vr, e->var_type, &var_val);
        }
        applied++;
    }
    return applied;
}

static int send_outputs(dcp_slave *s, int only_due, uint64_t tick)
{
    int queued = 0;
    for (int i = 0; i < MAX_STREAMS; i++) {
        stream *st = &s->streams[i];
        if (!st->used || !st->n_out || !st->n_targets || !scope_active(st, s->state)) continue;
        if (only_due && tick % (st->steps ? st->steps : 1) != 0) continue;
        uint8_t payload[DCP_MAX_PDU];
        for (uint16_t k = 0; k < st->n_out; k++) {
            const entry *e = &st->out[k];
            uint64_t v = 0;
            if (s->cfg.ops.get_value) s->cfg.ops.get_value(s->cfg.ops.ctx, e->vr, e->var_type, &v);
            dcp_value_to_wire(e->var_type, &v, payload + e->offset);
        }
        dcp_pdu p;
        memset(&p, 0, sizeof p);
        p.type_id = DCP_DAT_INPUT_OUTPUT;
        p.seq = st->out_seq++;
        p.data_id = st->data_id;
        p.payload = payload;
        p.payload_len = st->out_size;
        for (uint8_t t = 0; t < st->n_targets; t++) {
            enqueue(s, &p, st->target[t]);
            s->c.data_sent++;
            queued++;
        }
    }
    return queued;
}

int dcp_slave_publish(dcp_slave *s, uint64_t tick)
{
    if (s->op_mode == DCP_OPMODE_NRT || !in_run(s->state)) return 0;
    return send_outputs(s, 1, tick);
}

static int handle_data(dcp_slave *s, const uint8_t *buf, size_t len, dcp_endpoint from,
                       int64_t now_ns)
{
    if (!s->registered || !ep_equal(from, s->master)) {
        s->c.dropped_foreign++;
        return DCP_RX_DROP_FOREIGN;
    }
    if (buf[0] != DCP_DAT_INPUT_OUTPUT) { /* DAT_parameter: no tunable parameters here */
        s->c.data_unknown_id++;
        return DCP_RX_DROP_DATA;
    }
    if (len < 5) { s->c.data_bad_length++; return DCP_RX_DROP_DATA; }
    uint16_t seq = le16(buf + 1), data_id = le16(buf + 3);
    stream *st = find_stream(s, data_id);
    if (!st || !st->n_in || s->state < DCP_PREPARED) {
        s->c.data_unknown_id++;
        return DCP_RX_DROP_DATA;
    }
    int16_t ahead = st->have_seq ? (int16_t)(uint16_t)(seq - st->last_seq) : 1;
    if (ahead == 0) { s->c.data_duplicate++; return DCP_RX_DROP_DATA; }
    if (ahead < 0) { s->c.data_out_of_order++; return DCP_RX_DROP_DATA; }
    /* a jump beyond the window is not the master's stream: dropped, the newest id kept */
    if ((uint32_t)ahead > dcp_slave_data_window(s)) { s->c.data_out_of_window++; return DCP_RX_DROP_DATA; }
    if (len - 5 != st->in_size) { s->c.data_bad_length++; return DCP_RX_DROP_DATA; }
    /* Table 63: considered from CONFIGURED to SENDING_D; later states ignore data (key 4) */
    if (s->state < DCP_CONFIGURED || s->state > DCP_SENDING_D || !scope_active(st, s->state)) {
        s->c.data_ignored++;
        return DCP_RX_DROP_DATA;
    }
    memcpy(st->latest, buf + 5, st->in_size);
    st->latest_len = st->in_size;
    st->have_latest = 1;
    st->have_seq = 1;
    st->last_seq = seq;
    s->c.data_lost += (uint64_t)(ahead - 1);
    s->c.data_accepted++;
    s->last_input_ns = now_ns;
    if (s->cfg.max_consec_missed && (uint32_t)(ahead - 1) > s->cfg.max_consec_missed)
        enter_error(s, DCP_E_PROTOCOL_ERROR_PROPERTY_VIOLATED);
    return DCP_RX_DATA;
}

/* ---- the checks of STC_prepare (Table 112) and the payload layouts ---- */

static uint16_t layout_entries(entry *e, uint16_t n, uint32_t *size)
{
    uint32_t at = 0;
    for (uint16_t k = 0; k < n; k++) {
        if (!e[k].set) return 1;
        e[k].offset = at;
        at += (uint32_t)dcp_type_size(e[k].wire_type);
    }
    *size = at;
    return 0;
}

static uint16_t check_prepare(dcp_slave *s)
{
    int rt = s->op_mode != DCP_OPMODE_NRT;
    for (int i = 0; i < MAX_STREAMS; i++) {
        stream *st = &s->streams[i];
        if (st->used && layout_entries(st->in, st->n_in, &st->in_size))
            return DCP_E_INCOMPLETE_CONFIG_GAP_INPUT_POS;
    }
    for (int i = 0; i < MAX_STREAMS; i++) {
        stream *st = &s->streams[i];
        if (st->used && layout_entries(st->out, st->n_out, &st->out_size))
            return DCP_E_INCOMPLETE_CONFIG_GAP_OUTPUT_POS;
    }
    for (int i = 0; i < MAX_STREAMS; i++)
        if (s->streams[i].used && s->streams[i].n_in && !s->streams[i].has_source)
            return DCP_E_INCOMPLETE_CONFIG_NW_INFO_INPUT;
    for (int i = 0; i < MAX_STREAMS; i++)
        if (s->streams[i].used && s->streams[i].n_out && !s->streams[i].n_targets)
            return DCP_E_INCOMPLETE_CONFIG_NW_INFO_OUTPUT;
    if (rt)
        for (int i = 0; i < MAX_STREAMS; i++)
            if (s->streams[i].used && s->streams[i].n_out && !s->streams[i].steps)
                return DCP_E_INCOMPLETE_CONFIG_STEPS;
    if (!s->res_num || !s->res_den) return DCP_E_INCOMPLETE_CONFIG_TIME_RESOLUTION;
    for (int i = 0; i < MAX_STREAMS; i++)
        if (s->streams[i].used && (s->streams[i].n_in || s->streams[i].n_out) &&
            !s->streams[i].has_scope)
            return DCP_E_INCOMPLETE_CONFIG_SCOPE;
    for (int i = 0; i < MAX_STREAMS; i++)
        if (s->streams[i].used &&
            (5 + s->streams[i].in_size > DCP_MAX_PDU || 5 + s->streams[i].out_size > DCP_MAX_PDU))
            return DCP_E_NOT_SUPPORTED_PDU_SIZE;
    if (s->cfg.ops.check_prepare) return s->cfg.ops.check_prepare(s->cfg.ops.ctx, s);
    return DCP_E_NONE;
}

/* ---- semantics of each request (after the generic checks of Table 107) ---- */

static uint16_t configure_request(dcp_slave *s, const dcp_pdu *p)
{
    switch (p->type_id) {
    case DCP_CFG_TIME_RES:
        if (!p->numerator || !p->denominator) return DCP_E_INVALID_TIME_RESOLUTION;
        if (s->cfg.res_fixed && (uint64_t)p->numerator * s->cfg.res_denominator !=
                                    (uint64_t)s->cfg.res_numerator * p->denominator)
            return DCP_E_INVALID_TIME_RESOLUTION;
        s->res_num = p->numerator;
        s->res_den = p->denominator;
        return 0;
    case DCP_CFG_STEPS: {
        if (!p->steps) return DCP_E_INVALID_STEPS;
        stream *st = get_stream(s, p->data_id);
        if (!st) return DCP_E_NOT_SUPPORTED_PDU_SIZE;
        st->steps = p->steps;
        return 0;
    }
    case DCP_CFG_INPUT: {
        const dcp_var *v = find_var(s, p->vr, DCP_CAUSALITY_INPUT);
        if (!v) return DCP_E_INVALID_VALUE_REFERENCE;
        if (!dcp_type_size(p->source_data_type) ||
            !dcp_conversion_allowed(p->source_data_type, v->type))
            return DCP_E_INVALID_SOURCE_DATA_TYPE;
        stream *st = p->pos < MAX_ENTRIES ? get_stream(s, p->data_id) : NULL;
        if (!st) return DCP_E_NOT_SUPPORTED_PDU_SIZE;
        entry *e = &st->in[p->pos];
        e->set = 1;
        e->vr = p->vr;
        e->wire_type = p->source_data_type;
        e->var_type = v->type;
        if (p->pos >= st->n_in) st->n_in = (uint16_t)(p->pos + 1);
        return 0;
    }
    case DCP_CFG_OUTPUT: {
        const dcp_var *v = find_var(s, p->vr, DCP_CAUSALITY_OUTPUT);
        if (!v || !dcp_type_size(v->type)) return DCP_E_INVALID_VALUE_REFERENCE;
        stream *st = p->pos < MAX_ENTRIES ? get_stream(s, p->data_id) : NULL;
        if (!st) return DCP_E_NOT_SUPPORTED_PDU_SIZE;
        entry *e = &st->out[p->pos];
        e->set = 1;
        e->vr = p->vr;
        e->wire_type = v->type;
        e->var_type = v->type;
        if (p->pos >= st->n_out) st->n_out = (uint16_t)(p->pos + 1);
        return 0;
    }
    case DCP_CFG_CLEAR:
        clear_configuration(s);
        return 0;
    case DCP_CFG_TARGET_NETWORK_INFORMATION:
    case DCP_CFG_SOURCE_NETWORK_INFORMATION: {
        if (p->transport_protocol != DCP_TP_UDP_IPV4) return DCP_E_INVALID_TRANSPORT_PROTOCOL;
        int target = p->type_id == DCP_CFG_TARGET_NETWORK_INFORMATION;
        if (!p->port || (target && !p->ip_address)) return DCP_E_INVALID_NETWORK_INFORMATION;
        stream *st = get_stream(s, p->data_id);
        if (!st) return DCP_E_NOT_SUPPORTED_PDU_SIZE;
        dcp_endpoint ep = {p->ip_address, p->port};
        if (!target) {
            st->source = ep;
            st->has_source = 1;
            return 0;
        }
        for (uint8_t t = 0; t < st->n_targets; t++)
            if (ep_equal(st->target[t], ep)) return 0;
        if (st->n_targets >= MAX_TARGETS) return DCP_E_INVALID_NETWORK_INFORMATION;
        st->target[st->n_targets++] = ep;
        return 0;
    }
    case DCP_CFG_PARAMETER: {
        const dcp_var *v = find_var(s, p->vr, DCP_CAUSALITY_PARAMETER);
        if (!v) return DCP_E_INVALID_VALUE_REFERENCE;
        if (!dcp_type_size(p->source_data_type) || !dcp_type_size(v->type) ||
            !dcp_conversion_allowed(p->source_data_type, v->type))
            return DCP_E_INVALID_SOURCE_DATA_TYPE;
        if (p->payload_len != dcp_type_size(p->source_data_type)) return DCP_E_INVALID_PAYLOAD;
        uint64_t wire_val = 0, var_val = 0;
        dcp_value_from_wire(p->source_data_type, p->payload, &wire_val);
        dcp_convert(p->source_data_type, &wire_val, v->type, &var_val);
        if (s->cfg.ops.set_value &&
            s->cfg.ops.set_value(s->cfg.ops.ctx, v->vr, v->type, &var_val) != 0)
            return DCP_E_INVALID_PAYLOAD;
        return 0;
    }
    case DCP_CFG_SCOPE: {
        if (p->scope > DCP_SCOPE_RUN) return DCP_E_INVALID_SCOPE;
        stream *st = get_stream(s, p->data_id);
        if (!st) return DCP_E_NOT_SUPPORTED_PDU_SIZE;
        st->scope = p->scope;
        st->has_scope = 1;
        return 0;
    }
    default:
        return DCP_E_NOT_SUPPORTED_PDU;
    }
}

static int handle_register(dcp_slave *s, const dcp_pdu *p, dcp_endpoint from)
{
    uint16_t code = 0;
    if (p->state_id != s->state) code = DCP_E_INVALID_STATE_ID;
    else if (memcmp(p->slave_uuid, s->cfg.uuid, 16) != 0) code = DCP_E_INVALID_UUID;
    else if (p->op_mode > DCP_OPMODE_NRT || !((s->cfg.op_modes >> p->op_mode) & 1u))
        code = DCP_E_INVALID_OP_MODE;
    else if (p->major_version != 1) code = DCP_E_INVALID_MAJOR_VERSION;
    else if (p->minor_version != 0) code = DCP_E_INVALID_MINOR_VERSION;
    if (code) {
        send_nack(s, p->seq, p->node, code, from);
        return DCP_RX_NACK;
    }
    s->registered = 1;
    s->master = from;
    s->slave_id = p->node;
    s->last_seq = p->seq;
    s->op_mode = p->op_mode;
    clear_configuration(s);
    send_ack(s, p->seq);
    set_state(s, DCP_CONFIGURATION);
    return DCP_RX_OK;
}

static void handle_transition(dcp_slave *s, const dcp_pdu *p, int64_t now_ns)
{
    const dcp_slave_ops *o = &s->cfg.ops;
    switch (p->type_id) {
    case DCP_STC_DEREGISTER:
        send_ack(s, p->seq);
        set_state(s, DCP_ALIVE);
        clear_configuration(s);
        if (o->reset) o->reset(o->ctx, DCP_ALIVE);
        s->registered = 0;
        s->slave_id = 0;
        memset(&s->master, 0, sizeof s->master);
        new_session(s);
        break;
    case DCP_STC_PREPARE:
        send_ack(s, p->seq);
        set_state(s, DCP_PREPARING);
        if (host_ok(s, o->prepare ? o->prepare(o->ctx) : 0)) set_state(s, DCP_PREPARED);
        break;
    case DCP_STC_CONFIGURE:
        send_ack(s, p->seq);
        set_state(s, DCP_CONFIGURING);
        if (host_ok(s, o->configure ? o->configure(o->ctx) : 0)) set_state(s, DCP_CONFIGURED);
        break;
    case DCP_STC_INITIALIZE:
        send_ack(s, p->seq);
        set_state(s, DCP_INITIALIZING);
        dcp_slave_apply_inputs(s);
        if (host_ok(s, o->initialize ? o->initialize(o->ctx) : 0)) set_state(s, DCP_INITIALIZED);
        break;
    case DCP_STC_SEND_OUTPUTS:
        send_ack(s, p->seq);
        if (s->state == DCP_INITIALIZED) {
            set_state(s, DCP_SENDING_I);
            send_outputs(s, 0, 0);
            set_state(s, DCP_CONFIGURED);
        } else {
            set_state(s, DCP_SENDING_D);
            send_outputs(s, 0, 0);
            set_state(s, s->run_state);
        }
        break;
    case DCP_STC_RUN:
        send_ack(s, p->seq);
        if (s->state == DCP_CONFIGURED) {
            set_state(s, DCP_SYNCHRONIZING);
            if (!host_ok(s, o->run ? o->run(o->ctx, p->time, DCP_SYNCHRONIZING) : 0)) break;
            /* SIG_synchronized: a served model has no initial transient to wait for */
            set_state(s, DCP_SYNCHRONIZED);
        } else {
            set_state(s, DCP_RUNNING);
            s->wd_armed = s->cfg.watchdog_ns > 0;
            /* the watchdog counts from the run's start: no input is due before it */
            int64_t until_start = p->time > 0 ? p->time * 1000000000LL - unix_now_ns(s) : 0;
            s->last_input_ns = now_ns + (until_start > 0 ? until_start : 0);
            host_ok(s, o->run ? o->run(o->ctx, p->time, DCP_RUNNING) : 0);
        }
        break;
    case DCP_STC_DO_STEP:
        send_ack(s, p->seq);
        s->run_state = s->state;
        s->prev_steps = p->steps;
        set_state(s, DCP_COMPUTING);
        dcp_slave_apply_inputs(s);
        if (host_ok(s, o->do_step ? o->do_step(o->ctx, p->steps) : 0)) set_state(s, DCP_COMPUTED);
        break;
    case DCP_STC_STOP:
        send_ack(s, p->seq);
        s->wd_armed = 0;
        s->hb_armed = 0;
        set_state(s, DCP_STOPPING);
        if (host_ok(s, o->stop ? o->stop(o->ctx) : 0)) set_state(s, DCP_STOPPED);
        break;
    case DCP_STC_RESET:
        send_ack(s, p->seq);
        clear_configuration(s);
        if (o->reset) o->reset(o->ctx, DCP_CONFIGURATION);
        set_state(s, DCP_CONFIGURATION);
        break;
    default:
        break;
    }
}

/* Semantic checks of a state change request (Tables 111-119), before it is acknowledged. */
static uint16_t check_transition(dcp_slave *s, const dcp_pdu *p)
{
    if (p->state_id != s->state) return DCP_E_INVALID_STATE_ID;
    switch (p->type_id) {
    case DCP_STC_PREPARE: return check_prepare(s);
    case DCP_STC_RUN:
        if (s->op_mode != DCP_OPMODE_NRT && p->time != 0 && p->time < unix_now(s))
            return DCP_E_INVALID_START_TIME;
        return 0;
    case DCP_STC_DO_STEP:
        if (!p->steps || (s->cfg.nrt_min_steps && p->steps < s->cfg.nrt_min_steps) ||
            (s->cfg.nrt_max_steps && p->steps > s->cfg.nrt_max_steps))
            return DCP_E_INVALID_STEPS;
        if (!s->cfg.variable_steps && s->prev_steps && p->steps != s->prev_steps)
            return DCP_E_NOT_SUPPORTED_VARIABLE_STEPS;
        return 0;
    default: return 0;
    }
}

/* Authenticated mode, before anything else: a datagram without the key's tag is dropped
 * (a master without the key, in ALIVE, gets one plain RSP_nack so that it can say why), one
 * of an old session or with a counter taken before is a replay. Strips the trailer. */
static int check_auth(dcp_slave *s, const uint8_t *buf, size_t *len, dcp_endpoint from)
{
    size_t n;
    uint64_t session, counter;
    if (dcp_auth_open(&s->cfg.auth, DCP_AUTH_TO_SLAVE, buf, *len, &n, &session, &counter) != 0) {
        s->c.auth_rejected++;
        if (!s->registered && *len >= 4 && buf[3] != 0 &&
            (buf[0] == DCP_STC_REGISTER || buf[0] == DCP_INF_STATE)) {
            dcp_pdu p;
            memset(&p, 0, sizeof p);
            p.type_id = DCP_RSP_NACK;
            p.seq = le16(buf + 1);
            p.node = buf[3];
            p.error_code = DCP_E_PROTOCOL_ERROR_GENERIC;
            enqueue_pdu(s, &p, from, 1);
            s->c.nacks++;
        }
        return DCP_RX_DROP_AUTH;
    }
    /* session 0: the master does not know ours yet; only INF_state (no effect) may ask */
    int hello = session == 0 && n >= 1 && buf[0] == DCP_INF_STATE;
    if (!hello && (session != s->session || !dcp_auth_fresh(&s->rx_window, counter))) {
        s->c.auth_replayed++;
        return DCP_RX_DROP_AUTH;
    }
    *len = n;
    return 0;
}

int dcp_slave_handle(dcp_slave *s, const uint8_t *buf, size_t len, dcp_endpoint from,
                     int64_t now_ns)
{
    s->c.rx++;
    if (!buf || len == 0) { s->c.dropped_short++; return DCP_RX_DROP_SHORT; }
    if (len > DCP_MAX_PDU + (s->cfg.auth.enabled ? DCP_AUTH_TRAILER : 0)) {
        s->c.dropped_oversize++;
        return DCP_RX_DROP_OVERSIZE;
    }
    if (s->cfg.auth.enabled && check_auth(s, buf, &len, from) != 0) return DCP_RX_DROP_AUTH;
    uint8_t type = buf[0];
    if (!dcp_min_length(type)) { s->c.dropped_type++; return DCP_RX_DROP_TYPE; }
    if (type >= 0xB0 && type <= 0xEF) { s->c.dropped_not_for_slave++; return DCP_RX_DROP_NOT_FOR_SLAVE; }
    if (type >= 0xF0) return handle_data(s, buf, len, from, now_ns);

    /* a request: type_id, pdu_seq_id, receiver are its first four bytes */
    if (len < 4) { s->c.dropped_short++; return DCP_RX_DROP_SHORT; }
    uint16_t seq = le16(buf + 1);
    uint8_t receiver = buf[3];
    if (s->registered && !ep_equal(from, s->master)) {
        if (type == DCP_STC_REGISTER) { /* a second master: refused until deregistered */
            s->c.refused_master++;
            /* signed with the id it addressed, not the owner's: nothing of the owner's session */
            send_nack(s, seq, receiver, DCP_E_PROTOCOL_ERROR_PDU_NOT_ALLOWED_IN_THIS_STATE, from);
            return DCP_RX_REFUSED_MASTER;
        }
        s->c.dropped_foreign++;
        return DCP_RX_DROP_FOREIGN;
    }
    /* 1: receiver (drop) */
    if (s->registered ? receiver != s->slave_id : receiver == 0) {
        s->c.dropped_receiver++;
        return DCP_RX_DROP_RECEIVER;
    }
    /* in ALIVE nobody owns the slave yet: answers go to the requester, signed with the id
     * it addressed (as RSP_state_ack does, section 3.3.7.28) */
    uint8_t sender = s->registered ? s->slave_id : receiver;
    /* 2: sequence id (registered only: STC_register defines the first one) */
    if (s->registered) {
        if ((uint16_t)(seq - s->last_seq) != 1) {
            send_nack(s, seq, sender, DCP_E_INVALID_SEQUENCE_ID, from);
            return DCP_RX_NACK;
        }
        s->last_seq = seq;
    }
    /* 3: support */
    if (!request_supported(type)) {
        send_nack(s, seq, sender, DCP_E_NOT_SUPPORTED_PDU, from);
        return DCP_RX_NACK;
    }
    /* 4: length */
    dcp_pdu p;
    int rc = dcp_decode(buf, len, &p);
    if (rc != DCP_OK) {
        send_nack(s, seq, sender, DCP_E_INVALID_LENGTH, from);
        return DCP_RX_NACK;
    }
    /* 5: state */
    if (!request_allowed(s, type)) {
        send_nack(s, seq, sender, DCP_E_PROTOCOL_ERROR_PDU_NOT_ALLOWED_IN_THIS_STATE, from);
        return DCP_RX_NACK;
    }
    /* 6: semantics */
    if (type == DCP_STC_REGISTER) return handle_register(s, &p, from);
    if (type == DCP_INF_STATE && s->registered && s->cfg.heartbeat_ns > 0 &&
        s->state >= DCP_RUNNING && s->state <= DCP_SENDING_D) {
        s->hb_armed = 1; /* the master's heartbeat */
        s->last_heartbeat_ns = now_ns;
    }
    if (type == DCP_INF_STATE || type == DCP_INF_ERROR) {
        dcp_pdu r;
        memset(&r, 0, sizeof r);
        r.type_id = type == DCP_INF_STATE ? DCP_RSP_STATE_ACK : DCP_RSP_ERROR_ACK;
        r.seq = seq;
        r.node = sender;
        r.state_id = s->state;
        r.error_code = s->error_code;
        enqueue(s, &r, from);
        s->c.acks++;
        return DCP_RX_OK;
    }
    uint16_t code = type < 0x20 ? check_transition(s, &p) : configure_request(s, &p);
    if (code) {
        send_nack(s, seq, sender, code, from);
        return DCP_RX_NACK;
    }
    if (type < 0x20) handle_transition(s, &p, now_ns);
    else send_ack(s, seq);
    return DCP_RX_OK;
}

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
