/* Fuzzer of the DCP codec and slave state machine: random and mutated datagrams for a given
 * time, deterministic for a seed. Every datagram is decoded (a decoded one must re-encode to
 * the same bytes) and fed to slaves driven to different states first, some with a small data
 * sequence window, and to slaves in the authenticated mode: sealed with the key (so that the
 * state machine behind the MAC is reached), unsealed, with a damaged trailer, or replayed. Built with
 * -fsanitize=address,undefined by the tests when the compiler supports it, so that any read
 * or write outside a buffer aborts the run.
 *
 *   dcp_fuzz SEED SECONDS [SEEDS_FILE]    (SEEDS_FILE: one datagram in hex per line)
 * prints one JSON line of counts; exit 0, or 1 with a message on a broken property. */
#define _POSIX_C_SOURCE 200809L
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "dcp.h"
#include "dcp_slave.h"

static uint64_t rng_state;

static uint32_t rnd(void)
{
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 7;
    rng_state ^= rng_state << 17;
    return (uint32_t)(rng_state >> 11);
}

#define MAX_SEEDS 256
static uint8_t seeds[MAX_SEEDS][DCP_MAX_PDU];
static size_t seed_len[MAX_SEEDS];
static int n_seeds;

static void load_seeds(const char *path)
{
    FILE *f = fopen(path, "r");
    if (!f) { fprintf(stderr, "dcp_fuzz: cannot read %s\n", path); exit(2); }
    char line[4 * DCP_MAX_PDU];
    while (n_seeds < MAX_SEEDS && fgets(line, sizeof line, f)) {
        size_t n = 0;
        for (char *p = line; p[0] && p[1] && n < DCP_MAX_PDU;) {
            unsigned v;
            if (sscanf(p, "%2x", &v) != 1) break;
            seeds[n_seeds][n++] = (uint8_t)v;
            p += 2;
            while (*p == ' ') p++;
        }
        if (n) seed_len[n_seeds++] = n;
    }
    fclose(f);
}

static const uint8_t UUID[16] = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16};
static const dcp_var VARS[] = {{1, DCP_CAUSALITY_INPUT, DCP_FLOAT64},
                               {2, DCP_CAUSALITY_INPUT, DCP_INT32},
                               {10, DCP_CAUSALITY_OUTPUT, DCP_FLOAT64},
                               {20, DCP_CAUSALITY_PARAMETER, DCP_FLOAT64}};
static const dcp_endpoint MASTER = {0x7F000001, 40000};

static uint16_t seq;
static const dcp_auth_key KEY = {1, 16, {'f', 'u', 'z', 'z', ' ', 'k', 'e', 'y', ' ', 'o', 'f',
                                         ' ', 't', 'e', 's', 't'}};
/* the master's side of each keyed slave: the session learnt from its hello, our counter */
typedef struct { uint64_t session, counter; } keyed_master;
static keyed_master keyed[8];
static keyed_master *driving; /* the keyed slave make_slave drives, or NULL */

/* Seal a PDU for a keyed slave (a fresh counter): its new length. */
static size_t seal(keyed_master *k, uint8_t *buf, size_t n, size_t cap)
{
    int m = dcp_auth_seal(&KEY, DCP_AUTH_TO_SLAVE, buf, n, cap, k->session, ++k->counter);
    return m > 0 ? (size_t)m : n;
}

/* What a keyed slave answered: learn its session from an RSP_state_ack. */
static void take_answer(keyed_master *k, const uint8_t *buf, int n)
{
    size_t len;
    uint64_t session, counter;
    if (k && n > 0 && dcp_auth_open(&KEY, DCP_AUTH_TO_MASTER, buf, (size_t)n, &len, &session,
                                    &counter) == 0 && buf[0] == DCP_RSP_STATE_ACK)
        k->session = session;
}

static void feed(dcp_slave *s, dcp_pdu *p)
{
    uint8_t buf[DCP_MAX_PDU + DCP_AUTH_TRAILER];
    p->seq = seq++;
    p->node = 3;
    p->state_id = dcp_slave_state(s);
    int n = dcp_encode(p, buf, DCP_MAX_PDU);
    if (n > 0) {
        size_t len = driving ? seal(driving, buf, (size_t)n, sizeof buf) : (size_t)n;
        dcp_slave_handle(s, buf, len, MASTER, 0);
    }
    int got;
    while ((got = dcp_slave_pop(s, buf, sizeof buf, NULL)) > 0) take_answer(driving, buf, got);
}

