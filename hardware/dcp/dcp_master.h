/* The master side of one DCP link over UDP/IPv4: one dcp_link per slave, no globals, every
 * wait bounded by a timeout. Used by the tests' master (through ctypes) and meant for the
 * HIL FMU, which is the DCP master of its one slave and also its data peer. */
#ifndef DCP_MASTER_H
#define DCP_MASTER_H

#include "dcp.h"
#include "dcp_slave.h"

/* Results below zero; a positive result is the DCP error code of the slave's RSP_nack. */
enum {
    DCP_LINK_OK = 0,
    DCP_LINK_TIMEOUT = -1,      /* no answer in time (after every retransmission) */
    DCP_LINK_IO = -2,           /* socket error */
    DCP_LINK_SLAVE_ERROR = -3,  /* the slave reported ERRORHANDLING / ERRORRESOLVED */
    DCP_LINK_BAD_ARG = -4,
    /* the slave's host answered with ICMP port unreachable: no process listens there */
    DCP_LINK_PORT_CLOSED = -5,
    /* authenticated mode: the slave answered without a valid MAC (no key mode, or another
     * key), or refused ours (it has a key and this link none, or another one) */
    DCP_LINK_AUTH_MISMATCH = -6
};

typedef struct dcp_link_stats {
    uint64_t rx;                /* datagrams received */
    uint64_t rx_foreign;        /* not from the slave: dropped */
    uint64_t rx_invalid;        /* from the slave but not a valid PDU for a master: dropped */
    uint64_t requests;
    uint64_t retransmits;
    uint64_t timeouts;
    uint64_t nacks;
    uint64_t stale_responses;   /* responses to no pending request */
    uint64_t notifications;
    uint64_t data_sent;
    uint64_t data_rx;           /* data PDUs taken */
    uint64_t data_lost;         /* sequence gaps */
    uint64_t data_duplicate;
    uint64_t data_out_of_order; /* older than the newest taken: dropped */
    uint64_t data_bad;          /* unknown data_id or wrong length: dropped */
    uint64_t probes;            /* INF_state round-trip probes sent (dcp_link_probe) */
    uint64_t probes_answered;
    uint64_t probes_lost;       /* replaced by a new probe before an answer came */
    uint64_t rx_auth_rejected;  /* authenticated mode: no valid MAC: dropped */
    uint64_t rx_auth_replayed;  /* authenticated mode: a counter taken before, another session */
} dcp_link_stats;

/* The newest payload of a data_id in detail. `position` is its sequence id unwrapped to 64
 * bits (the first payload taken keeps its sequence id; each later one adds its distance), so
 * that a sender publishing once per tick numbers its ticks. */
typedef struct dcp_link_rx_info {
    uint64_t count;             /* payloads taken so far */
    uint64_t position;
    int64_t rx_ns;              /* when the newest was taken (monotonic ns) */
    uint32_t len;               /* its length; 0 before the first */
} dcp_link_rx_info;

/* How a master wires one slave: inputs it sends, outputs it receives (section 3.4.5.1). */
typedef struct dcp_link_io {
    uint16_t in_data_id;        /* DAT_input_output master -> slave: the slave's inputs */
    uint32_t n_in;
    const uint64_t *in_vr;
    const uint8_t *in_type;
    uint16_t out_data_id;       /* slave -> master: the slave's outputs */
    uint32_t n_out;
    const uint64_t *out_vr;
    const uint8_t *out_type;
    uint32_t res_numerator;     /* CFG_time_res; 0: not sent (the .dcpx's fixed one) */
    uint32_t res_denominator;
    uint32_t steps;             /* CFG_steps of the outputs (SRT/HRT only; 0: not sent) */
    dcp_endpoint slave_data;    /* CFG_source_network_information: where the slave listens */
    dcp_endpoint reply;         /* CFG_target_network_information: where the slave sends its
                                   outputs; ip 0 = this link's own address */
    dcp_endpoint data_to;       /* where this link sends the inputs' DAT_input_output; port 0 =
                                   the slave's control address (or a relay's), ip 0 = its host */
} dcp_link_io;

typedef struct dcp_link dcp_link;

/* A socket on local_ip:local_port (0 = any port) talking to slave_ip:slave_port, which the
 * master addresses as DCP slave id `slave_id` (1..255). NULL with a reason in err. */
