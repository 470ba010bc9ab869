/* Dormand-Prince 5(4) with the step-size control and stiffness test of Hairer's DOPRI5:
 * see ode_explicit.h for the contract. */
#include "ode_explicit.h"

#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define STAGES 7

/* the step-size controller of DOPRI5: safety factor, bounds of the change per step, and
 * the PI controller's exponents (beta = 0.04) */
#define SAFETY 0.9
#define MAX_GROWTH 10.0
#define MAX_SHRINK 5.0
#define BETA 0.04
#define EXPONENT (0.2 - 0.75 * BETA)

/* below this, t + h is t to within a few units of roundoff: no step can be taken */
static double smallest_step(double t, double t1) { return 16.0 * DBL_EPSILON * fmax(fabs(t), fabs(t1)); }

/* Hairer's stiffness test: h times the estimated Lipschitz constant of the last stages
 * beyond 3.25 (the edge of the stability region) on 15 accepted steps, not interrupted by
 * 6 steps below it, means stability and not accuracy limits the step */
#define STIFF_LAMBDA 3.25
#define STIFF_HITS 15u
#define NONSTIFF_RESET 6u

struct OdeExplicit {
    size_t n;
    OdeRhs rhs;
    void *user;
    double *k[STAGES];       /* stage derivatives; k[6] = f at the new point (first same as last) */
    double *y, *y_new, *y_stage, *error;
    bool last_stage_valid;   /* k[0] = f(t_last, y) from the previous call */
    double t_last;
    OdeStats stats;
};

/* the Butcher tableau (nodes c, coefficients a; the last row, a7j, holds the 5th-order
 * weights) and the error weights e = b - b* of the embedded 4th-order solution */
static const double c2 = 1.0 / 5.0, c3 = 3.0 / 10.0, c4 = 4.0 / 5.0, c5 = 8.0 / 9.0;
static const double a21 = 1.0 / 5.0;
static const double a31 = 3.0 / 40.0, a32 = 9.0 / 40.0;
static const double a41 = 44.0 / 45.0, a42 = -56.0 / 15.0, a43 = 32.0 / 9.0;
static const double a51 = 19372.0 / 6561.0, a52 = -25360.0 / 2187.0, a53 = 64448.0 / 6561.0, a54 = -212.0 / 729.0;
static const double a61 = 9017.0 / 3168.0, a62 = -355.0 / 33.0, a63 = 46732.0 / 5247.0, a64 = 49.0 / 176.0,
                    a65 = -5103.0 / 18656.0;
static const double a71 = 35.0 / 384.0, a73 = 500.0 / 1113.0, a74 = 125.0 / 192.0, a75 = -2187.0 / 6784.0,
                    a76 = 11.0 / 84.0;
static const double e1 = 71.0 / 57600.0, e3 = -71.0 / 16695.0, e4 = 71.0 / 1920.0, e5 = -17253.0 / 339200.0,
                    e6 = 22.0 / 525.0, e7 = -1.0 / 40.0;

