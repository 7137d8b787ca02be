/* Helpers shared by the hand-written environment slaves (flow.c, gauge.c).
 *
 * Include after "fmi2Functions.h", "fmi2_common.h" and the slave's generated "*_config.h",
 * which defines (see fmus/flow/build.py: write_config_header):
 *   N_REAL, N_INT, N_STRING, MODEL_GUID, REAL_NAMES[], REAL_START[], REAL_KIND[],
 *   INT_NAMES[], INT_START[], STRING_NAMES[], STRING_START[] and the value-reference
 *   enums R_*, I_*, S_*.
 * Kinds: KIND_PARAMETER (settable before the end of initialisation), KIND_INPUT (settable any
 * time), KIND_OUTPUT (read-only).
 *
 * Also a small seeded random generator (SplitMix64 and Box-Muller) whose whole state is one
 * 64-bit word, so that saving an FMU state saves the random stream too.
 */
#ifndef SLAVE_SUPPORT_H
#define SLAVE_SUPPORT_H

#include <stdint.h>

enum { KIND_PARAMETER = 0, KIND_INPUT = 1, KIND_OUTPUT = 2 };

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

/* ---- variable access ------------------------------------------------------------------- */

static int sv_parameters_locked(FmuPhase phase) {
    return phase == FMU_STEPPING || phase == FMU_TERMINATED;
}

/* Checks a Real write; returns fmi2OK when r[vr] may become v. */
static fmi2Status sv_check_real(const FmuLogger *lg, FmuPhase phase, fmi2ValueReference vr,
                                double v) {
    if (vr >= N_REAL) {
        fmu_log(lg, fmi2Error, "logStatusError", "no Real with value reference %u", vr);
        return fmi2Error;
    }
    if (!isfinite(v)) {
        fmu_log(lg, fmi2Error, "logStatusError", "%s: non-finite value %g refused",
                REAL_NAMES[vr], v);
        return fmi2Error;
    }
    if (REAL_KIND[vr] == KIND_OUTPUT) {
        fmu_log(lg, fmi2Error, "logStatusError", "%s cannot be set (it is an output)",
                REAL_NAMES[vr]);
        return fmi2Error;
    }
    if (REAL_KIND[vr] == KIND_PARAMETER && sv_parameters_locked(phase)) {
        fmu_log(lg, fmi2Error, "logStatusError",
                "%s is a fixed parameter and cannot be set after initialization",
                REAL_NAMES[vr]);
        return fmi2Error;
    }
    return fmi2OK;
}

static fmi2Status sv_check_int(const FmuLogger *lg, FmuPhase phase, fmi2ValueReference vr) {
    if (vr >= N_INT) {
        fmu_log(lg, fmi2Error, "logStatusError", "no Integer with value reference %u", vr);
        return fmi2Error;
    }
    if (sv_parameters_locked(phase)) {
        fmu_log(lg, fmi2Error, "logStatusError",
                "%s is a fixed parameter and cannot be set after initialization",
                INT_NAMES[vr]);
        return fmi2Error;
    }
    return fmi2OK;
}

/* Requires: positive and finite (used by the slaves' parameter checks). */
static int sv_require(const FmuLogger *lg, int ok, const char *name, double v, const char *rule) {
    if (!ok)
        fmu_log(lg, fmi2Error, "logStatusError", "%s = %g refused: it must be %s", name, v, rule);
    return ok;
}

#endif
