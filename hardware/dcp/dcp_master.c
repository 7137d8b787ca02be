/* Master side of one DCP link (UDP/IPv4). Every datagram from the socket goes through
 * dcp_link_poll, which keeps the slave's reported state, the response to the pending request
 * and the newest data payload per data_id; everything else is counted and dropped. */
#include "dcp_master.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "dcp_udp.h"

#define LINK_STREAMS 8
#define MAX_ATTEMPT_SEQS 8

typedef struct {
    uint8_t used, have_seq;
    uint16_t data_id, last_seq;
    uint32_t len;          /* expected payload length; 0 = any */
    uint32_t latest_len;
    uint64_t count, position;
    int64_t rx_ns;
    uint8_t latest[DCP_MAX_PDU];
} rx_stream;

typedef struct {
    uint8_t used;
    uint16_t data_id, seq;
} tx_stream;

struct dcp_link {
    int fd;
    dcp_endpoint slave, local;
    uint8_t slave_id;
    uint16_t next_seq;
    uint8_t state;
    uint64_t state_changes;
    uint16_t last_nack;
    /* the pending request: any of its attempts' sequence ids may be answered */
    int pending;
    int n_attempt_seqs;
    uint16_t attempt_seq[MAX_ATTEMPT_SEQS];
    int have_resp;
    dcp_pdu resp;
    /* the round-trip probe (INF_state) in flight, and the newest answer */
    int probe_pending;
    uint16_t probe_seq;
    int64_t probe_sent_ns, probe_rtt_ns;
    rx_stream rx[LINK_STREAMS];
    tx_stream tx[LINK_STREAMS];
    dcp_link_stats st;
    /* authenticated mode: the slave's session (0: not known yet), our counter, its counters */
    dcp_auth_key auth;
    uint64_t session, tx_counter;
    dcp_auth_replay rx_window;
    int auth_mismatch;
    int port_closed;
    dcp_endpoint data_to;      /* inputs' destination: the slave's data port, or its control one */
};

static int link_send_to(dcp_link *l, const uint8_t *buf, size_t n, dcp_endpoint to);

/* Every datagram to the slave: sealed in the authenticated mode. DCP_LINK_OK, or
 * DCP_LINK_PORT_CLOSED / DCP_LINK_IO. */
static int link_seal(dcp_link *l, uint8_t *buf, int *n, size_t cap)
{
    if (!l->auth.enabled) return DCP_LINK_OK;
    int m = dcp_auth_seal(&l->auth, DCP_AUTH_TO_SLAVE, buf, (size_t)*n, cap, l->session,
                          ++l->tx_counter);
    if (m < 0) return DCP_LINK_BAD_ARG;
    *n = m;
    return DCP_LINK_OK;
}

static int link_send(dcp_link *l, uint8_t *buf, size_t n, size_t cap)
{
    int len = (int)n, rc = link_seal(l, buf, &len, cap);
    return rc == DCP_LINK_OK ? link_send_to(l, buf, (size_t)len, l->slave) : rc;
}

static int link_send_to(dcp_link *l, const uint8_t *buf, size_t n, dcp_endpoint to)
{
    if (dcp_udp_send(l->fd, buf, n, to) == 0) return DCP_LINK_OK;
    if (errno == ECONNREFUSED) { l->port_closed = 1; return DCP_LINK_PORT_CLOSED; }
    return DCP_LINK_IO;
}

dcp_link *dcp_link_new(const char *local_ip, uint16_t local_port, const char *slave_ip,
                       uint16_t slave_port, uint8_t slave_id, char *err, size_t err_len)
{
    dcp_endpoint slave = {0, slave_port};
    if (dcp_parse_ipv4(slave_ip, &slave.ip) != 0 || !slave_port) {
        if (err) snprintf(err, err_len, "slave address '%s:%u' is not IPv4 a.b.c.d:port",
                          slave_ip ? slave_ip : "", slave_port);
        return NULL;
    }
    if (!slave_id) {
        if (err) snprintf(err, err_len, "DCP slave id 0 is the master's; use 1..255");
        return NULL;
    }
    int fd = dcp_udp_open(local_ip, local_port, err, err_len);
    if (fd < 0) return NULL;
    dcp_link *l = calloc(1, sizeof *l);
    if (!l) {
        dcp_udp_close(fd);
        if (err) snprintf(err, err_len, "out of memory");
        return NULL;
    }
    l->fd = fd;
    l->slave = slave;
    l->slave_id = slave_id;
    l->state = DCP_ALIVE;
    l->probe_rtt_ns = -1;
    l->data_to = slave;
    dcp_udp_local(fd, &l->local);
    dcp_udp_report_unreachable(fd); /* a dead slave is not silence: DCP_LINK_PORT_CLOSED */
    return l;
}

