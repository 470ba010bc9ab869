/* The default Co-Simulation integrator: Dormand-Prince 5(4), an explicit embedded
 * Runge-Kutta pair with error control (Hairer, Norsett, Wanner, "Solving ODEs I", II.4-5).
 *
 * A one-step method needs nothing but the state and a step-size proposal to go on, so
 * a communication step costs only its stages: the proposal and the controller's memory
 * come in and go out through OdeCarry, and the last stage of one call is the first of the
 * next (first same as last) while neither the state nor the inputs change in between.
 * The result of a call depends only on (t0, x, t1, tolerances, carry) and on the
 * right-hand side, never on whether that stage was reused. Nothing is allocated after
 * ode_explicit_new. */
#ifndef ODE_EXPLICIT_H
#define ODE_EXPLICIT_H

#include "ode.h"

typedef struct OdeExplicit OdeExplicit;

/* NULL when memory cannot be had. */
OdeExplicit *ode_explicit_new(size_t n, OdeRhs rhs, void *user);
void ode_explicit_free(OdeExplicit *solver);

/* Forget the last stage: the right-hand side has changed (inputs or parameters were set,
 * a state was restored), so it cannot serve as the next call's first stage. */
void ode_explicit_forget(OdeExplicit *solver);

/* Integrate x from t0 to t1 in place, never stepping past t1, with the weighted RMS error
 * test of CVODE: weights 1 / (rtol |x_i| + atol_i). On failure returns false, leaves x and
 * carry untouched and says why in outcome->message. outcome->looks_stiff is set when
 * Hairer's stiffness test fires (the step size is bounded by stability, not accuracy). */
bool ode_explicit_integrate(OdeExplicit *solver, OdeCarry *carry, double t0, double t1, double *x, double rtol,
                            const double *atol, OdeOutcome *outcome);

OdeStats ode_explicit_stats(const OdeExplicit *solver);

#endif
