/* fmu_driver's group cycles: instantiate/free cycles. */
#include "fmu_driver.h"

void group_cycles(void) {
    const long cycles = quick ? 200 : 10000;
    long failures = 0, rss_warm = 0, rss_end = 0;
    const double start = now();
    for (long k = 0; k < cycles; k++) {
        Fx fx;
        const bool co = k % 2 == 0;
        if (!fx_open(&fx, co ? fmi2CoSimulation : fmi2ModelExchange, "cycle")) {
            failures++;
            continue;
        }
        double dx[N_STATES];
        bool ok = set1(&fx, VR_q2, 0.001 * (double)(k % 1000)) == fmi2OK;
        if (co) ok = ok && cs_start(&fx, 0.0, false, 0.0) && api.DoStep(fx.c, 0.0, 0.01, fmi2True) == fmi2OK;
        else ok = ok && me_start(&fx, 0.0) && api.GetDerivatives(fx.c, dx, N_STATES) == fmi2OK;
        /* every tenth instance also goes through fmi2Reset and a second run */
        if (k % 10 == 0) {
            ok = ok && api.Terminate(fx.c) == fmi2OK && api.Reset(fx.c) == fmi2OK;
            if (co) ok = ok && cs_start(&fx, 0.0, false, 0.0) && api.DoStep(fx.c, 0.0, 0.01, fmi2True) == fmi2OK;
            else ok = ok && me_start(&fx, 0.0);
        }
        failures += !ok;
        fx_close(&fx);
        if (k == cycles / 10) rss_warm = rss_kib();
    }
    rss_end = rss_kib();
    const double elapsed = now() - start;
    check(failures == 0, "%ld instantiate/initialize/step/free cycles: %ld failed", cycles, failures);
    check(live() == 0, "every FMI allocation freed after %ld cycles (%ld live)", cycles, live());
    printf("  cycles: %ld in %.2f s, RSS %ld KiB after %ld cycles, %ld KiB at the end\n", cycles, elapsed, rss_warm,
           cycles / 10, rss_end);
    if (!quick && !SANITIZED)
        check(rss_end - rss_warm <= 512, "RSS flat over the cycles: grew by %ld KiB", rss_end - rss_warm);
}