int dcp_link_load_key(dcp_link *l, const char *key_file, char *err, size_t err_len)
{
    return dcp_auth_load_key(key_file, &l->auth, err, err_len);
}

void dcp_link_free(dcp_link *l)
{
    if (!l) return;
    dcp_udp_close(l->fd);
    free(l);
}

int dcp_link_local(const dcp_link *l, dcp_endpoint *ep) { *ep = l->local; return 0; }
int dcp_link_fd(const dcp_link *l) { return l->fd; }
uint8_t dcp_link_slave_state(const dcp_link *l) { return l->state; }
uint64_t dcp_link_state_changes(const dcp_link *l) { return l->state_changes; }
uint16_t dcp_link_last_nack(const dcp_link *l) { return l->last_nack; }
void dcp_link_get_stats(const dcp_link *l, dcp_link_stats *out) { *out = l->st; }

static rx_stream *find_rx(dcp_link *l, uint16_t data_id)
{
    for (int i = 0; i < LINK_STREAMS; i++)
        if (l->rx[i].used && l->rx[i].data_id == data_id) return &l->rx[i];
    return NULL;
}

static void take_data(dcp_link *l, const dcp_pdu *p)
{
    rx_stream *r = find_rx(l, p->data_id);
    if (!r || (r->len && p->payload_len != r->len) || p->payload_len > sizeof r->latest) {
        l->st.data_bad++;
        return;
    }
    int16_t ahead = r->have_seq ? (int16_t)(uint16_t)(p->seq - r->last_seq) : 1;
    if (ahead == 0) { l->st.data_duplicate++; return; }
    if (ahead < 0) { l->st.data_out_of_order++; return; }
    l->st.data_lost += (uint64_t)(ahead - 1);
    memcpy(r->latest, p->payload, p->payload_len);
    r->latest_len = p->payload_len;
    r->position = r->have_seq ? r->position + (uint64_t)ahead : p->seq;
    r->have_seq = 1;
    r->last_seq = p->seq;
    r->count++;
    r->rx_ns = dcp_now_ns();
    l->st.data_rx++;
}

static int is_error_state(uint8_t s) { return s == DCP_ERRORHANDLING || s == DCP_ERRORRESOLVED; }

/* Continue with the sequence id the slave expects; a probe sent with an id given up is lost. */
static void resync(dcp_link *l, uint16_t expected)
{
    l->next_seq = expected;
    if (l->probe_pending) {
        l->probe_pending = 0;
        l->st.probes_lost++;
    }
}

static int is_attempt_seq(const dcp_link *l, uint16_t seq)
{
    for (int i = 0; i < l->n_attempt_seqs; i++)
        if (l->attempt_seq[i] == seq) return 1;
    return 0;
}

/* A plain RSP_nack while a request waits in ALIVE: the slave wants a key we lack (or
 * another one); anything else without a valid MAC is dropped. */
static void auth_refused(dcp_link *l, const uint8_t *buf, size_t n)
{
    dcp_pdu p;
    if (l->pending && l->state == DCP_ALIVE && dcp_decode(buf, n, &p) == DCP_OK &&
        p.type_id == DCP_RSP_NACK && is_attempt_seq(l, p.seq))
        l->auth_mismatch = 1;
}

/* Authenticated mode: check and strip the trailer; 0 if the PDU may be taken. */
static int check_auth(dcp_link *l, const uint8_t *buf, long *n)
{
    size_t len;
    uint64_t session, counter;
    if (dcp_auth_open(&l->auth, DCP_AUTH_TO_MASTER, buf, (size_t)*n, &len, &session, &counter) != 0) {
        l->st.rx_auth_rejected++;
        auth_refused(l, buf, (size_t)*n);
        return -1;
    }
    /* the answer to our hello (INF_state before STC_register) gives the slave's session */
    if (l->session == 0 && l->pending && buf[0] == DCP_RSP_STATE_ACK && len >= 3 &&
        is_attempt_seq(l, (uint16_t)(buf[1] | buf[2] << 8))) {
        l->session = session;
        memset(&l->rx_window, 0, sizeof l->rx_window);
    }
    if (session != l->session || !dcp_auth_fresh(&l->rx_window, counter)) {
        l->st.rx_auth_replayed++;
        return -1;
    }
    *n = (long)len;
    return 0;
}

