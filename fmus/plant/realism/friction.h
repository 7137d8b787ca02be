/* Stribeck friction of a joint (N.m, rad/s): the dry-friction level
 *     F(v) = F_c + (F_s - F_c) exp(-(v / v_s)^2)
 * falls from the breakaway torque F_s at rest to the Coulomb torque F_c when sliding, plus a
 * viscous b v. The plant gives F(v) of the velocity at the start of each physics step to
 * MuJoCo's frictionloss, an exact dry-friction constraint: below F_s the joint sticks (the
 * constraint holds it), above it slides against the falling level, which makes stick-slip. The
 * viscous part is MuJoCo's joint damping (integrated implicitly by the Euler integrator).
 */
#ifndef PLANT_FRICTION_H
#define PLANT_FRICTION_H

#include <math.h>

static double stribeck_level(double v, double f_coulomb, double f_breakaway, double v_stribeck) {
    double r = v / v_stribeck;
    return f_coulomb + (f_breakaway - f_coulomb) * exp(-r * r);
}

#endif