/* A slave taken `depth` steps along the bench's path (0: ALIVE ... 7: RUNNING); in the
 * authenticated mode if k is not NULL (its master's hello first). */
static dcp_slave *make_slave_keyed(int depth, uint8_t mode, keyed_master *k)
{
    dcp_slave_config cfg;
    memset(&cfg, 0, sizeof cfg);
    memcpy(cfg.uuid, UUID, 16);
    cfg.op_modes = (1 << DCP_OPMODE_SRT) | (1 << DCP_OPMODE_NRT);
    cfg.res_numerator = 1;
    cfg.res_denominator = 1000;
    cfg.watchdog_ns = 50000000;
    cfg.n_vars = sizeof VARS / sizeof VARS[0];
    cfg.vars = VARS;
    cfg.data_window = depth % 3 ? 0 : 1 + (uint32_t)depth; /* small windows too */
    cfg.heartbeat_ns = depth % 2 ? 20000000 : 0;
    if (k) cfg.auth = KEY;
    dcp_slave *s = dcp_slave_new(&cfg);
    dcp_pdu p;
    seq = 0;
    driving = k;
    if (k) {
        memset(k, 0, sizeof *k);
        memset(&p, 0, sizeof p);
        p.type_id = DCP_INF_STATE; /* the hello: the slave's session in its answer */
        feed(s, &p);
    }
#define REQ(...) do { memset(&p, 0, sizeof p); __VA_ARGS__; feed(s, &p); } while (0)
    if (depth >= 1) {
        REQ(p.type_id = DCP_STC_REGISTER; memcpy(p.slave_uuid, UUID, 16); p.op_mode = mode;
            p.major_version = 1);
    }
    if (depth >= 2) {
        REQ(p.type_id = DCP_CFG_SCOPE; p.data_id = 1);
        REQ(p.type_id = DCP_CFG_INPUT; p.data_id = 1; p.pos = 0; p.vr = 1;
            p.source_data_type = DCP_FLOAT64);
        REQ(p.type_id = DCP_CFG_INPUT; p.data_id = 1; p.pos = 1; p.vr = 2;
            p.source_data_type = DCP_INT16);
        REQ(p.type_id = DCP_CFG_SOURCE_NETWORK_INFORMATION; p.data_id = 1; p.port = 40001);
        REQ(p.type_id = DCP_CFG_SCOPE; p.data_id = 2);
        REQ(p.type_id = DCP_CFG_OUTPUT; p.data_id = 2; p.pos = 0; p.vr = 10);
        REQ(p.type_id = DCP_CFG_STEPS; p.data_id = 2; p.steps = 1);
        REQ(p.type_id = DCP_CFG_TARGET_NETWORK_INFORMATION; p.data_id = 2; p.port = 40000;
            p.ip_address = MASTER.ip);
    }
    if (depth >= 3) REQ(p.type_id = DCP_STC_PREPARE);
    if (depth >= 4) REQ(p.type_id = DCP_STC_CONFIGURE);
    if (depth >= 5) REQ(p.type_id = DCP_STC_INITIALIZE);
    if (depth >= 6) { REQ(p.type_id = DCP_STC_SEND_OUTPUTS); REQ(p.type_id = DCP_STC_RUN); }
    if (depth >= 7) REQ(p.type_id = DCP_STC_RUN);
    if (depth >= 6) { /* one input taken, so that later ones meet the sequence window */
        static const uint8_t inputs[10] = {0};
        REQ(p.type_id = DCP_DAT_INPUT_OUTPUT; p.data_id = 1; p.payload = inputs;
            p.payload_len = sizeof inputs);
    }
#undef REQ
    driving = NULL;
    return s;
}

static dcp_slave *make_slave(int depth, uint8_t mode) { return make_slave_keyed(depth, mode, NULL); }

