/* The seeded random generator of every hand-written FMU (plant noise, flow turbulence, gauge
 * reading noise).
 *
 * xoshiro256** (Blackman and Vigna) for the bits, its four state words filled by SplitMix64 from
 * (seed, stream); normal variates by Box-Muller, the second variate of each pair kept for the
 * next draw. The whole generator is a plain struct that lives inside an FMU's state, so that
 * fmi2GetFMUstate/fmi2SetFMUstate save and restore the random stream with it.
 *
 * Equal (seed, stream) give equal sequences on every platform (only integer arithmetic and
 * IEEE doubles); distinct streams of one seed are unrelated, so two noise sources of one FMU
 * may share its `seed` parameter.
 */
#ifndef FMU_RNG_H
#define FMU_RNG_H

#include <math.h>
#include <stdint.h>

typedef struct {
    uint64_t s[4];
    double spare;   /* second normal variate of the last Box-Muller pair */
    int has_spare;
} FmuRng;

static uint64_t fmu_splitmix64(uint64_t *x) {
    uint64_t z = (*x += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
}

static uint64_t fmu_rotl(uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }

static uint64_t fmu_rng_next(FmuRng *g) {
    uint64_t *s = g->s;
    uint64_t r = fmu_rotl(s[1] * 5, 7) * 9, t = s[1] << 17;
    s[2] ^= s[0]; s[3] ^= s[1]; s[1] ^= s[2]; s[0] ^= s[3]; s[2] ^= t; s[3] = fmu_rotl(s[3], 45);
    return r;
}

/* Stream 0 of a seed is the plant's sensor-noise sequence since the plant was written. */
static void fmu_rng_seed(FmuRng *g, int32_t seed, uint32_t stream) {
    uint64_t x = (uint64_t)(uint32_t)seed * 0x2545F4914F6CDD1DULL + 12345u +
                 (uint64_t)stream * 0xD1B54A32D192ED03ULL;
    for (int i = 0; i < 4; i++) g->s[i] = fmu_splitmix64(&x);
    g->spare = 0.0;
    g->has_spare = 0;
}

/* Uniform on (0, 1): never exactly 0, so that log() below is finite. */
static double fmu_rng_uniform(FmuRng *g) {
    return ((double)(fmu_rng_next(g) >> 11) + 0.5) * (1.0 / 9007199254740992.0);
}

/* Standard normal. */
static double fmu_rng_normal(FmuRng *g) {
    if (g->has_spare) {
        g->has_spare = 0;
        return g->spare;
    }
    double u1 = fmu_rng_uniform(g), u2 = fmu_rng_uniform(g);
    double rad = sqrt(-2.0 * log(u1)), ang = 6.283185307179586 * u2;
    g->spare = rad * sin(ang);
    g->has_spare = 1;
    return rad * cos(ang);
}

#endif