OdeExplicit *ode_explicit_new(size_t n, OdeRhs rhs, void *user) {
    OdeExplicit *s = calloc(1, sizeof *s);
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

void ode_explicit_free(OdeExplicit *s) {
    if (!s) return;
    free(s->k[0]);
    free(s);
}

void ode_explicit_forget(OdeExplicit *s) { s->last_stage_valid = false; }

OdeStats ode_explicit_stats(const OdeExplicit *s) { return s->stats; }

/* weighted RMS norm of v, weights 1 / (rtol max(|a_i|, |b_i|) + atol_i) */
static double wrms(const OdeExplicit *s, const double *v, const double *a, const double *b, double rtol,
                   const double *atol) {
    double sum = 0.0;
    for (size_t i = 0; i < s->n; i++) {
        const double w = v[i] / (rtol * fmax(fabs(a[i]), fabs(b[i])) + atol[i]);
        sum += w * w;
    }
    return s->n ? sqrt(sum / (double)s->n) : 0.0;
}

static bool evaluate(OdeExplicit *s, double t, const double *x, double *dx, OdeOutcome *outcome) {
    s->stats.rhs_evaluations++;
    outcome->counts.rhs_evaluations++;
    if (s->rhs(s->user, t, x, dx)) return true;
    snprintf(outcome->message, sizeof outcome->message,
             "the right-hand side could not be evaluated at t = %.17g", t);
    return false;
}

/* Hairer's starting step, from the sizes of x, f(x) and an estimate of the second derivative */
static bool initial_step(OdeExplicit *s, double t0, double h_max, double rtol, const double *atol, double *h,
                         OdeOutcome *outcome) {
    const size_t n = s->n;
    const double *f0 = s->k[0];
    const double d0 = wrms(s, s->y, s->y, s->y, rtol, atol);
    const double d1 = wrms(s, f0, s->y, s->y, rtol, atol);
    double h0 = (d0 < 1e-10 || d1 < 1e-10) ? 1e-6 : 0.01 * d0 / d1;
    h0 = fmin(h0, h_max);
    for (size_t i = 0; i < n; i++) s->y_stage[i] = s->y[i] + h0 * f0[i];
    if (!evaluate(s, t0 + h0, s->y_stage, s->k[1], outcome)) return false;
    for (size_t i = 0; i < n; i++) s->error[i] = s->k[1][i] - f0[i];
    const double d2 = wrms(s, s->error, s->y, s->y, rtol, atol) / h0;
    const double d = fmax(d1, d2);
    const double h1 = d <= 1e-15 ? fmax(1e-6, h0 * 1e-3) : pow(0.01 / d, 1.0 / 5.0);
    *h = fmin(fmin(100.0 * h0, h1), h_max);
    return true;
}

/* One step of size h from (t, y) with k[0] = f(t, y), ending at t_end (t + h, or exactly t1
 * on the last step): y_new, k[6] = f(t_end, y_new) and the weighted norm of the local error
 * estimate; y_stage is left at the 6th stage's point, for the stiffness test. */
static bool step(OdeExplicit *s, double t, double h, double t_end, double rtol, const double *atol, double *err,
                 OdeOutcome *outcome) {
    const size_t n = s->n;
    double *const *k = s->k, *y = s->y, *ys = s->y_stage, *yn = s->y_new;
    for (size_t i = 0; i < n; i++) ys[i] = y[i] + h * a21 * k[0][i];
    if (!evaluate(s, t + c2 * h, ys, k[1], outcome)) return false;
    for (size_t i = 0; i < n; i++) ys[i] = y[i] + h * (a31 * k[0][i] + a32 * k[1][i]);
    if (!evaluate(s, t + c3 * h, ys, k[2], outcome)) return false;
    for (size_t i = 0; i < n; i++) ys[i] = y[i] + h * (a41 * k[0][i] + a42 * k[1][i] + a43 * k[2][i]);
    if (!evaluate(s, t + c4 * h, ys, k[3], outcome)) return false;
    for (size_t i = 0; i < n; i++)
        ys[i] = y[i] + h * (a51 * k[0][i] + a52 * k[1][i] + a53 * k[2][i] + a54 * k[3][i]);
    if (!evaluate(s, t + c5 * h, ys, k[4], outcome)) return false;
    for (size_t i = 0; i < n; i++)
        ys[i] = y[i] + h * (a61 * k[0][i] + a62 * k[1][i] + a63 * k[2][i] + a64 * k[3][i] + a65 * k[4][i]);
    if (!evaluate(s, t_end, ys, k[5], outcome)) return false;
    for (size_t i = 0; i < n; i++)
        yn[i] = y[i] + h * (a71 * k[0][i] + a73 * k[2][i] + a74 * k[3][i] + a75 * k[4][i] + a76 * k[5][i]);
    if (!evaluate(s, t_end, yn, k[6], outcome)) return false;
    for (size_t i = 0; i < n; i++)
        s->error[i] = h * (e1 * k[0][i] + e3 * k[2][i] + e4 * k[3][i] + e5 * k[4][i] + e6 * k[5][i] + e7 * k[6][i]);
    *err = wrms(s, s->error, y, yn, rtol, atol);
    if (!isfinite(*err)) *err = INFINITY;   /* overflow: rejected, the step shrinks */
    return true;
}

/* Hairer's stiffness test after an accepted step: h * |f(y_new) - f(y_stage)| / |y_new - y_stage|,
 * both points at t + h; true when it has exceeded the stability bound often enough */
static bool stiffness_test(const OdeExplicit *s, double h, OdeCarry *carry) {
    double num = 0.0, den = 0.0;
    for (size_t i = 0; i < s->n; i++) {
        const double df = s->k[STAGES - 1][i] - s->k[STAGES - 2][i], dy = s->y_new[i] - s->y_stage[i];
        num += df * df;
        den += dy * dy;
    }
    if (!(den > 0.0)) return false;
    if (h * sqrt(num / den) > STIFF_LAMBDA) {
        carry->nonstiff_hits = 0;
        return ++carry->stiff_hits >= STIFF_HITS;
    }
    if (++carry->nonstiff_hits >= NONSTIFF_RESET) carry->stiff_hits = 0;
    return false;
}

bool ode_explicit_integrate(OdeExplicit *s, OdeCarry *carry_io, double t0, double t1, double *x, double rtol,
                            const double *atol, OdeOutcome *outcome) {
    const size_t n = s->n;
    OdeCarry carry = *carry_io;   /* written back only on success */
    const OdeStats none = {0, 0, 0, 0, 0};
    outcome->looks_stiff = false;
    outcome->counts = none;
    /* as DOPRI5: below about ten units of roundoff no error test can be met */
    if (!(rtol > 10.0 * DBL_EPSILON)) {
        snprintf(outcome->message, sizeof outcome->message, "too much accuracy requested: the relative tolerance "
                 "%g is below ten units of roundoff (%g)", rtol, 10.0 * DBL_EPSILON);
        return false;
    }
    if (!(t1 - t0 > 0.0)) {
        snprintf(outcome->message, sizeof outcome->message, "the step from t = %.17g to %.17g is empty or negative",
                 t0, t1);
        return false;
    }
    const bool reuse = s->last_stage_valid && s->t_last == t0 && memcmp(s->y, x, n * sizeof *x) == 0;
    s->last_stage_valid = false;
    memcpy(s->y, x, n * sizeof *x);
    if (!reuse && !evaluate(s, t0, s->y, s->k[0], outcome)) return false;
    /* a proposal this interval cannot resolve (left by a call over a tiny interval, which
     * capped it) says nothing about this one: estimate afresh */
    double h = carry.step;
    if (!(h > smallest_step(t0, t1)) && !initial_step(s, t0, t1 - t0, rtol, atol, &h, outcome)) return false;
    double previous_error = carry.previous_error > 0.0 ? carry.previous_error : 1e-4;

    double t = t0;
    bool rejected = false;
    for (long attempts = 0; t < t1; attempts++) {
        if (attempts >= ODE_MAX_STEPS_PER_CALL) {
            snprintf(outcome->message, sizeof outcome->message,
                     "more than %ld steps from t = %.17g to %.17g (reached t = %.17g)", ODE_MAX_STEPS_PER_CALL, t0,
                     t1, t);
            return false;
        }
        /* land exactly on t1, never past it: the inputs change there. A step shortened to
         * land says nothing about larger steps, so the proposal it was cut from survives it */
        const bool last = t + 1.01 * h >= t1;
        const double h_natural = h;
        if (last) h = t1 - t;
        if (!(h > smallest_step(t, t1))) {
            snprintf(outcome->message, sizeof outcome->message,
                     "the step size fell to %g at t = %.17g: the derivatives are too large", h, t);
            return false;
        }
        double err;
        const double t_end = last ? t1 : t + h;
        if (!step(s, t, h, t_end, rtol, atol, &err, outcome)) return false;
        const double e = pow(err, EXPONENT);
        if (err <= 1.0) {
            double factor = fmin(MAX_SHRINK, fmax(1.0 / MAX_GROWTH, e / pow(previous_error, BETA) / SAFETY));
            if (rejected) factor = fmax(factor, 1.0);   /* no growth right after a rejection */
            previous_error = fmax(err, 1e-4);
            if (stiffness_test(s, h, &carry)) outcome->looks_stiff = true;
            t = t_end;
            memcpy(s->y, s->y_new, n * sizeof *x);
            memcpy(s->k[0], s->k[STAGES - 1], n * sizeof *x);   /* first same as last */
            s->stats.steps++;
            outcome->counts.steps++;
            h = last && h < h_natural ? fmin(h_natural, h / factor) : h / factor;
            rejected = false;
        } else {
            s->stats.rejected_steps++;
            outcome->counts.rejected_steps++;
            h = h / fmin(MAX_SHRINK, e / SAFETY);
            rejected = true;
        }
    }
    for (size_t i = 0; i < n; i++) {
        if (!isfinite(s->y[i])) {
            snprintf(outcome->message, sizeof outcome->message, "state %zu is not finite at t = %.17g", i, t1);
            return false;
        }
    }
    memcpy(x, s->y, n * sizeof *x);
    s->last_stage_valid = true;
    s->t_last = t1;
    carry.step = h;
    carry.previous_error = previous_error;
    *carry_io = carry;
    return true;
}
