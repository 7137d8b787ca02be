/* SHA-256 (FIPS 180-4), HMAC (RFC 2104) and the DCP link's PDU trailer (dcp_auth.h). */
#ifndef _POSIX_C_SOURCE
#define _POSIX_C_SOURCE 200809L /* clock_gettime */
#endif
#include "dcp_auth.h"

#include <errno.h>
#include <stdio.h>
#include <string.h>
#include <time.h>

/* ---- SHA-256, FIPS 180-4 section 6.2 ---- */

static const uint32_t K256[64] = {
    0x428a2f98, 0x71374491, 0xb5c0fbcf, 0xe9b5dba5, 0x3956c25b, 0x59f111f1, 0x923f82a4, 0xab1c5ed5,
    0xd807aa98, 0x12835b01, 0x243185be, 0x550c7dc3, 0x72be5d74, 0x80deb1fe, 0x9bdc06a7, 0xc19bf174,
    0xe49b69c1, 0xefbe4786, 0x0fc19dc6, 0x240ca1cc, 0x2de92c6f, 0x4a7484aa, 0x5cb0a9dc, 0x76f988da,
    0x983e5152, 0xa831c66d, 0xb00327c8, 0xbf597fc7, 0xc6e00bf3, 0xd5a79147, 0x06ca6351, 0x14292967,
    0x27b70a85, 0x2e1b2138, 0x4d2c6dfc, 0x53380d13, 0x650a7354, 0x766a0abb, 0x81c2c92e, 0x92722c85,
    0xa2bfe8a1, 0xa81a664b, 0xc24b8b70, 0xc76c51a3, 0xd192e819, 0xd6990624, 0xf40e3585, 0x106aa070,
    0x19a4c116, 0x1e376c08, 0x2748774c, 0x34b0bcb5, 0x391c0cb3, 0x4ed8aa4a, 0x5b9cca4f, 0x682e6ff3,
    0x748f82ee, 0x78a5636f, 0x84c87814, 0x8cc70208, 0x90befffa, 0xa4506ceb, 0xbef9a3f7, 0xc67178f2};

typedef struct {
    uint32_t h[8];
    uint64_t total;          /* bytes hashed so far */
    uint8_t block[64];
    size_t fill;
} sha256_ctx;

static uint32_t rotr(uint32_t x, int n) { return (x >> n) | (x << (32 - n)); }

static void sha256_block(sha256_ctx *c, const uint8_t *p)
{
    uint32_t w[64];
    for (int t = 0; t < 16; t++)
        w[t] = (uint32_t)p[4 * t] << 24 | (uint32_t)p[4 * t + 1] << 16 |
               (uint32_t)p[4 * t + 2] << 8 | p[4 * t + 3];
    for (int t = 16; t < 64; t++) {
        uint32_t s0 = rotr(w[t - 15], 7) ^ rotr(w[t - 15], 18) ^ (w[t - 15] >> 3);
        uint32_t s1 = rotr(w[t - 2], 17) ^ rotr(w[t - 2], 19) ^ (w[t - 2] >> 10);
        w[t] = w[t - 16] + s0 + w[t - 7] + s1;
    }
    uint32_t a = c->h[0], b = c->h[1], cc = c->h[2], d = c->h[3];
    uint32_t e = c->h[4], f = c->h[5], g = c->h[6], h = c->h[7];
    for (int t = 0; t < 64; t++) {
        uint32_t t1 = h + (rotr(e, 6) ^ rotr(e, 11) ^ rotr(e, 25)) + ((e & f) ^ (~e & g)) +
                      K256[t] + w[t];
        uint32_t t2 = (rotr(a, 2) ^ rotr(a, 13) ^ rotr(a, 22)) + ((a & b) ^ (a & cc) ^ (b & cc));
        h = g; g = f; f = e; e = d + t1;
        d = cc; cc = b; b = a; a = t1 + t2;
    }
    c->h[0] += a; c->h[1] += b; c->h[2] += cc; c->h[3] += d;
    c->h[4] += e; c->h[5] += f; c->h[6] += g; c->h[7] += h;
}

static void sha256_init(sha256_ctx *c)
{
    static const uint32_t H0[8] = {0x6a09e667, 0xbb67ae85, 0x3c6ef372, 0xa54ff53a,
                                   0x510e527f, 0x9b05688c, 0x1f83d9ab, 0x5be0cd19};
    memcpy(c->h, H0, sizeof H0);
    c->total = 0;
    c->fill = 0;
}

static void sha256_update(sha256_ctx *c, const uint8_t *p, size_t n)
{
    c->total += n;
    while (n) {
        size_t take = 64 - c->fill < n ? 64 - c->fill : n;
        memcpy(c->block + c->fill, p, take);
        c->fill += take;
        p += take;
        n -= take;
        if (c->fill == 64) {
            sha256_block(c, c->block);
            c->fill = 0;
        }
    }
}

static void sha256_final(sha256_ctx *c, uint8_t out[32])
{
    uint64_t bits = c->total * 8;
    uint8_t pad = 0x80, zero = 0;
    sha256_update(c, &pad, 1);
    while (c->fill != 56) sha256_update(c, &zero, 1);
    uint8_t len[8];
    for (int i = 0; i < 8; i++) len[i] = (uint8_t)(bits >> (56 - 8 * i));
    sha256_update(c, len, 8);
    for (int i = 0; i < 8; i++) {
        out[4 * i] = (uint8_t)(c->h[i] >> 24);
        out[4 * i + 1] = (uint8_t)(c->h[i] >> 16);
        out[4 * i + 2] = (uint8_t)(c->h[i] >> 8);
        out[4 * i + 3] = (uint8_t)c->h[i];
    }
}