static size_t mutate(uint8_t *buf)
{
    size_t len;
    if (!n_seeds || rnd() % 4 == 0) { /* random bytes, often with a valid type_id */
        len = rnd() % 64;
        if (rnd() % 50 == 0) len = rnd() % (DCP_MAX_PDU + 200);
        for (size_t i = 0; i < len; i++) buf[i] = (uint8_t)rnd();
        static const uint8_t types[] = {0x01, 0x02, 0x03, 0x06, 0x07, 0x20, 0x21, 0x22, 0x23,
                                        0x25, 0x26, 0x27, 0x2B, 0x80, 0x81, 0xB1, 0xE0, 0xF0};
        if (len && rnd() % 2) buf[0] = types[rnd() % sizeof types];
        return len;
    }
    int k = (int)(rnd() % (uint32_t)n_seeds);
    len = seed_len[k];
    memcpy(buf, seeds[k], len);
    int edits = 1 + (int)(rnd() % 4);
    for (int e = 0; e < edits; e++) {
        switch (rnd() % 6) {
        case 0: if (len) buf[rnd() % len] ^= (uint8_t)(1u << (rnd() % 8)); break;
        case 1: if (len) buf[rnd() % len] = (uint8_t)rnd(); break;
        case 2: len = len ? rnd() % len : 0; break;                      /* truncate */
        case 3: { size_t add = rnd() % 24;                               /* extend */
                  for (size_t i = 0; i < add && len < DCP_MAX_PDU + 100; i++) buf[len++] = (uint8_t)rnd();
                  break; }
        case 4: if (len > 3) { buf[1] = (uint8_t)rnd(); buf[2] = (uint8_t)rnd(); } break; /* seq */
        case 5: if (len > 3) buf[3] = (uint8_t)(rnd() % 5); break;        /* receiver */
        }
    }
    return len;
}

