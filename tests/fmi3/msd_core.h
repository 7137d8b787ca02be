/* A mass-spring-damper, the same C in its FMI 2.0 (tests/fmus/msd2.c) and FMI 3.0
 * (tests/fmi3/msd3.c) FMUs, so that their results must agree bit for bit:
 *     m x'' = F - c x' - k x,   x in m, F in N (a test model; parameters are assumptions)
 * one classical Runge-Kutta 4 step of h per communication step (F held). */
#ifndef MSD_CORE_H
#define MSD_CORE_H

static void msd_deriv(const double s[2], double F, double m, double c, double k, double d[2]) {
    d[0] = s[1];
    d[1] = (F - c * s[1] - k * s[0]) / m;
}

static void msd_rk4(double s[2], double F, double m, double c, double k, double h) {
    double k1[2], k2[2], k3[2], k4[2], t[2];
    msd_deriv(s, F, m, c, k, k1);
    for (int i = 0; i < 2; i++) t[i] = s[i] + 0.5 * h * k1[i];
    msd_deriv(t, F, m, c, k, k2);
    for (int i = 0; i < 2; i++) t[i] = s[i] + 0.5 * h * k2[i];
    msd_deriv(t, F, m, c, k, k3);
    for (int i = 0; i < 2; i++) t[i] = s[i] + h * k3[i];
    msd_deriv(t, F, m, c, k, k4);
    for (int i = 0; i < 2; i++) s[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
}

#endif
