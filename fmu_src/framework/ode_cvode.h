/* The stiff Co-Simulation integrator: SUNDIALS CVODE with BDF (variable order 1-5) and
 * Newton iteration on the dense Jacobian the framework supplies (exact, from the model's
 * directional derivatives).
 *
 * A multistep method loses its history at every restart, so each call starts again at
 * order 1; it does start with the step size the previous call ended with (OdeCarry.step).
 * The result of a call depends only on (t0, x, t1, tolerances, carry) and on the
 * right-hand side.
 *
 * ode_cvode.c implements it for the shipped binaries (CVODE linked statically);
 * ode_cvode_unavailable.c stands in for it where SUNDIALS cannot go: in the sources of a
 * source FMU, which any tool must compile without it, and in models without continuous
 * states. */
#ifndef ODE_CVODE_H
#define ODE_CVODE_H

#include "ode.h"

typedef struct OdeCvode OdeCvode;

/* Is CVODE compiled into this binary? */
bool ode_cvode_available(void);

/* NULL when memory cannot be had, or where CVODE is not available. */
OdeCvode *ode_cvode_new(size_t n, OdeRhs rhs, OdeJacobian jacobian, void *user);
void ode_cvode_free(OdeCvode *solver);

/* Integrate x from t0 to t1 in place, never stepping past t1, with relative tolerance
 * rtol and absolute tolerances atol[i]. On failure returns false, leaves x and carry
 * untouched and writes CVODE's explanation into outcome->message. */
bool ode_cvode_integrate(OdeCvode *solver, OdeCarry *carry, double t0, double t1, double *x, double rtol,
                         const double *atol, OdeOutcome *outcome);

OdeStats ode_cvode_stats(const OdeCvode *solver);

#endif
