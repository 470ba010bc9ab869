/* fmu_driver's group instances: many instances at once. */
#include "fmu_driver.h"

void group_instances(void) {
    const int n = quick ? 8 : 64;
    const long steps = quick ? 20 : 100;
    Fx *cs = calloc((size_t)n, sizeof *cs), *me = calloc((size_t)n, sizeof *me);
    double *t = calloc((size_t)n, sizeof *t);
    if (!cs || !me || !t) {
        check(false, "out of memory");
        free(cs), free(me), free(t);
        return;
    }
    int opened = 0;
    for (int k = 0; k < n; k++) {
        char name[32];
        snprintf(name, sizeof name, "cs%d", k);
        bool ok = fx_open(&cs[k], fmi2CoSimulation, name);
        snprintf(name, sizeof name, "me%d", k);
        ok = fx_open(&me[k], fmi2ModelExchange, name) && ok;
        ok = ok && set1(&cs[k], VR_q2, 0.2 + 0.05 * k) == fmi2OK && cs_start(&cs[k], 0.0, false, 0.0);
        ok = ok && set1(&me[k], VR_q2, 0.2 + 0.05 * k) == fmi2OK && me_start(&me[k], 0.0);
        opened += ok;
    }
    check(opened == n, "%d Model Exchange and %d Co-Simulation instances alive together (%d ready)", n, n, opened);
    bool distinct = true;
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++)
            distinct = distinct && cs[i].c != me[j].c && (i == j || (cs[i].c != cs[j].c && me[i].c != me[j].c));
    check(distinct, "every instance has its own component");

    /* interleaved: each Co-Simulation instance one step in turn; each ME instance its own states */
    bool ok = true;
    for (long s = 0; s < steps && ok; s++) {
        for (int k = 0; k < n && ok; k++) {
            ok = set1(&cs[k], VR_tau1, sin(1.3 * t[k] + k)) == fmi2OK && api.DoStep(cs[k].c, t[k], 0.01, fmi2True) == fmi2OK;
            t[k] += 0.01;
            double x[N_STATES] = {0.01 * k, 0.3 * k + 0.01 * (double)s, -0.1 * k, 0.02 * (double)s};
            double dx[N_STATES], ref[N_STATES];
            ok = ok && me_derivatives(&me[k], 0.0, x, dx);
            closed_form(&DEFAULTS, x, 0.0, 0.0, ref);
            for (int i = 0; i < N_STATES && ok; i++) ok = close_to(dx[i], ref[i], 1e-12, 1e-13);
        }
    }
    check(ok, "%ld interleaved steps of all instances; ME derivatives match the closed form", steps);

    /* each interleaved Co-Simulation run equals the same run alone, bit for bit */
    bool identical = true;
    for (int k = 0; k < n && identical; k++) {
        Fx solo;
        double ts = 0.0;
        bool fine = fx_open(&solo, fmi2CoSimulation, "solo") && set1(&solo, VR_q2, 0.2 + 0.05 * k) == fmi2OK &&
                    cs_start(&solo, 0.0, false, 0.0);
        for (long s = 0; s < steps && fine; s++) {
            fine = set1(&solo, VR_tau1, sin(1.3 * ts + k)) == fmi2OK && api.DoStep(solo.c, ts, 0.01, fmi2True) == fmi2OK;
            ts += 0.01;
        }
        double a[N_STATES], b[N_STATES];
        fine = fine && api.GetReal(solo.c, STATE_VR, N_STATES, a) == fmi2OK &&
               api.GetReal(cs[k].c, STATE_VR, N_STATES, b) == fmi2OK;
        identical = fine && memcmp(a, b, sizeof a) == 0;
        fx_close(&solo);
    }
    check(identical, "interleaved instances do not influence each other (bitwise equal to solo runs)");
    /* free in an order unlike creation */
    for (int k = 0; k < n; k += 2) fx_close(&cs[k]);
    for (int k = n - 1; k >= 0; k--) fx_close(&me[k]);
    for (int k = 1; k < n; k += 2) fx_close(&cs[k]);
    check(live() == 0, "every FMI allocation freed (%ld live)", live());
    free(cs);
    free(me);
    free(t);
}
