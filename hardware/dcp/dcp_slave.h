/* The DCP 1.0 slave state machine (section 3.2) and its PDU validity checks (section 3.4.7),
 * independent of sockets and of what is served: the host feeds it every received datagram
 * with the sender's address and sends what it queues. Host work (opening data ports,
 * instantiating a model, stepping it, making it safe) happens in the callbacks of
 * dcp_slave_ops, called at the spec's transitions. One dcp_slave per served slave; no globals.
 */
#ifndef DCP_SLAVE_H
#define DCP_SLAVE_H

#include "dcp.h"
#include "dcp_auth.h"

/* An IPv4 UDP endpoint; ip as a number (127.0.0.1 = 0x7F000001), port in host order. */
typedef struct dcp_endpoint {
    uint32_t ip;
    uint16_t port;
} dcp_endpoint;

enum { DCP_CAUSALITY_INPUT = 1, DCP_CAUSALITY_OUTPUT = 2, DCP_CAUSALITY_PARAMETER = 3 };

/* A variable of the slave as its .dcpx lists it; only numeric types are exchanged. */
typedef struct dcp_var {
    uint64_t vr;
    uint8_t causality;
    uint8_t type;
} dcp_var;

struct dcp_slave;

/* Host callbacks; any may be NULL (then the step succeeds and values read as zero).
 * Returning nonzero from prepare/configure/initialize/run/do_step/stop sends the slave to the
 * Error superstate with PROTOCOL_ERROR_GENERIC. */
typedef struct dcp_slave_ops {
    void *ctx;
    /* Before STC_prepare is acknowledged: a nonzero DCP error code refuses it (RSP_nack). */
    uint16_t (*check_prepare)(void *ctx, struct dcp_slave *s);
    int (*prepare)(void *ctx);                  /* PREPARING: open the configured data ports */
    int (*configure)(void *ctx);                /* CONFIGURING: parameters -> start condition */
    int (*initialize)(void *ctx);               /* INITIALIZING: initial state from inputs */
    int (*run)(void *ctx, int64_t start_time, uint8_t state); /* SYNCHRONIZING or RUNNING */
    int (*do_step)(void *ctx, uint32_t steps);  /* NRT COMPUTING: steps x resolution */
    int (*stop)(void *ctx);                     /* STOPPING */
    void (*reset)(void *ctx, uint8_t to_state); /* configuration dropped: CONFIGURATION/ALIVE */
    /* An input or parameter value, `value` a native value of the variable's own type. */
    int (*set_value)(void *ctx, uint64_t vr, uint8_t type, const void *value);
    int (*get_value)(void *ctx, uint64_t vr, uint8_t type, void *value);
    /* ERRORHANDLING: bring the system to its safe condition; 0 -> ERRORRESOLVED. */
    int (*error)(void *ctx, uint16_t code);
} dcp_slave_ops;

typedef struct dcp_slave_config {
    uint8_t uuid[16];
    uint8_t op_modes;          /* bit (1 << DCP_OPMODE_x) for each supported mode */
    uint32_t res_numerator;    /* time resolution of the .dcpx; 0: must come by CFG_time_res */
    uint32_t res_denominator;
    uint8_t res_fixed;         /* CFG_time_res may not change it */
    uint32_t nrt_min_steps;    /* STC_do_step steps range (0 = no limit) */
    uint32_t nrt_max_steps;
    uint8_t variable_steps;    /* canHandleVariableSteps */
    uint32_t max_consec_missed; /* maxConsecMissedPdus of the inputs; 0 = not checked */
    int64_t watchdog_ns;       /* no input data for this long in RUNNING -> Error; 0 = off */
    uint32_t n_vars;
    const dcp_var *vars;       /* copied */
    dcp_slave_ops ops;
    /* Input data PDUs are taken only when their sequence id is at most this far ahead of the
     * newest taken (a forged jump cannot lock the master out); 0: derived from the watchdog,
     * the number of resolution steps in watchdog_ns (a longer gap ends in the safe hold
     * anyway), 256 with the watchdog off. */
    uint32_t data_window;
    dcp_auth_key auth;         /* the authenticated mode (dcp_auth.h); off if !auth.enabled */
    /* Heartbeat (section 3.4.9.2, the .dcpx's Heartbeat/MaximumPeriodicInterval): in Run
     * (RUNNING..SENDING_D), no INF_state from the master for this long -> Error superstate
     * (PROTOCOL_ERROR_HEARTBEAT_MISSED). Armed by the master's first INF_state in Run: a
     * master that sends none is watched by the data watchdog alone. 0 = off. */
    int64_t heartbeat_ns;
} dcp_slave_config;