int dcp_link_poll(dcp_link *l, long timeout_us)
{
    uint8_t buf[DCP_MAX_PDU + DCP_AUTH_TRAILER + 1];
    dcp_endpoint from;
    long n = dcp_udp_recv(l->fd, buf, sizeof buf, &from, timeout_us);
    if (n == DCP_UDP_UNREACHABLE) {
        if (from.ip != l->slave.ip || from.port != l->slave.port) return 1;
        l->port_closed = 1;
        return DCP_LINK_PORT_CLOSED;
    }
    if (n < 0) return DCP_LINK_IO;
    if (n == 0) return 0;
    l->st.rx++;
    if (from.ip != l->slave.ip || from.port != l->slave.port) {
        l->st.rx_foreign++;
        return 1;
    }
    if (n > DCP_MAX_PDU + (l->auth.enabled ? DCP_AUTH_TRAILER : 0)) {
        l->st.rx_invalid++;
        return 1;
    }
    if (l->auth.enabled && check_auth(l, buf, &n) != 0) return 1;
    dcp_pdu p;
    if (dcp_decode(buf, (size_t)n, &p) != DCP_OK) {
        l->st.rx_invalid++;
        return 1;
    }
    if (p.type_id == DCP_DAT_INPUT_OUTPUT) {
        take_data(l, &p);
    } else if (p.type_id == DCP_NTF_STATE_CHANGED) {
        if (p.node != l->slave_id) { l->st.rx_invalid++; return 1; }
        l->state = p.state_id;
        l->state_changes++;
        l->st.notifications++;
    } else if (p.type_id >= DCP_RSP_ACK && p.type_id <= DCP_RSP_LOG_ACK) {
        if (p.node != l->slave_id && l->state != DCP_ALIVE) { l->st.rx_invalid++; return 1; }
        if (l->pending && !l->have_resp && is_attempt_seq(l, p.seq)) {
            l->resp = p;
            l->resp.payload = NULL; /* points into this stack frame */
            l->resp.payload_len = 0;
            l->have_resp = 1;
        } else if (l->probe_pending && p.seq == l->probe_seq) {
            l->probe_pending = 0;
            l->probe_rtt_ns = dcp_now_ns() - l->probe_sent_ns;
            l->st.probes_answered++;
            if (p.type_id == DCP_RSP_STATE_ACK && is_error_state(p.state_id) &&
                l->state != p.state_id) {
                l->state = p.state_id;
                l->state_changes++;
            }
            /* a nack (INVALID_SEQUENCE_ID after a lost request) still times the round trip */
            if (p.type_id == DCP_RSP_NACK && p.error_code == DCP_E_INVALID_SEQUENCE_ID)
                resync(l, p.exp_seq_id);
        } else {
            l->st.stale_responses++;
        }
    } else {
        l->st.rx_invalid++; /* a request or DAT_parameter: masters do not take those */
    }
    return 1;
}

static int request_once(dcp_link *l, dcp_pdu *req, long timeout_us, int attempts, dcp_pdu *resp)
{
    if (!req || attempts < 1) return DCP_LINK_BAD_ARG;
    if (attempts > MAX_ATTEMPT_SEQS) attempts = MAX_ATTEMPT_SEQS;
    l->pending = 1;
    l->have_resp = 0;
    l->auth_mismatch = 0;
    l->n_attempt_seqs = 0;
    l->st.requests++;
    int result = DCP_LINK_TIMEOUT;
    for (int a = 0; a < attempts && !l->have_resp; a++) {
        if (a) l->st.retransmits++;
        req->seq = l->next_seq++;
        req->node = l->slave_id;
        l->attempt_seq[l->n_attempt_seqs++] = req->seq;
        uint8_t buf[DCP_MAX_PDU + DCP_AUTH_TRAILER];
        int n = dcp_encode(req, buf, DCP_MAX_PDU);
        if (n < 0) { result = DCP_LINK_BAD_ARG; break; }
        int sent = link_send(l, buf, (size_t)n, sizeof buf);
        if (sent != DCP_LINK_OK) { result = sent; break; }
        int64_t deadline = dcp_now_ns() + (int64_t)timeout_us * 1000;
        while (!l->have_resp && !l->auth_mismatch) {
            int64_t left_us = (deadline - dcp_now_ns()) / 1000;
            if (left_us <= 0) break;
            int rc = dcp_link_poll(l, left_us);
            if (rc < 0) { result = rc; a = attempts; break; }
        }
        if (l->auth_mismatch) { result = DCP_LINK_AUTH_MISMATCH; break; }
    }
    l->pending = 0;
    if (!l->have_resp) {
        if (result == DCP_LINK_TIMEOUT) l->st.timeouts++;
        return result;
    }
    if (resp) *resp = l->resp;
    if (l->resp.type_id == DCP_RSP_NACK) {
        l->st.nacks++;
        l->last_nack = l->resp.error_code;
        /* resynchronise the sequence ids on the slave's expectation */
        if (l->resp.error_code == DCP_E_INVALID_SEQUENCE_ID) resync(l, l->resp.exp_seq_id);
        return l->resp.error_code ? l->resp.error_code : DCP_E_PROTOCOL_ERROR_GENERIC;
    }
    return DCP_LINK_OK;
}

