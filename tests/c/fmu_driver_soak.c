/* fmu_driver's group soak: soak. */
#include "fmu_driver.h"

/* E(t) <= max(E(0), E*) for |tau1| <= A, tau2 = 0 and fp, fa > 0:
 *   dE/dt = tau1 qd1 - fp qd1^2 - fa qd2^2 <= A^2/(2 fp) - (fp/2) qd1^2 - fa qd2^2
 *         <= A^2/(2 fp) - c |qd|^2,  c = min(fp/2, fa),
 * and T = 1/2 qd' M qd <= 1/2 lmax |qd|^2 with lmax <= trace M = m1 + m2 + m2 l^2, so
 *   dE/dt <= A^2/(2 fp) - k (E - V),  k = 2c/lmax,  V = m2 g l cos q2 <= m2 g l,
 * hence E stays below E* = A^2/(2 fp k) + m2 g l once below it; E >= V >= -m2 g l. */
static double energy_bound(const Params *p, double amplitude) {
    const double lmax = p->m1 + p->m2 + p->m2 * p->l * p->l;
    const double c = fmin(0.5 * p->fp, p->fa), k = 2.0 * c / lmax;
    return amplitude * amplitude / (2.0 * p->fp * k) + p->m2 * p->g * p->l;
}

long soak_steps = 1000000;

void group_soak(void) {
    const long steps = quick ? 2000 : soak_steps;
    const double h = 1e-3, amplitude = 2.0, omega = 2.0 * PI * 0.7;
    const Params *p = &DEFAULTS;
    Fx fx;
    if (!check(fx_open(&fx, fmi2CoSimulation, "soak"), "instantiate")) return;
    check(set1(&fx, VR_q2, 3.0) == fmi2OK && cs_start(&fx, 0.0, false, 0.0), "start");
    /* states, E and the accelerations at the end of each step */
    const fmi2ValueReference out_vr[7] = {VR_q1, VR_q2, VR_qd1, VR_qd2, VR_E, VR_der_qd1, VR_der_qd2};
    const fmi2ValueReference acc_vr[2] = {VR_der_qd1, VR_der_qd2};
    double y[7], a0[2], t = 0.0;
    OK(api.GetReal(fx.c, out_vr, 7, y), "initial values");
    const double e0 = y[4], upper = fmax(e0, energy_bound(p, amplitude)), lower = -p->m2 * p->g * p->l;
    double e_min = e0, e_max = e0, work = 0.0, dissipated = 0.0;
    long failures = 0, out_of_bounds = 0, first_bad = -1, rss_start = 0, anon_start = 0;
    const long warmup = steps / 100 > 1000 ? 1000 : steps / 100;
    const double start = now();
    for (long k = 0; k < steps; k++) {
        if (k == warmup) rss_start = rss_kib(), anon_start = rss_kib_of(true);
        const double tau1 = amplitude * sin(omega * t), q1 = y[0], qd1 = y[2], qd2 = y[3];
        /* the accelerations right after the input changed, then the step */
        if (set1(&fx, VR_tau1, tau1) != fmi2OK || api.GetReal(fx.c, acc_vr, 2, a0) != fmi2OK ||
            api.DoStep(fx.c, t, h, fmi2True) != fmi2OK || api.GetReal(fx.c, out_vr, 7, y) != fmi2OK) {
            first_bad = k;
            failures++;
            break;
        }
        t += h;
        /* energy balance over the step: the input's work exactly (tau1 is held, so it is
         * tau1 dq1), the friction's dissipation p = fp qd1^2 + fa qd2^2 by the trapezoid rule
         * with its end correction h^2/12 (p'(t0+) - p'(t1-)), p' = 2 (fp qd1 qdd1 + fa qd2 qdd2) */
        work += tau1 * (y[0] - q1);
        const double p0 = p->fp * qd1 * qd1 + p->fa * qd2 * qd2, p1 = p->fp * y[2] * y[2] + p->fa * y[3] * y[3];
        const double dp0 = 2.0 * (p->fp * qd1 * a0[0] + p->fa * qd2 * a0[1]);
        const double dp1 = 2.0 * (p->fp * y[2] * y[5] + p->fa * y[3] * y[6]);
        dissipated += 0.5 * h * (p0 + p1) + h * h / 12.0 * (dp0 - dp1);
        const double e = y[4];
        if (!(e >= lower - 1e-9 && e <= upper + 1e-9)) {
            if (first_bad < 0) first_bad = k;
            out_of_bounds++;
        }
        e_min = fmin(e_min, e);
        e_max = fmax(e_max, e);
    }
    const double elapsed = now() - start;
    const long rss_end = rss_kib(), anon_end = rss_kib_of(true);
    const double residual = y[4] - e0 - (work - dissipated);
    check(failures == 0, "soak: a call failed at step %ld: %s", first_bad, fx.log.last);
    check(out_of_bounds == 0, "soak: E left [%.4g, %.4g] J %ld times, first at step %ld", lower, upper, out_of_bounds,
          first_bad);
    check(fabs(residual) <= 1e-7 * (fabs(work) + dissipated) + 1e-9,
          "soak: energy balance E(T) - E(0) = W - D off by %.3g J (W = %.6g J, D = %.6g J)", residual, work,
          dissipated);
    printf("  soak: %ld steps of h = %g s (%.0f s simulated) in %.1f s (%.1f us/step), rtol %g, "
           "tau1 = %g sin(%.4g t)\n", steps, h, t, elapsed, 1e6 * elapsed / (double)steps, get1(&fx, VR_rtol),
           amplitude, omega);
    printf("  soak: E in [%.6f, %.6f] J, physical bound [%.4f, %.4f] J; W = %.6f J, D = %.6f J, "
           "E(T) - E(0) - (W - D) = %.2e J\n", e_min, e_max, lower, upper, work, dissipated, residual);
    printf("  soak: RSS %ld KiB at step %ld, %ld KiB at the end (%+ld KiB); anonymous %ld -> %ld KiB (%+ld KiB)\n",
           rss_start, warmup, rss_end, rss_end - rss_start, anon_start, anon_end, anon_end - anon_start);
    if (!quick && !SANITIZED)
        check(anon_end - anon_start <= 64 && rss_end - rss_start <= 256, "soak: RSS flat: grew by %ld KiB (%ld anonymous)",
              rss_end - rss_start, anon_end - anon_start);
    OK(api.Terminate(fx.c), "fmi2Terminate");
    fx_close(&fx);
    check(live() == 0, "every FMI allocation freed (%ld live)", live());
}
