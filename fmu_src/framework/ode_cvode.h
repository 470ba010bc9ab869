/* Integration of the continuous states over one communication step with CVODE
 * (SUNDIALS: Adams-Moulton, the method for non-stiff problems at tight tolerances,
 * with Newton iteration on a dense linear system).
 *
 * Each call starts CVODE afresh at t0, so a step's result depends only on
 * (t0, x, t1, tolerances) and on the right-hand side: no hidden history.
 *
 * Three implementations: ode_cvode.c (the shipped binaries), ode_portable.c
 * (Dormand-Prince 5(4), no dependency: what the model descriptions list, so that
 * source builds need no SUNDIALS; tools/portability.py) and ode_none.c (models
 * without continuous states). */
#ifndef ODE_CVODE_H
#define ODE_CVODE_H

#include <stdbool.h>
#include <stddef.h>

/* dx = f(t, x); return false when f cannot be evaluated (the step then fails). */
typedef bool (*OdeRhs)(void *user, double t, const double *x, double *dx);

/* J = df/dx at (t, x), column-major n x n; return false when it cannot be evaluated. */
typedef bool (*OdeJacobian)(void *user, double t, const double *x, double *J);

typedef struct OdeSolver OdeSolver;

typedef struct {
    long steps, rhs_evaluations, jacobian_evaluations;
} OdeStats;

/* jacobian may be NULL: CVODE then approximates it by differences.
 * Returns NULL when memory cannot be had. */
OdeSolver *ode_new(size_t n, OdeRhs rhs, OdeJacobian jacobian, void *user);
void ode_free(OdeSolver *solver);

/* Integrate x from t0 to t1 in place with relative tolerance rtol and absolute
 * tolerances atol[i]. On failure returns false, leaves x untouched and writes
 * CVODE's explanation into message. */
bool ode_integrate(OdeSolver *solver, double t0, double t1, double *x, double rtol,
                   const double *atol, char *message, size_t message_size);

/* Counters accumulated over all ode_integrate calls since ode_new. */
OdeStats ode_stats(const OdeSolver *solver);

#endif
