/* What the Co-Simulation integrators share: the right-hand side and Jacobian they are
 * given, the memory they carry from one communication step to the next, and their counters.
 *
 * Two integrators: ode_explicit.h (Dormand-Prince 5(4), the default: a one-step method
 * that restarts for free) and ode_cvode.h (SUNDIALS CVODE with BDF, for stiff parameter
 * sets). The framework (fmu_integration.c) owns one of each per Co-Simulation instance and
 * calls the one the `integrator` parameter selects. */
#ifndef ODE_H
#define ODE_H

#include <stdbool.h>
#include <stddef.h>

/* dx = f(t, x); return false when f cannot be evaluated (the step then fails). */
typedef bool (*OdeRhs)(void *user, double t, const double *x, double *dx);

/* J = df/dx at (t, x), column-major n x n; return false when it cannot be evaluated. */
typedef bool (*OdeJacobian)(void *user, double t, const double *x, double *J);

/* What an integrator carries from one communication step to the next. It is part of the
 * FMU state (fmu_state.h), so that a restored instance continues bit for bit; all zero
 * before the first step. */
typedef struct {
    double step;              /* the step size to try first; 0: estimate one */
    double previous_error;    /* weighted error of the last accepted step (step-size controller) */
    unsigned stiff_hits;      /* stiffness test: steps that looked stiff, recently */
    unsigned nonstiff_hits;   /* and steps since that did not */
} OdeCarry;

/* Counters of an integrator: of one call (OdeOutcome), or accumulated over all calls since
 * it was created (ode_*_stats). */
typedef struct {
    long steps;                    /* accepted steps */
    long rejected_steps;           /* steps that failed the error test */
    long rhs_evaluations, jacobian_evaluations;
    long convergence_failures;     /* implicit methods: Newton iterations that did not converge */
} OdeStats;

/* What one integration reports besides the new state. */
typedef struct {
    bool looks_stiff;         /* the explicit method is limited by stability, not accuracy */
    OdeStats counts;          /* the work of this call */
    char message[512];        /* why it failed, when it did */
} OdeOutcome;

/* A hard cap on the internal steps of one call, so that an absurd problem fails with a
 * message instead of hanging (the fuzzing build lowers it, tools/hardening.py). */
#ifndef ODE_MAX_STEPS_PER_CALL
#define ODE_MAX_STEPS_PER_CALL 500000L
#endif

#endif
