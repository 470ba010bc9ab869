/* CVODE with BDF for the stiff parameter sets: see ode_cvode.h for the contract. */
#include "ode_cvode.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <cvode/cvode.h>
#include <nvector/nvector_serial.h>
#include <sundials/sundials_context.h>
#include <sunlinsol/sunlinsol_dense.h>
#include <sunmatrix/sunmatrix_dense.h>

struct OdeCvode {
    size_t n;
    OdeRhs rhs;
    OdeJacobian jac;
    void *user;
    SUNContext context;       /* one per solver: instances share nothing */
    void *cvode;
    N_Vector y, abstol;
    SUNMatrix jacobian;
    SUNLinearSolver linear_solver;
    bool started;
    OdeStats stats;
    char last_error[384];     /* CVODE's last error, kept short enough to quote in a message */
};

static int cvode_rhs(sunrealtype t, N_Vector y, N_Vector ydot, void *user_data) {
    OdeCvode *s = user_data;
    /* unrecoverable: the model has already said why */
    return s->rhs(s->user, t, N_VGetArrayPointer(y), N_VGetArrayPointer(ydot)) ? 0 : -1;
}

static int cvode_jacobian(sunrealtype t, N_Vector y, N_Vector fy, SUNMatrix J, void *user_data,
                          N_Vector tmp1, N_Vector tmp2, N_Vector tmp3) {
    OdeCvode *s = user_data;
    (void)fy;
    (void)tmp1;
    (void)tmp2;
    (void)tmp3;
    /* a dense SUNMatrix stores its columns contiguously: column-major, as OdeJacobian writes */
    return s->jac(s->user, t, N_VGetArrayPointer(y), SUNDenseMatrix_Data(J)) ? 0 : -1;
}

/* CVODE reports its errors here instead of printing them to stderr */
static void cvode_error(int code, const char *module, const char *function, char *msg, void *data) {
    OdeCvode *s = data;
    snprintf(s->last_error, sizeof s->last_error, "%s (%s, %s, flag %d)", msg, module, function, code);
}

bool ode_cvode_available(void) { return true; }

OdeCvode *ode_cvode_new(size_t n, OdeRhs rhs, OdeJacobian jacobian, void *user) {
    OdeCvode *s = calloc(1, sizeof *s);
    if (!s) return NULL;
    s->n = n;
    s->rhs = rhs;
    s->jac = jacobian;
    s->user = user;
    if (SUNContext_Create(NULL, &s->context) != 0) { free(s); return NULL; }
    s->y = N_VNew_Serial((sunindextype)n, s->context);
    s->abstol = N_VNew_Serial((sunindextype)n, s->context);
    s->jacobian = SUNDenseMatrix((sunindextype)n, (sunindextype)n, s->context);
    s->cvode = CVodeCreate(CV_BDF, s->context);
    if (!s->y || !s->abstol || !s->jacobian || !s->cvode) { ode_cvode_free(s); return NULL; }
    s->linear_solver = SUNLinSol_Dense(s->y, s->jacobian, s->context);
    if (!s->linear_solver) { ode_cvode_free(s); return NULL; }
    return s;
}

void ode_cvode_free(OdeCvode *s) {
    if (!s) return;
    if (s->cvode) CVodeFree(&s->cvode);
    if (s->linear_solver) SUNLinSolFree(s->linear_solver);
    if (s->jacobian) SUNMatDestroy(s->jacobian);
    if (s->y) N_VDestroy(s->y);
    if (s->abstol) N_VDestroy(s->abstol);
    if (s->context) SUNContext_Free(&s->context);
    free(s);
}

static bool check(OdeCvode *s, int flag, const char *what, char *message, size_t size) {
    if (flag >= 0) return true;
    snprintf(message, size, "CVODE %s failed: %s", what,
             s->last_error[0] ? s->last_error : CVodeGetReturnFlagName(flag));
    return false;
}

