/* Optional authenticated mode of the DCP link, an extension of DCP 1.0 (hardware/README.md):
 * every PDU is followed by a trailer that a peer without the shared key cannot forge, and that
 * a replayed or altered datagram fails.
 *
 *   PDU | session (8 bytes, LE) | counter (8 bytes, LE) | tag (16 bytes)
 *
 * tag = the first 16 bytes of HMAC-SHA-256(key, "DCP1MAC" | direction | PDU | session |
 * counter). `direction` is 'M' for master -> slave and 'S' for slave -> master (a PDU cannot be
 * reflected back to its sender). `session` is the slave's session nonce (random, new whenever
 * the slave returns to ALIVE): the slave sends its own, the master echoes it, so a PDU recorded
 * in an earlier session fails. `counter` rises by one per PDU per sender; a receiver takes only
 * counters above the highest it took in the session (replays are dropped).
 *
 * SHA-256 as FIPS 180-4 defines it, HMAC as RFC 2104 defines it; no confidentiality. */
#ifndef DCP_AUTH_H
#define DCP_AUTH_H

#include <stddef.h>
#include <stdint.h>

#define DCP_AUTH_TAG 16
#define DCP_AUTH_TRAILER (8 + 8 + DCP_AUTH_TAG)
#define DCP_AUTH_KEY_MAX 64

enum { DCP_AUTH_TO_SLAVE = 'M', DCP_AUTH_TO_MASTER = 'S' };

typedef struct dcp_auth_key {
    uint8_t enabled;
    uint8_t len;
    uint8_t key[DCP_AUTH_KEY_MAX];
} dcp_auth_key;

void dcp_sha256(const uint8_t *data, size_t len, uint8_t out[32]);
/* HMAC-SHA-256 of the concatenation of n parts. */
void dcp_hmac_sha256(const uint8_t *key, size_t key_len, const uint8_t *const *parts,
                     const size_t *part_len, int n, uint8_t out[32]);

/* Append the trailer to the PDU of `len` bytes in buf (capacity cap): the new length, or -1. */
int dcp_auth_seal(const dcp_auth_key *k, uint8_t direction, uint8_t *buf, size_t len,
                  size_t cap, uint64_t session, uint64_t counter);
/* Check the trailer of a datagram: 0 and the PDU's length, session and counter, or -1 when it
 * is too short for a trailer or its tag is not the key's (altered, or another key). */
int dcp_auth_open(const dcp_auth_key *k, uint8_t direction, const uint8_t *buf, size_t len,
                  size_t *pdu_len, uint64_t *session, uint64_t *counter);
/* Read a key file: its bytes (1..64; a trailing newline is not part of the key). 0, or -1
 * with a one-line reason in err. */
int dcp_auth_load_key(const char *path, dcp_auth_key *k, char *err, size_t err_len);
/* Replay window of one sender's counters: the highest taken and which of the 64 below it were
 * taken, so that a datagram reordered on the way still counts once (as IPsec's ESP does). */
typedef struct dcp_auth_replay {
    uint64_t highest;
    uint64_t seen;           /* bit i: highest - i was taken */
} dcp_auth_replay;

/* 1 and the counter marked as taken if it is new, 0 if it was taken or is too old. */
int dcp_auth_fresh(dcp_auth_replay *w, uint64_t counter);
/* A random 64-bit session nonce (never 0), from /dev/urandom. */
uint64_t dcp_auth_nonce(void);

#endif
