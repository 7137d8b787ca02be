/* round(x) (to the nearest whole number, halves away from zero) written out, so that a hot loop
 * makes no libm call: the same result for every x, -0 and the halves included. */
#ifndef PLANT_ROUND_HALF_AWAY_H
#define PLANT_ROUND_HALF_AWAY_H

#include <math.h>

static inline double round_half_away(double x) {
    if (!(fabs(x) < 4503599627370496.0)) return round(x);  /* |x| >= 2^52 is whole; NaN */
    double t = copysign((double)(long)x, x);  /* toward zero, exact, with x's sign (-0.3 -> -0) */
    if (fabs(x - t) >= 0.5) t += copysign(1.0, x);  /* x - t exact: t and x within a factor 2 */
    return t;
}

#endif
