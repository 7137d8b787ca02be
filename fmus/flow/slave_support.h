/* Helpers shared by the hand-written environment slaves (flow.c, gauge.c).
 *
 * Include after "fmi2Functions.h", "fmi2_common.h" and the slave's generated "*_config.h",
 * which defines (see fmus/c_slave.py: write_config_header):
 *   N_REAL, N_INT, N_STRING, MODEL_GUID, REAL_NAMES[], REAL_START[], REAL_KIND[],
 *   INT_NAMES[], INT_START[], STRING_NAMES[], STRING_START[] and the value-reference
 *   enums R_*, I_*, S_*; REAL_KIND[] holds the FMU_KIND_* of fmi2_common.h, whose shared
 * get/set loops the slaves use.
 *
 * Here: sv_require() for parameter checks, and a small seeded random generator (SplitMix64 and
 * Box-Muller) whose whole state is one 64-bit word, so that saving an FMU state saves the
 * random stream too.
 */
#ifndef SLAVE_SUPPORT_H
#define SLAVE_SUPPORT_H

#include <stdint.h>

/* ---- random numbers -------------------------------------------------------------------- */

typedef struct {
    uint64_t s;
} Rng;

/* Distinct (seed, stream) pairs give unrelated sequences. */
static void rng_seed(Rng *g, int32_t seed, uint32_t stream) {
    g->s = ((uint64_t)(uint32_t)seed << 32) ^ ((uint64_t)stream * 0xD1B54A32D192ED03ULL) ^
           0x6A09E667F3BCC909ULL;
}

static uint64_t rng_next(Rng *g) {
    uint64_t z = (g->s += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
}

/* Uniform on (0, 1): never exactly 0, so that log() below is finite. */
static double rng_uniform(Rng *g) { return ((double)(rng_next(g) >> 11) + 0.5) * 0x1.0p-53; }

/* Standard normal; two uniforms per draw keeps the state a single word. */
static double rng_normal(Rng *g) {
    double u1 = rng_uniform(g), u2 = rng_uniform(g);
    return sqrt(-2.0 * log(u1)) * cos(6.283185307179586 * u2);
}

/* ---- parameter checks ------------------------------------------------------------------ */

/* Requires: positive and finite (used by the slaves' parameter checks). */
static int sv_require(const FmuLogger *lg, int ok, const char *name, double v, const char *rule) {
    if (!ok)
        fmu_log(lg, fmi2Error, "logStatusError", "%s = %g refused: it must be %s", name, v, rule);
    return ok;
}

#endif
