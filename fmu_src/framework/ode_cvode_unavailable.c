/* ode_cvode.h without SUNDIALS: what a source build and a model without continuous states
 * compile. The framework refuses `integrator = 2 (cvode)` where ode_cvode_available() is
 * false, so the other functions are never reached with a solver. */
#include <stdio.h>

#include "ode_cvode.h"

bool ode_cvode_available(void) { return false; }

OdeCvode *ode_cvode_new(size_t n, OdeRhs rhs, OdeJacobian jacobian, void *user) {
    (void)n;
    (void)rhs;
    (void)jacobian;
    (void)user;
    return NULL;
}

void ode_cvode_free(OdeCvode *solver) { (void)solver; }

bool ode_cvode_integrate(OdeCvode *solver, OdeCarry *carry, double t0, double t1, double *x, double rtol,
                         const double *atol, OdeOutcome *outcome) {
    (void)solver;
    (void)carry;
    (void)t0;
    (void)t1;
    (void)x;
    (void)rtol;
    (void)atol;
    snprintf(outcome->message, sizeof outcome->message, "CVODE is not compiled into this binary");
    return false;
}

OdeStats ode_cvode_stats(const OdeCvode *solver) {
    (void)solver;
    OdeStats none = {0, 0, 0, 0, 0};
    return none;
}