/* first use: CVodeInit and the solver options; later steps re-initialize */
static int start(OdeCvode *s, double t0) {
    if (s->started) return CVodeReInit(s->cvode, t0, s->y);
    int flag = CVodeInit(s->cvode, cvode_rhs, t0, s->y);
    if (flag >= 0) flag = CVodeSetUserData(s->cvode, s);
    if (flag >= 0) flag = CVodeSetErrHandlerFn(s->cvode, cvode_error, s);
    if (flag >= 0) flag = CVodeSetLinearSolver(s->cvode, s->linear_solver, s->jacobian);
    if (flag >= 0 && s->jac) flag = CVodeSetJacFn(s->cvode, cvode_jacobian);
    if (flag >= 0) flag = CVodeSetMaxNumSteps(s->cvode, ODE_MAX_STEPS_PER_CALL);
    if (flag >= 0) s->started = true;
    return flag;
}

bool ode_cvode_integrate(OdeCvode *s, OdeCarry *carry, double t0, double t1, double *x, double rtol,
                         const double *atol, OdeOutcome *outcome) {
    char *message = outcome->message;
    const size_t size = sizeof outcome->message;
    double *y = N_VGetArrayPointer(s->y);
    memcpy(y, x, s->n * sizeof *x);
    memcpy(N_VGetArrayPointer(s->abstol), atol, s->n * sizeof *atol);
    s->last_error[0] = '\0';
    const OdeStats none = {0, 0, 0, 0, 0};
    outcome->looks_stiff = false;
    outcome->counts = none;

    if (!check(s, start(s, t0), "initialization", message, size)) return false;
    if (!check(s, CVodeSVtolerances(s->cvode, rtol, s->abstol), "tolerance setup", message, size))
        return false;
    /* never step past t1: the inputs change there */
    if (!check(s, CVodeSetStopTime(s->cvode, t1), "stop time setup", message, size)) return false;
    /* start with the step the previous call ended with, not with CVODE's estimate */
    const double proposal = fmin(carry->step, t1 - t0);
    if (!check(s, CVodeSetInitStep(s->cvode, proposal > 0.0 ? proposal : 0.0), "initial step setup", message,
               size))
        return false;

    sunrealtype t = t0;
    int flag = CVode(s->cvode, t1, s->y, &t, CV_NORMAL);

    /* the counters of this call (CVodeReInit has zeroed them) */
    long rhs = 0, rhs_ls = 0;
    OdeStats *c = &outcome->counts;
    CVodeGetNumSteps(s->cvode, &c->steps);
    CVodeGetNumErrTestFails(s->cvode, &c->rejected_steps);
    CVodeGetNumRhsEvals(s->cvode, &rhs);
    CVodeGetNumLinRhsEvals(s->cvode, &rhs_ls);
    c->rhs_evaluations = rhs + rhs_ls;
    CVodeGetNumJacEvals(s->cvode, &c->jacobian_evaluations);
    CVodeGetNumNonlinSolvConvFails(s->cvode, &c->convergence_failures);
    s->stats.steps += c->steps;
    s->stats.rejected_steps += c->rejected_steps;
    s->stats.rhs_evaluations += c->rhs_evaluations;
    s->stats.jacobian_evaluations += c->jacobian_evaluations;
    s->stats.convergence_failures += c->convergence_failures;

    if (!check(s, flag, "integration", message, size)) return false;
    /* with derivatives near the overflow limit CVODE can "succeed" with steps of size 0 */
    double last_step = 0.0, next_step = 0.0;
    CVodeGetLastStep(s->cvode, &last_step);
    CVodeGetCurrentStep(s->cvode, &next_step);
    if (t != t1 || !(last_step > 0.0)) {
        snprintf(message, size, "CVODE integration failed: it could not advance (last step %g, reached t = %.17g "
                 "of %.17g); the derivatives are too large", last_step, t, t1);
        return false;
    }
    for (size_t i = 0; i < s->n; i++) {
        if (!isfinite(y[i])) {
            snprintf(message, size, "CVODE integration failed: state %zu is not finite at t = %.17g", i, t1);
            return false;
        }
    }
    memcpy(x, y, s->n * sizeof *x);
    carry->step = next_step > 0.0 && isfinite(next_step) ? next_step : last_step;
    return true;
}

OdeStats ode_cvode_stats(const OdeCvode *s) { return s->stats; }