int dcp_link_request(dcp_link *l, dcp_pdu *req, long timeout_us, int attempts, dcp_pdu *resp)
{
    int rc = request_once(l, req, timeout_us, attempts, resp);
    /* the slave refused the sequence id without acting on the request (one of ours, e.g. a
     * probe, was lost on the way): resynchronised on its expectation, it goes once more */
    if (rc == DCP_E_INVALID_SEQUENCE_ID) rc = request_once(l, req, timeout_us, attempts, resp);
    return rc;
}

static int wait_state_after(dcp_link *l, uint8_t state, uint64_t changes_before, long timeout_us)
{
    int64_t deadline = dcp_now_ns() + (int64_t)timeout_us * 1000;
    for (;;) {
        if (l->state_changes > changes_before) {
            if (l->state == state) return DCP_LINK_OK;
            if (is_error_state(l->state)) return DCP_LINK_SLAVE_ERROR;
        }
        int64_t left_us = (deadline - dcp_now_ns()) / 1000;
        if (left_us <= 0) return DCP_LINK_TIMEOUT;
        int rc = dcp_link_poll(l, left_us);
        if (rc < 0) return rc;
    }
}

int dcp_link_wait_state(dcp_link *l, uint8_t state, long timeout_us)
{
    if (l->state == state) return DCP_LINK_OK;
    return wait_state_after(l, state, 0, timeout_us);
}

int dcp_link_register(dcp_link *l, const uint8_t uuid[16], uint8_t op_mode, long timeout_us)
{
    dcp_pdu p;
    memset(&p, 0, sizeof p);
    p.type_id = DCP_STC_REGISTER;
    p.state_id = DCP_ALIVE;
    memcpy(p.slave_uuid, uuid, 16);
    p.op_mode = op_mode;
    p.major_version = 1;
    p.minor_version = 0;
    if (l->auth.enabled) {
        /* the hello: the slave's RSP_state_ack tells this session's nonce */
        dcp_pdu hello;
        memset(&hello, 0, sizeof hello);
        hello.type_id = DCP_INF_STATE;
        l->session = 0;
        int rc = dcp_link_request(l, &hello, timeout_us, 3, NULL);
        if (rc != DCP_LINK_OK) return rc;
    }
    uint64_t before = l->state_changes;
    int rc = dcp_link_request(l, &p, timeout_us, 3, NULL);
    if (rc != DCP_LINK_OK) return rc;
    return wait_state_after(l, DCP_CONFIGURATION, before, timeout_us);
}

int dcp_link_transition(dcp_link *l, uint8_t type, uint32_t steps, int64_t start_time,
                        uint8_t final_state, long timeout_us)
{
    if (type < DCP_STC_DEREGISTER || type > DCP_STC_RESET) return DCP_LINK_BAD_ARG;
    dcp_pdu p;
    memset(&p, 0, sizeof p);
    p.type_id = type;
    p.state_id = l->state;
    p.steps = steps;
    p.time = start_time;
    uint64_t before = l->state_changes;
    int rc = dcp_link_request(l, &p, timeout_us, 1, NULL);
    if (rc != DCP_LINK_OK) return rc;
    return wait_state_after(l, final_state, before, timeout_us);
}

static int cfg(dcp_link *l, dcp_pdu *p, long timeout_us)
{
    return dcp_link_request(l, p, timeout_us, 3, NULL);
}

