/* The integrator of models without continuous states: there is nothing to integrate,
 * so these are never reached with n > 0. Linking this instead of ode_cvode.c keeps
 * SUNDIALS out of such FMUs. */
#include <stdio.h>

#include "ode_cvode.h"

OdeSolver *ode_new(size_t n, OdeRhs rhs, OdeJacobian jacobian, void *user) {
    (void)n;
    (void)rhs;
    (void)jacobian;
    (void)user;
    return NULL;
}

void ode_free(OdeSolver *solver) { (void)solver; }

bool ode_integrate(OdeSolver *solver, double t0, double t1, double *x, double rtol, const double *atol,
                   char *message, size_t message_size) {
    (void)solver;
    (void)t0;
    (void)t1;
    (void)x;
    (void)rtol;
    (void)atol;
    snprintf(message, message_size, "this FMU has no integrator for continuous states");
    return false;
}

OdeStats ode_stats(const OdeSolver *solver) {
    (void)solver;
    OdeStats none = {0, 0, 0};
    return none;
}
