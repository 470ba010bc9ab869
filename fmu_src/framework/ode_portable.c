/* The portable integrator: the ode_cvode.h API without SUNDIALS, for source builds of
 * the FMU (a third-party tool compiles sources/ and has no CVODE to link).
 *
 * Dormand-Prince 5(4) (Hairer, Norsett, Wanner, "Solving ODEs I", II.4 and II.5): an
 * explicit embedded Runge-Kutta pair, advancing with the 5th-order solution, adaptive
 * step size from the 4th-order error estimate with the PI controller of DOPRI5 and
 * Hairer's initial step guess. The error test is CVODE's: the weighted RMS norm of the
 * local error with weights 1 / (rtol |x_i| + atol_i) must not exceed 1, so the same
 * tolerances mean about the same accuracy. Explicit, so the Jacobian is never used;
 * the cart-pole is not stiff.
 *
 * Like ode_cvode.c, each call starts afresh at t0 and never steps past t1: a step's
 * result depends only on (t0, x, t1, tolerances) and on the right-hand side. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "ode_cvode.h"

/* a hard cap so that an absurd step size fails with a message instead of hanging */
#define ODE_MAX_STEPS_PER_CALL 500000L
#define STAGES 7

struct OdeSolver {
    size_t n;
    OdeRhs rhs;
    void *user;
    double *k[STAGES];     /* stage derivatives; k[6] is f at the new point (first same as last) */
    double *y, *y_new, *y_stage, *error;
    OdeStats stats;
};

/* Dormand-Prince coefficients (Butcher tableau, 5th-order weights, error weights b - b*) */
static const double C[STAGES] = {0.0, 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0, 1.0, 1.0};
static const double A[STAGES][STAGES - 1] = {
    {0},
    {1.0 / 5.0},
    {3.0 / 40.0, 9.0 / 40.0},
    {44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0},
    {19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0},
    {9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0, 49.0 / 176.0, -5103.0 / 18656.0},
    {35.0 / 384.0, 0.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0},
};
static const double E[STAGES] = {71.0 / 57600.0,    0.0,           -71.0 / 16695.0, 71.0 / 1920.0,
                                 -17253.0 / 339200.0, 22.0 / 525.0, -1.0 / 40.0};

OdeSolver *ode_new(size_t n, OdeRhs rhs, OdeJacobian jacobian, void *user) {
    (void)jacobian;   /* explicit method */
    OdeSolver *s = calloc(1, sizeof *s);
    if (!s) return NULL;
    s->n = n;
    s->rhs = rhs;
    s->user = user;
    double *work = calloc((STAGES + 4) * (n ? n : 1), sizeof *work);
    if (!work) {
        free(s);
        return NULL;
    }
    for (int j = 0; j < STAGES; j++) s->k[j] = work + (size_t)j * n;
    s->y = work + STAGES * n;
    s->y_new = s->y + n;
    s->y_stage = s->y_new + n;
    s->error = s->y_stage + n;
    return s;
}

void ode_free(OdeSolver *s) {
    if (!s) return;
    free(s->k[0]);
    free(s);
}

/* weighted RMS norm of v, weights 1 / (rtol max(|a_i|, |b_i|) + atol_i) */
static double wrms(const OdeSolver *s, const double *v, const double *a, const double *b, double rtol,
                   const double *atol) {
    double sum = 0.0;
    for (size_t i = 0; i < s->n; i++) {
        const double w = v[i] / (rtol * fmax(fabs(a[i]), fabs(b[i])) + atol[i]);
        sum += w * w;
    }
    return s->n ? sqrt(sum / (double)s->n) : 0.0;
}

static bool evaluate(OdeSolver *s, double t, const double *x, double *dx, char *message, size_t size) {
    s->stats.rhs_evaluations++;
    if (s->rhs(s->user, t, x, dx)) return true;
    snprintf(message, size, "the right-hand side could not be evaluated at t = %.17g", t);
    return false;
}

/* Hairer's starting step: from the sizes of x, f(x) and an estimate of the second derivative */
static bool initial_step(OdeSolver *s, double t0, double h_max, double rtol, const double *atol, double *h,
                         char *message, size_t size) {
    const size_t n = s->n;
    const double *f0 = s->k[0];
    const double d0 = wrms(s, s->y, s->y, s->y, rtol, atol);
    const double d1 = wrms(s, f0, s->y, s->y, rtol, atol);
    double h0 = (d0 < 1e-10 || d1 < 1e-10) ? 1e-6 : 0.01 * d0 / d1;
    h0 = fmin(h0, h_max);
    for (size_t i = 0; i < n; i++) s->y_stage[i] = s->y[i] + h0 * f0[i];
    if (!evaluate(s, t0 + h0, s->y_stage, s->k[1], message, size)) return false;
    for (size_t i = 0; i < n; i++) s->error[i] = s->k[1][i] - f0[i];
    const double d2 = wrms(s, s->error, s->y, s->y, rtol, atol) / h0;
    const double d = fmax(d1, d2);
    const double h1 = d <= 1e-15 ? fmax(1e-6, h0 * 1e-3) : pow(0.01 / d, 1.0 / 5.0);
    *h = fmin(fmin(100.0 * h0, h1), h_max);
    return true;
}