int main(int argc, char **argv)
{
    if (argc < 3) { fprintf(stderr, "usage: dcp_fuzz SEED SECONDS [SEEDS_FILE]\n"); return 2; }
    rng_state = strtoull(argv[1], NULL, 10) * 2654435761u + 88172645463325252ull;
    double seconds = atof(argv[2]);
    if (argc > 3) load_seeds(argv[3]);
    static uint8_t buf[DCP_MAX_PDU + 256], again[DCP_MAX_PDU + DCP_AUTH_TRAILER];
    static uint8_t last_sealed[DCP_MAX_PDU + DCP_AUTH_TRAILER];
    size_t last_sealed_len = 0;
    uint64_t iterations = 0, decoded = 0, rejected[8] = {0}, handled = 0, results[12] = {0};
    uint64_t keyed_handled = 0;
    struct timespec t0, t;
    clock_gettime(CLOCK_MONOTONIC, &t0);
    dcp_slave *slaves[8], *keyed_slaves[8];
    for (int i = 0; i < 8; i++) slaves[i] = make_slave(i, i % 2 ? DCP_OPMODE_NRT : DCP_OPMODE_SRT);
    for (int i = 0; i < 8; i++)
        keyed_slaves[i] = make_slave_keyed(i, i % 2 ? DCP_OPMODE_NRT : DCP_OPMODE_SRT, &keyed[i]);
    for (;;) {
        if ((iterations & 1023) == 0) {
            clock_gettime(CLOCK_MONOTONIC, &t);
            if ((double)(t.tv_sec - t0.tv_sec) + 1e-9 * (double)(t.tv_nsec - t0.tv_nsec) > seconds) break;
            int k = (int)(rnd() % 8); /* a fresh slave now and then, so all states are visited */
            dcp_slave_free(slaves[k]);
            slaves[k] = make_slave(k, rnd() % 2 ? DCP_OPMODE_NRT : DCP_OPMODE_SRT);
            dcp_slave_free(keyed_slaves[k]);
            keyed_slaves[k] = make_slave_keyed(k, rnd() % 2 ? DCP_OPMODE_NRT : DCP_OPMODE_SRT,
                                               &keyed[k]);
        }
        iterations++;
        size_t len = mutate(buf);
        dcp_pdu p;
        int rc = dcp_decode(buf, len, &p);
        if (rc == DCP_OK) {
            decoded++;
            int n = dcp_encode(&p, again, sizeof again);
            if (n != (int)len || memcmp(again, buf, len) != 0) {
                fprintf(stderr, "dcp_fuzz: re-encoding changed a decoded datagram of type 0x%02x\n", buf[0]);
                return 1;
            }
        } else if (rc < 0 && rc >= -7) {
            rejected[-rc]++;
        } else {
            fprintf(stderr, "dcp_fuzz: decoder returned %d\n", rc);
            return 1;
        }
        dcp_slave *s = slaves[rnd() % 8];
        dcp_endpoint from = rnd() % 16 ? MASTER : (dcp_endpoint){0x7F000001, 40999};
        int r = dcp_slave_handle(s, buf, len, from, (int64_t)iterations * 1000);
        if (r < -8 || r > 3) { fprintf(stderr, "dcp_fuzz: slave returned %d\n", r); return 1; }
        results[r + 8]++;
        handled++;
        dcp_slave_tick(s, (int64_t)iterations * 1000);
        dcp_slave_publish(s, iterations);
        while (dcp_slave_pop(s, again, sizeof again, NULL) > 0) {}

        /* the same datagram to a keyed slave: sealed, as it is, with a damaged trailer, or a
         * replay of an earlier sealed one */
        int kk = (int)(rnd() % 8);
        dcp_slave *ks = keyed_slaves[kk];
        size_t klen = len > DCP_MAX_PDU ? DCP_MAX_PDU : len;
        memcpy(again, buf, klen);
        switch (rnd() % 4) {
        case 0: case 1:
            klen = seal(&keyed[kk], again, klen, sizeof again);
            memcpy(last_sealed, again, klen);
            last_sealed_len = klen;
            break;
        case 2:
            klen = seal(&keyed[kk], again, klen, sizeof again);
            if (klen) again[rnd() % klen] ^= (uint8_t)(1u << (rnd() % 8));
            break;
        default:
            if (last_sealed_len) { memcpy(again, last_sealed, last_sealed_len); klen = last_sealed_len; }
            break;
        }
        r = dcp_slave_handle(ks, again, klen, from, (int64_t)iterations * 1000);
        if (r < -8 || r > 3) { fprintf(stderr, "dcp_fuzz: keyed slave returned %d\n", r); return 1; }
        keyed_handled++;
        dcp_slave_tick(ks, (int64_t)iterations * 1000);
        dcp_slave_publish(ks, iterations);
        int got;
        while ((got = dcp_slave_pop(ks, again, sizeof again, NULL)) > 0) take_answer(&keyed[kk], again, got);
    }
    /* the sequence window, whatever the random datagrams left: to each slave, input data
     * whose sequence ids lie a quarter of the id ring apart, so that at least one of them is
     * far ahead of the newest id a slave took (a short, slow run may meet none by chance) */
    for (int i = 0; i < 8; i++) {
        static const uint8_t inputs[10] = {0};
        for (int q = 0; q < 4; q++) {
            dcp_pdu p;
            memset(&p, 0, sizeof p);
            p.type_id = DCP_DAT_INPUT_OUTPUT;
            p.data_id = 1;
            p.payload = inputs;
            p.payload_len = sizeof inputs;
            seq = (uint16_t)(1000 + 16384 * q);
            feed(slaves[i], &p);
        }
    }
    uint64_t dropped = 0, answered = 0, out_of_window = 0, auth_rejected = 0,
             auth_replayed = 0, keyed_rx_taken = 0;
    for (int i = 0; i < 8; i++) {
        dcp_slave_counters c;
        dcp_slave_get_counters(slaves[i], &c);
        dropped += c.dropped_short + c.dropped_oversize + c.dropped_type + c.dropped_receiver +
                   c.dropped_foreign + c.dropped_not_for_slave;
        answered += c.nacks;
        out_of_window += c.data_out_of_window;
        dcp_slave_free(slaves[i]);
        dcp_slave_get_counters(keyed_slaves[i], &c);
        auth_rejected += c.auth_rejected;
        auth_replayed += c.auth_replayed;
        keyed_rx_taken += c.acks + c.data_accepted;
        dcp_slave_free(keyed_slaves[i]);
    }
    printf("{\"iterations\": %llu, \"decoded\": %llu, \"empty\": %llu, \"unknown_type\": %llu, "
           "\"truncated\": %llu, \"bad_length\": %llu, \"too_big\": %llu, \"handled\": %llu, "
           "\"slave_dropped\": %llu, \"slave_nacks_of_live_slaves\": %llu, \"slave_data\": %llu, "
           "\"out_of_window\": %llu, \"keyed_handled\": %llu, \"auth_rejected\": %llu, "
           "\"auth_replayed\": %llu, \"keyed_taken\": %llu}\n",
           (unsigned long long)iterations, (unsigned long long)decoded,
           (unsigned long long)rejected[1], (unsigned long long)rejected[2],
           (unsigned long long)rejected[3], (unsigned long long)rejected[4],
           (unsigned long long)rejected[5], (unsigned long long)handled,
           (unsigned long long)dropped, (unsigned long long)answered,
           (unsigned long long)results[2 + 8], (unsigned long long)out_of_window,
           (unsigned long long)keyed_handled, (unsigned long long)auth_rejected,
           (unsigned long long)auth_replayed, (unsigned long long)keyed_rx_taken);
    return 0;
}