int dcp_link_configure(dcp_link *l, const dcp_link_io *io, long timeout_us)
{
    if (!io || (io->n_in && (!io->in_vr || !io->in_type)) ||
        (io->n_out && (!io->out_vr || !io->out_type)) ||
        (io->n_in && io->n_out && io->in_data_id == io->out_data_id))
        return DCP_LINK_BAD_ARG;
    dcp_endpoint reply = io->reply;
    if (!reply.ip) reply = l->local;
    if (io->n_out && (!reply.ip || !reply.port)) return DCP_LINK_BAD_ARG;
    l->data_to = l->slave;
    if (io->data_to.port) {
        l->data_to.port = io->data_to.port;
        if (io->data_to.ip) l->data_to.ip = io->data_to.ip;
    }
    dcp_pdu p;
    int rc;
#define SEND(...) do { memset(&p, 0, sizeof p); __VA_ARGS__; if ((rc = cfg(l, &p, timeout_us)) != 0) return rc; } while (0)
    if (io->res_numerator)
        SEND(p.type_id = DCP_CFG_TIME_RES; p.numerator = io->res_numerator;
             p.denominator = io->res_denominator);
    if (io->n_in) {
        SEND(p.type_id = DCP_CFG_SCOPE; p.data_id = io->in_data_id; p.scope = DCP_SCOPE_ALL);
        for (uint32_t k = 0; k < io->n_in; k++)
            SEND(p.type_id = DCP_CFG_INPUT; p.data_id = io->in_data_id; p.pos = (uint16_t)k;
                 p.vr = io->in_vr[k]; p.source_data_type = io->in_type[k]);
        SEND(p.type_id = DCP_CFG_SOURCE_NETWORK_INFORMATION; p.data_id = io->in_data_id;
             p.transport_protocol = DCP_TP_UDP_IPV4; p.port = io->slave_data.port;
             p.ip_address = io->slave_data.ip);
    }
    if (io->n_out) {
        uint32_t len = 0;
        SEND(p.type_id = DCP_CFG_SCOPE; p.data_id = io->out_data_id; p.scope = DCP_SCOPE_ALL);
        for (uint32_t k = 0; k < io->n_out; k++) {
            SEND(p.type_id = DCP_CFG_OUTPUT; p.data_id = io->out_data_id; p.pos = (uint16_t)k;
                 p.vr = io->out_vr[k]);
            len += (uint32_t)dcp_type_size(io->out_type[k]);
        }
        if (io->steps)
            SEND(p.type_id = DCP_CFG_STEPS; p.data_id = io->out_data_id; p.steps = io->steps);
        SEND(p.type_id = DCP_CFG_TARGET_NETWORK_INFORMATION; p.data_id = io->out_data_id;
             p.transport_protocol = DCP_TP_UDP_IPV4; p.port = reply.port; p.ip_address = reply.ip);
        if ((rc = dcp_link_expect_data(l, io->out_data_id, len)) != 0) return rc;
    }
#undef SEND
    return DCP_LINK_OK;
}

int dcp_link_set_parameter(dcp_link *l, uint64_t vr, uint8_t type, const void *value,
                           long timeout_us)
{
    size_t n = dcp_type_size(type);
    if (!n || !value) return DCP_LINK_BAD_ARG;
    uint8_t wire[8];
    dcp_value_to_wire(type, value, wire);
    dcp_pdu p;
    memset(&p, 0, sizeof p);
    p.type_id = DCP_CFG_PARAMETER;
    p.vr = vr;
    p.source_data_type = type;
    p.payload = wire;
    p.payload_len = (uint32_t)n;
    return cfg(l, &p, timeout_us);
}

int dcp_link_expect_data(dcp_link *l, uint16_t data_id, uint32_t len)
{
    rx_stream *r = find_rx(l, data_id);
    for (int i = 0; !r && i < LINK_STREAMS; i++)
        if (!l->rx[i].used) r = &l->rx[i];
    if (!r) return DCP_LINK_BAD_ARG;
    memset(r, 0, sizeof *r);
    r->used = 1;
    r->data_id = data_id;
    r->len = len;
    return DCP_LINK_OK;
}