/* one Dormand-Prince step of size h from (t, y) with k[0] = f(t, y): y_new, k[6] = f(t + h, y_new),
 * and the weighted norm of the local error estimate */
static bool step(OdeSolver *s, double t, double h, double rtol, const double *atol, double *err, char *message,
                 size_t size) {
    const size_t n = s->n;
    for (int j = 1; j < STAGES; j++) {
        double *target = j == STAGES - 1 ? s->y_new : s->y_stage;
        for (size_t i = 0; i < n; i++) {
            double sum = 0.0;
            for (int m = 0; m < j; m++) sum += A[j][m] * s->k[m][i];
            target[i] = s->y[i] + h * sum;
        }
        if (!evaluate(s, t + C[j] * h, target, s->k[j], message, size)) return false;
    }
    for (size_t i = 0; i < n; i++) {
        double sum = 0.0;
        for (int j = 0; j < STAGES; j++) sum += E[j] * s->k[j][i];
        s->error[i] = h * sum;
    }
    *err = wrms(s, s->error, s->y, s->y_new, rtol, atol);
    if (!isfinite(*err)) *err = INFINITY;   /* overflow: rejected, the step shrinks */
    return true;
}

bool ode_integrate(OdeSolver *s, double t0, double t1, double *x, double rtol, const double *atol, char *message,
                   size_t size) {
    const size_t n = s->n;
    /* step size control of DOPRI5: safety 0.9, growth at most 10, shrink at most 5, PI with beta 0.04 */
    const double safety = 0.9, grow = 10.0, shrink = 5.0, beta = 0.04, expo = 0.2 - beta * 0.75;
    const double span = t1 - t0;
    if (!(span > 0.0)) {
        snprintf(message, size, "the step from t = %.17g to %.17g is empty or negative", t0, t1);
        return false;
    }
    memcpy(s->y, x, n * sizeof *x);
    if (!evaluate(s, t0, s->y, s->k[0], message, size)) return false;
    double h;
    if (!initial_step(s, t0, span, rtol, atol, &h, message, size)) return false;

    double t = t0, previous_error = 1e-4;
    bool rejected = false;
    for (long steps = 0; t < t1; steps++) {
        if (steps >= ODE_MAX_STEPS_PER_CALL) {
            snprintf(message, size, "more than %ld steps from t = %.17g to %.17g (reached t = %.17g)",
                     ODE_MAX_STEPS_PER_CALL, t0, t1, t);
            return false;
        }
        /* land exactly on t1, never past it: the inputs change there */
        const bool last = t + 1.01 * h >= t1;
        if (last) h = t1 - t;
        if (!(h > 16.0 * 2.220446049250313e-16 * fmax(fabs(t), fabs(t1)))) {
            snprintf(message, size, "the step size fell to %g at t = %.17g: the derivatives are too large", h, t);
            return false;
        }
        double err;
        if (!step(s, t, h, rtol, atol, &err, message, size)) return false;
        const double e = pow(err, expo);
        if (err <= 1.0) {
            double factor = fmin(shrink, fmax(1.0 / grow, e / pow(previous_error, beta) / safety));
            if (rejected) factor = fmax(factor, 1.0);   /* no growth right after a rejection */
            previous_error = fmax(err, 1e-4);
            t = last ? t1 : t + h;
            memcpy(s->y, s->y_new, n * sizeof *x);
            memcpy(s->k[0], s->k[STAGES - 1], n * sizeof *x);   /* first same as last */
            s->stats.steps++;
            h = h / factor;
            rejected = false;
        } else {
            h = h / fmin(shrink, e / safety);
            rejected = true;
        }
    }
    for (size_t i = 0; i < n; i++) {
        if (!isfinite(s->y[i])) {
            snprintf(message, size, "state %zu is not finite at t = %.17g", i, t1);
            return false;
        }
    }
    memcpy(x, s->y, n * sizeof *x);
    return true;
}

OdeStats ode_stats(const OdeSolver *s) { return s->stats; }
