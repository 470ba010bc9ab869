/* A ctypes window on the explicit integrator (fmu_src/framework/ode_explicit.c) for
 * tests/test_integrator_error.py: one Dormand-Prince step with its error estimate (a static
 * function of that file, hence the #include), and a whole integration with its counters,
 * each on a right-hand side the test supplies. */
#include "ode_explicit.c"

/* One step of size h from (t, y): the 5th-order solution y_new, the signed per-component
 * error estimate (y_5 - y_4) and its weighted RMS norm. False when the right-hand side
 * failed or memory could not be had. */
bool ode_shim_step(size_t n, OdeRhs rhs, void *user, double t, double h, const double *y, double rtol,
                   const double *atol, double *y_new, double *error, double *err_norm) {
    OdeExplicit *s = ode_explicit_new(n, rhs, user);
    if (!s) return false;
    OdeOutcome outcome;
    memcpy(s->y, y, n * sizeof *y);
    bool ok = evaluate(s, t, s->y, s->k[0], &outcome) && step(s, t, h, t + h, rtol, atol, err_norm, &outcome);
    if (ok) {
        memcpy(y_new, s->y_new, n * sizeof *y_new);
        memcpy(error, s->error, n * sizeof *error);
    }
    ode_explicit_free(s);
    return ok;
}

/* ode_explicit_integrate from t0 to t1 on a fresh solver, x in place. carry[0..1] is the
 * step-size proposal and the controller's memory, in and out; counts[0..2] come out as
 * the accepted steps, rejected steps and right-hand-side evaluations. */
bool ode_shim_integrate(size_t n, OdeRhs rhs, void *user, double t0, double t1, double *x, double rtol,
                        const double *atol, double *carry, long *counts) {
    OdeExplicit *s = ode_explicit_new(n, rhs, user);
    if (!s) return false;
    OdeCarry c = {carry[0], carry[1], 0u, 0u};
    OdeOutcome outcome;
    const bool ok = ode_explicit_integrate(s, &c, t0, t1, x, rtol, atol, &outcome);
    carry[0] = c.step;
    carry[1] = c.previous_error;
    counts[0] = outcome.counts.steps;
    counts[1] = outcome.counts.rejected_steps;
    counts[2] = outcome.counts.rhs_evaluations;
    ode_explicit_free(s);
    return ok;
}
