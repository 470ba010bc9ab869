/* The glue between an instance and its Co-Simulation integrators (ode.h): the right-hand
 * side and the Jacobian they evaluate, the tolerances they get, what they report. */
#include <string.h>

#include "fmu_core.h"

#define DEFAULT_RELATIVE_TOLERANCE 1e-6

/* the integrators' right-hand side: the model's derivatives at state x, straight from the
 * model (the parameters were applied when the step began) */
static bool ode_rhs(void *user, double t, const double *x, double *dx) {
    FmuInstance *inst = user;
    (void)t;
    return model_derivatives(inst->workspace, &inst->values, x, dx, inst);
}

/* the Jacobian for CVODE, column by column from the model's directional derivatives */
static bool ode_jacobian(void *user, double t, const double *x, double *J) {
    FmuInstance *inst = user;
    const FmuModelInfo *info = inst->info;
    const size_t n = info->n_states;
    (void)t;
    for (size_t i = 0; i < n; i++) inst->values.real[info->state_vr[i]] = x[i];
    fmu_values_changed(inst, FMU_CHANGED_VALUES);
    memset(inst->seed, 0, info->n_real * sizeof *inst->seed);
    for (size_t j = 0; j < n; j++) {
        inst->seed[info->state_vr[j]] = 1.0;
        if (!fmu_directional_derivative(inst, inst->seed, inst->tangent, false)) return false;
        inst->seed[info->state_vr[j]] = 0.0;
        for (size_t i = 0; i < n; i++) J[j * n + i] = inst->tangent[info->derivative_vr[i]];
    }
    return true;
}

bool fmu_integrators_new(FmuInstance *inst) {
    const FmuModelInfo *info = inst->info;
    inst->explicit_ode = ode_explicit_new(info->n_states, ode_rhs, inst);
    if (!inst->explicit_ode) return false;
    if (!ode_cvode_available()) return true;
    inst->cvode = ode_cvode_new(info->n_states, ode_rhs, info->provides_directional_derivative ? ode_jacobian : NULL,
                                inst);
    return inst->cvode != NULL;
}

void fmu_integrators_free(FmuInstance *inst) {
    ode_explicit_free(inst->explicit_ode);
    ode_cvode_free(inst->cvode);
}

void fmu_forget_integration(FmuInstance *inst) {
    const OdeCarry nothing = {0.0, 0.0, 0u, 0u};
    inst->ode_carry = nothing;
    inst->stiffness_warned = false;
    if (inst->explicit_ode) ode_explicit_forget(inst->explicit_ode);
}

double fmu_relative_tolerance(const FmuInstance *inst) {
    if (inst->tolerance_defined) return inst->tolerance;
    if (inst->info->tolerance_vr >= 0) return inst->values.real[inst->info->tolerance_vr];
    return DEFAULT_RELATIVE_TOLERANCE;
}

FmuAdvance fmu_integrate(FmuInstance *inst, double h) {
    const FmuModelInfo *info = inst->info;
    const double rtol = fmu_relative_tolerance(inst);
    for (size_t i = 0; i < info->n_states; i++) {
        inst->ode_x[i] = inst->values.real[info->state_vr[i]];
        inst->ode_atol[i] = rtol * info->state_nominal[i];
    }
    const bool cvode = info->integrator_vr >= 0 &&
                       inst->values.integer[info->integrator_vr] == FMU_INTEGRATOR_CVODE;
    OdeOutcome outcome;
    const double t0 = inst->time, t1 = inst->time + h;
    /* the integrators evaluate the model at their stages, which overwrites the model's
     * workspace: nothing computed before the step stays valid (a failed step leaves the
     * states at t0, and their values are recomputed when read) */
    fmu_values_changed(inst, FMU_CHANGED_VALUES);
    const bool ok = cvode ? ode_cvode_integrate(inst->cvode, &inst->ode_carry, t0, t1, inst->ode_x, rtol,
                                                inst->ode_atol, &outcome)
                          : ode_explicit_integrate(inst->explicit_ode, &inst->ode_carry, t0, t1, inst->ode_x,
                                                   rtol, inst->ode_atol, &outcome);
    /* the states of the value table: the end of the step, or its start when it failed (x is
     * then untouched; CVODE's Jacobian has evaluated the model through the table meanwhile) */
    for (size_t i = 0; i < info->n_states; i++) inst->values.real[info->state_vr[i]] = inst->ode_x[i];
    fmu_values_changed(inst, FMU_CHANGED_VALUES);
    if (!ok) {
        fmu_log(inst, FMU_LOG_ERROR, "step from t = %.17g with h = %.17g failed: %s", t0, h, outcome.message);
        return FMU_ADVANCE_FAILED;
    }
    const OdeStats *c = &outcome.counts;
    if (inst->logging_on)
        fmu_log(inst, FMU_LOG_INTEGRATOR, "t = %.17g, h = %.17g, %s: %ld steps (%ld rejected), %ld right-hand "
                "sides, %ld Jacobians, %ld convergence failures", t0, h, cvode ? "cvode" : "explicit", c->steps,
                c->rejected_steps, c->rhs_evaluations, c->jacobian_evaluations, c->convergence_failures);
    if (outcome.looks_stiff && !inst->stiffness_warned) {
        inst->stiffness_warned = true;
        fmu_log(inst, FMU_LOG_WARNING, "the problem is stiff for the explicit integrator (step from t = %.17g "
                "with h = %.17g took %ld steps, limited by stability, not accuracy): set integrator = 2 (cvode) "
                "for these parameters", t0, h, c->steps);
        return FMU_ADVANCED_WITH_WARNING;
    }
    return FMU_ADVANCED;
}