int dcp_link_send_data(dcp_link *l, uint16_t data_id, const uint8_t *payload, uint32_t len)
{
    tx_stream *t = NULL;
    for (int i = 0; i < LINK_STREAMS && !t; i++)
        if (l->tx[i].used && l->tx[i].data_id == data_id) t = &l->tx[i];
    for (int i = 0; i < LINK_STREAMS && !t; i++)
        if (!l->tx[i].used) {
            t = &l->tx[i];
            t->used = 1;
            t->data_id = data_id;
            t->seq = 0;
        }
    if (!t) return DCP_LINK_BAD_ARG;
    dcp_pdu p;
    memset(&p, 0, sizeof p);
    p.type_id = DCP_DAT_INPUT_OUTPUT;
    p.seq = t->seq;
    p.data_id = data_id;
    p.payload = payload;
    p.payload_len = len;
    uint8_t buf[DCP_MAX_PDU + DCP_AUTH_TRAILER];
    int n = dcp_encode(&p, buf, DCP_MAX_PDU);
    if (n < 0) return DCP_LINK_BAD_ARG;
    int sent = link_seal(l, buf, &n, sizeof buf);
    if (sent == DCP_LINK_OK) sent = link_send_to(l, buf, (size_t)n, l->data_to);
    if (sent != DCP_LINK_OK) return sent;
    t->seq++;
    l->st.data_sent++;
    return DCP_LINK_OK;
}

int dcp_link_data(const dcp_link *l, uint16_t data_id, uint8_t *buf, uint32_t cap,
                  uint64_t *count, int64_t *rx_ns)
{
    const rx_stream *r = NULL;
    for (int i = 0; i < LINK_STREAMS && !r; i++)
        if (l->rx[i].used && l->rx[i].data_id == data_id) r = &l->rx[i];
    if (!r) return DCP_LINK_BAD_ARG;
    if (count) *count = r->count;
    if (rx_ns) *rx_ns = r->rx_ns;
    if (!r->count) return 0;
    uint32_t n = r->latest_len < cap ? r->latest_len : cap;
    if (buf && n) memcpy(buf, r->latest, n);
    return (int)r->latest_len;
}

int dcp_link_wait_data(dcp_link *l, uint16_t data_id, uint64_t after_count, long timeout_us)
{
    rx_stream *r = find_rx(l, data_id);
    if (!r) return DCP_LINK_BAD_ARG;
    int64_t deadline = dcp_now_ns() + (int64_t)timeout_us * 1000;
    while (r->count <= after_count) {
        if (is_error_state(l->state)) return DCP_LINK_SLAVE_ERROR;
        int64_t left_us = (deadline - dcp_now_ns()) / 1000;
        if (left_us <= 0) return DCP_LINK_TIMEOUT;
        int rc = dcp_link_poll(l, left_us);
        if (rc < 0) return rc;
    }
    return DCP_LINK_OK;
}

int dcp_link_data_info(const dcp_link *l, uint16_t data_id, dcp_link_rx_info *out)
{
    const rx_stream *r = NULL;
    for (int i = 0; i < LINK_STREAMS && !r; i++)
        if (l->rx[i].used && l->rx[i].data_id == data_id) r = &l->rx[i];
    if (!r || !out) return DCP_LINK_BAD_ARG;
    out->count = r->count;
    out->position = r->position;
    out->rx_ns = r->rx_ns;
    out->len = r->count ? r->latest_len : 0;
    return DCP_LINK_OK;
}

int dcp_link_probe(dcp_link *l)
{
    if (l->probe_pending) l->st.probes_lost++;
    dcp_pdu p;
    memset(&p, 0, sizeof p);
    p.type_id = DCP_INF_STATE;
    p.seq = l->next_seq++;
    p.node = l->slave_id;
    uint8_t buf[16 + DCP_AUTH_TRAILER];
    int n = dcp_encode(&p, buf, 16);
    if (n < 0) return DCP_LINK_BAD_ARG;
    l->probe_pending = 1;
    l->probe_seq = p.seq;
    l->probe_sent_ns = dcp_now_ns();
    l->st.probes++;
    return link_send(l, buf, (size_t)n, sizeof buf);
}

int dcp_link_probe_pending(const dcp_link *l, int64_t *sent_ns)
{
    if (sent_ns) *sent_ns = l->probe_sent_ns;
    return l->probe_pending;
}

uint64_t dcp_link_probe_rtt(const dcp_link *l, int64_t *rtt_ns)
{
    if (rtt_ns) *rtt_ns = l->probe_rtt_ns;
    return l->st.probes_answered;
}