/* What happened to a datagram (dcp_slave_handle's result); negative: dropped, no answer. */
enum {
    DCP_RX_OK = 0,             /* a request processed and acknowledged */
    DCP_RX_NACK = 1,           /* a request answered with RSP_nack */
    DCP_RX_DATA = 2,           /* input data accepted */
    DCP_RX_REFUSED_MASTER = 3, /* STC_register of a second master: RSP_nack */
    DCP_RX_DROP_SHORT = -1,    /* empty, or too short to hold type, sequence and receiver */
    DCP_RX_DROP_OVERSIZE = -2, /* above DCP_MAX_PDU */
    DCP_RX_DROP_TYPE = -3,     /* type_id not defined by DCP 1.0 */
    DCP_RX_DROP_NOT_FOR_SLAVE = -4, /* a response or notification */
    DCP_RX_DROP_RECEIVER = -5, /* receiver is not this slave */
    DCP_RX_DROP_FOREIGN = -6,  /* not from the registered master */
    DCP_RX_DROP_DATA = -7,     /* a data PDU not taken (see the data counters) */
    DCP_RX_DROP_AUTH = -8      /* authenticated mode: no valid MAC, or a replay */
};

typedef struct dcp_slave_counters {
    uint64_t rx;               /* datagrams handed to the slave */
    uint64_t dropped_short;
    uint64_t dropped_oversize;
    uint64_t dropped_type;
    uint64_t dropped_not_for_slave;
    uint64_t dropped_receiver;
    uint64_t dropped_foreign;
    uint64_t refused_master;
    uint64_t acks;
    uint64_t nacks;
    uint64_t data_accepted;
    uint64_t data_lost;        /* gaps in the data sequence ids */
    uint64_t data_duplicate;
    uint64_t data_out_of_order; /* older than the newest taken: dropped */
    uint64_t data_bad_length;
    uint64_t data_unknown_id;
    uint64_t data_ignored;     /* in a state or scope where inputs are not considered */
    uint64_t data_sent;
    uint64_t tx_overflow;      /* the outgoing queue was full */
    uint64_t data_out_of_window; /* further ahead than data_window: dropped */
    uint64_t auth_rejected;    /* authenticated mode: no trailer, or a tag not of the key */
    uint64_t auth_replayed;    /* authenticated mode: a counter taken before, or an old session */
} dcp_slave_counters;

typedef struct dcp_slave dcp_slave;

dcp_slave *dcp_slave_new(const dcp_slave_config *cfg);
void dcp_slave_free(dcp_slave *s);

/* Feed one received datagram. `now_ns` is a monotonic clock (watchdog); returns DCP_RX_*. */
int dcp_slave_handle(dcp_slave *s, const uint8_t *buf, size_t len, dcp_endpoint from,
                     int64_t now_ns);
/* Next queued datagram: copies it into buf and returns its length, 0 if none are left. */
int dcp_slave_pop(dcp_slave *s, uint8_t *buf, size_t cap, dcp_endpoint *to);
/* Check the link watchdog; 1 if it fired now (the slave went to the Error superstate). */
int dcp_slave_tick(dcp_slave *s, int64_t now_ns);
/* SRT/HRT host ticks in Run: push the newest inputs into the host, and queue the outputs of
 * every data_id due at `tick` (counted in resolution steps). The number of PDUs queued. */
int dcp_slave_apply_inputs(dcp_slave *s);
int dcp_slave_publish(dcp_slave *s, uint64_t tick);
/* A fault found by the host (SIG_error): Error superstate with `code`. */
void dcp_slave_fail(dcp_slave *s, uint16_t code);
/* Unix time in seconds used to check STC_run's start time; negative: the system clock. */
void dcp_slave_set_unix_time(dcp_slave *s, int64_t seconds);

uint8_t dcp_slave_state(const dcp_slave *s);
uint8_t dcp_slave_op_mode(const dcp_slave *s);
uint8_t dcp_slave_id(const dcp_slave *s);
uint16_t dcp_slave_error_code(const dcp_slave *s);
int dcp_slave_master(const dcp_slave *s, dcp_endpoint *master); /* 1 if registered */
void dcp_slave_resolution(const dcp_slave *s, uint32_t *numerator, uint32_t *denominator);
/* Smallest CFG_steps of the output data ids (1 if none). */
uint32_t dcp_slave_output_steps(const dcp_slave *s);
/* The ports given by CFG_source_network_information; returns how many (up to max). */
int dcp_slave_source_endpoints(const dcp_slave *s, dcp_endpoint *out, int max);
int64_t dcp_slave_watchdog_fired_ns(const dcp_slave *s); /* -1 if it has not fired */
/* The data window in use (data_window, or the one derived from the watchdog). */
uint32_t dcp_slave_data_window(const dcp_slave *s);
void dcp_slave_get_counters(const dcp_slave *s, dcp_slave_counters *out);

#endif