void dcp_sha256(const uint8_t *data, size_t len, uint8_t out[32])
{
    sha256_ctx c;
    sha256_init(&c);
    sha256_update(&c, data, len);
    sha256_final(&c, out);
}

/* ---- HMAC, RFC 2104: H((K ^ opad) | H((K ^ ipad) | text)), B = 64 ---- */

void dcp_hmac_sha256(const uint8_t *key, size_t key_len, const uint8_t *const *parts,
                     const size_t *part_len, int n, uint8_t out[32])
{
    uint8_t k0[64] = {0}, pad[64], inner[32];
    if (key_len > 64) dcp_sha256(key, key_len, k0); /* a long key is hashed first */
    else memcpy(k0, key, key_len);
    sha256_ctx c;
    for (int i = 0; i < 64; i++) pad[i] = k0[i] ^ 0x36;
    sha256_init(&c);
    sha256_update(&c, pad, 64);
    for (int i = 0; i < n; i++) sha256_update(&c, parts[i], part_len[i]);
    sha256_final(&c, inner);
    for (int i = 0; i < 64; i++) pad[i] = k0[i] ^ 0x5c;
    sha256_init(&c);
    sha256_update(&c, pad, 64);
    sha256_update(&c, inner, 32);
    sha256_final(&c, out);
}

/* ---- the trailer ---- */

static void put_le64(uint8_t *p, uint64_t v)
{
    for (int i = 0; i < 8; i++) p[i] = (uint8_t)(v >> (8 * i));
}

static uint64_t get_le64(const uint8_t *p)
{
    uint64_t v = 0;
    for (int i = 7; i >= 0; i--) v = v << 8 | p[i];
    return v;
}

static void pdu_tag(const dcp_auth_key *k, uint8_t direction, const uint8_t *pdu, size_t len,
                    const uint8_t *session_counter, uint8_t tag[32])
{
    static const uint8_t label[7] = {'D', 'C', 'P', '1', 'M', 'A', 'C'};
    const uint8_t *parts[4] = {label, &direction, pdu, session_counter};
    const size_t lens[4] = {sizeof label, 1, len, 16};
    dcp_hmac_sha256(k->key, k->len, parts, lens, 4, tag);
}

int dcp_auth_seal(const dcp_auth_key *k, uint8_t direction, uint8_t *buf, size_t len,
                  size_t cap, uint64_t session, uint64_t counter)
{
    if (len + DCP_AUTH_TRAILER > cap) return -1;
    put_le64(buf + len, session);
    put_le64(buf + len + 8, counter);
    uint8_t tag[32];
    pdu_tag(k, direction, buf, len, buf + len, tag);
    memcpy(buf + len + 16, tag, DCP_AUTH_TAG);
    return (int)(len + DCP_AUTH_TRAILER);
}

int dcp_auth_open(const dcp_auth_key *k, uint8_t direction, const uint8_t *buf, size_t len,
                  size_t *pdu_len, uint64_t *session, uint64_t *counter)
{
    if (len < DCP_AUTH_TRAILER + 1) return -1;
    size_t n = len - DCP_AUTH_TRAILER;
    uint8_t tag[32];
    pdu_tag(k, direction, buf, n, buf + n, tag);
    uint8_t diff = 0; /* compared in constant time: no early exit on the first wrong byte */
    for (int i = 0; i < DCP_AUTH_TAG; i++) diff |= (uint8_t)(tag[i] ^ buf[n + 16 + i]);
    if (diff) return -1;
    *pdu_len = n;
    *session = get_le64(buf + n);
    *counter = get_le64(buf + n + 8);
    return 0;
}

int dcp_auth_load_key(const char *path, dcp_auth_key *k, char *err, size_t err_len)
{
    memset(k, 0, sizeof *k);
    FILE *f = fopen(path, "rb");
    if (!f) {
        if (err) snprintf(err, err_len, "cannot read the key file %s: %s", path, strerror(errno));
        return -1;
    }
    uint8_t buf[DCP_AUTH_KEY_MAX + 2];
    size_t n = fread(buf, 1, sizeof buf, f);
    fclose(f);
    while (n && (buf[n - 1] == '\n' || buf[n - 1] == '\r')) n--;
    if (n == 0 || n > DCP_AUTH_KEY_MAX) {
        if (err) snprintf(err, err_len, "key file %s: expected 1..%d bytes of key, found %s",
                          path, DCP_AUTH_KEY_MAX, n ? "more" : "none");
        return -1;
    }
    memcpy(k->key, buf, n);
    k->len = (uint8_t)n;
    k->enabled = 1;
    return 0;
}

int dcp_auth_fresh(dcp_auth_replay *w, uint64_t counter)
{
    if (counter == 0) return 0; /* counters start at 1 */
    if (counter > w->highest) {
        uint64_t shift = counter - w->highest;
        w->seen = shift >= 64 ? 0 : w->seen << shift;
        w->seen |= 1;
        w->highest = counter;
        return 1;
    }
    uint64_t back = w->highest - counter;
    if (back >= 64 || (w->seen >> back) & 1) return 0;
    w->seen |= (uint64_t)1 << back;
    return 1;
}

uint64_t dcp_auth_nonce(void)
{
    uint64_t v = 0;
    FILE *f = fopen("/dev/urandom", "rb");
    if (f) {
        if (fread(&v, sizeof v, 1, f) != 1) v = 0;
        fclose(f);
    }
    if (!v) { /* no /dev/urandom: the clock, still different per session */
        struct timespec t;
        clock_gettime(CLOCK_REALTIME, &t);
        v = (uint64_t)t.tv_sec * 1000000000ULL + (uint64_t)t.tv_nsec;
    }
    return v ? v : 1;
}