dcp_link *dcp_link_new(const char *local_ip, uint16_t local_port, const char *slave_ip,
                       uint16_t slave_port, uint8_t slave_id, char *err, size_t err_len);
void dcp_link_free(dcp_link *l);
/* The authenticated mode (dcp_auth.h) with the key in this file, before dcp_link_register;
 * 0, or -1 with a one-line reason in err. */
int dcp_link_load_key(dcp_link *l, const char *key_file, char *err, size_t err_len);
int dcp_link_local(const dcp_link *l, dcp_endpoint *ep);
int dcp_link_fd(const dcp_link *l);
uint8_t dcp_link_slave_state(const dcp_link *l);
uint64_t dcp_link_state_changes(const dcp_link *l);
uint16_t dcp_link_last_nack(const dcp_link *l);

/* Receive and dispatch at most one datagram: 1 if one came, 0 if none, DCP_LINK_IO. */
int dcp_link_poll(dcp_link *l, long timeout_us);
/* Send a request (pdu_seq_id and receiver are filled in), wait for its response; on silence
 * send it again with the next sequence id (section 10-F), up to `attempts` times. The
 * response goes to *resp if not NULL. DCP_LINK_OK, a nack's error code, or below zero. */
int dcp_link_request(dcp_link *l, dcp_pdu *req, long timeout_us, int attempts, dcp_pdu *resp);
/* Wait for the slave to report `state`; DCP_LINK_SLAVE_ERROR if it reports an error state. */
int dcp_link_wait_state(dcp_link *l, uint8_t state, long timeout_us);

int dcp_link_register(dcp_link *l, const uint8_t uuid[16], uint8_t op_mode, long timeout_us);
/* A state change request of type `type` (state_id = the slave's last reported state), then the
 * wait for `final_state`. `steps` is for STC_do_step, `start_time` for STC_run. */
int dcp_link_transition(dcp_link *l, uint8_t type, uint32_t steps, int64_t start_time,
                        uint8_t final_state, long timeout_us);
/* The CFG_* requests of `io` (in CONFIGURATION), and the data_id of the outputs to receive. */
int dcp_link_configure(dcp_link *l, const dcp_link_io *io, long timeout_us);
/* CFG_parameter with one native value of `type`. */
int dcp_link_set_parameter(dcp_link *l, uint64_t vr, uint8_t type, const void *value,
                           long timeout_us);

/* Receive outputs of this data_id, `len` payload bytes each (0: any length). */
int dcp_link_expect_data(dcp_link *l, uint16_t data_id, uint32_t len);
int dcp_link_send_data(dcp_link *l, uint16_t data_id, const uint8_t *payload, uint32_t len);
/* The newest payload of a data_id: its length (0 if none yet); how many were taken so far
 * and when the newest arrived (monotonic ns) go to *count / *rx_ns if not NULL. */
int dcp_link_data(const dcp_link *l, uint16_t data_id, uint8_t *buf, uint32_t cap,
                  uint64_t *count, int64_t *rx_ns);
int dcp_link_data_info(const dcp_link *l, uint16_t data_id, dcp_link_rx_info *out);
/* Wait until more than `after_count` payloads of data_id were taken. */
int dcp_link_wait_data(dcp_link *l, uint16_t data_id, uint64_t after_count, long timeout_us);
void dcp_link_get_stats(const dcp_link *l, dcp_link_stats *out);

/* Round-trip probe without waiting: sends INF_state (answered by RSP_state_ack in every state,
 * Table 63); dcp_link_poll takes the answer. A probe still unanswered is given up (counted
 * lost). The answer's state is taken when it is an error state (a lost NTF_state_changed
 * cannot hide the slave's Error superstate). DCP_LINK_OK or DCP_LINK_IO. */
int dcp_link_probe(dcp_link *l);
/* 1 while a probe is unanswered (*sent_ns: when it went out), else 0. */
int dcp_link_probe_pending(const dcp_link *l, int64_t *sent_ns);
/* How many probes were answered and the newest round trip (ns; -1 before the first). */
uint64_t dcp_link_probe_rtt(const dcp_link *l, int64_t *rtt_ns);

#endif
