#include "fmu_instance.h"

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#define DEFAULT_RELATIVE_TOLERANCE 1e-6

static const char *level_category(FmuLogLevel level) {
    switch (level) {
    case FMU_LOG_ERROR: return "logStatusError";
    case FMU_LOG_WARNING: return "logStatusWarning";
    case FMU_LOG_EVENT: return "logEvents";
    case FMU_LOG_INTEGRATOR: return "logIntegrator";
    default: return "logCalls";
    }
}

static int category_index(const FmuModelInfo *info, const char *category) {
    for (size_t k = 0; k < info->n_log_categories; k++)
        if (strcmp(info->log_categories[k], category) == 0) return (int)k;
    return -1;
}

static void vlog(FmuInstance *inst, FmuLogLevel level, const char *format, va_list args) {
    if (!inst->log_sink) return;
    const char *category = level_category(level);
    if (level > FMU_LOG_WARNING) {
        int k = category_index(inst->info, category);
        if (!inst->logging_on || k < 0 || !(inst->log_categories & (1u << k))) return;
    }
    char message[1024];
    int used = snprintf(message, sizeof message, "%s: ", inst->call ? inst->call : "FMU");
    if (used < 0 || (size_t)used >= sizeof message) used = 0;
    vsnprintf(message + used, sizeof message - (size_t)used, format, args);
    inst->log_sink(inst->log_env, inst->name, level, category, message);
}

void fmu_log(FmuInstance *inst, FmuLogLevel level, const char *format, ...) {
    va_list args;
    va_start(args, format);
    vlog(inst, level, format, args);
    va_end(args);
}

void fmu_log_error(FmuInstance *inst, const char *format, ...) {
    va_list args;
    va_start(args, format);
    vlog(inst, FMU_LOG_ERROR, format, args);
    va_end(args);
}

bool fmu_call_refused(FmuInstance *inst, unsigned mask, FmuInterfaceOnly only, const char *state_description) {
    if (only == FMU_ME_ONLY && inst->co_simulation)
        fmu_log(inst, FMU_LOG_ERROR, "not available: the instance was created for Co-Simulation");
    else if (only == FMU_CS_ONLY && !inst->co_simulation)
        fmu_log(inst, FMU_LOG_ERROR, "not available: the instance was created for Model Exchange");
    else if (!(inst->state & mask))
        fmu_log(inst, FMU_LOG_ERROR, "illegal call sequence: not allowed in %s", state_description);
    return false;
}

bool fmu_enable_log_category(FmuInstance *inst, const char *category, bool on) {
    int k = category_index(inst->info, category);
    if (k < 0) return false;
    if (on) inst->log_categories |= 1u << k;
    else inst->log_categories &= ~(1u << k);
    return true;
}

static void set_start_values(FmuInstance *inst) {
    const FmuModelInfo *info = inst->info;
    for (size_t k = 0; k < info->n_variables; k++) {
        const FmuVariable *v = &info->variables[k];
        switch (v->type) {
        case FMU_REAL: inst->values.real[v->vr] = v->start; break;
        case FMU_INTEGER: inst->values.integer[v->vr] = (int)v->start; break;
        case FMU_BOOLEAN: inst->values.boolean[v->vr] = v->start != 0.0; break;
        }
    }
}

void fmu_forget_integration(FmuInstance *inst) {
    const OdeCarry nothing = {0.0, 0.0, 0u, 0u};
    inst->ode_carry = nothing;
    inst->stiffness_warned = false;
    if (inst->explicit_ode) ode_explicit_forget(inst->explicit_ode);
}

void fmu_instance_reset(FmuInstance *inst) {
    set_start_values(inst);
    memset(inst->workspace, 0, model_workspace_size);
    inst->state = FMU_INSTANTIATED;
    inst->time = inst->start_time = inst->stop_time = 0.0;
    inst->stop_time_defined = inst->tolerance_defined = false;
    inst->tolerance = 0.0;
    inst->parameters_dirty = true;
    inst->computed = FMU_COMPUTED_NOTHING;
    inst->last_successful_time = 0.0;
    fmu_forget_integration(inst);
}

static void *allocate(FmuInstance *inst, size_t count, size_t size) {
    /* the FMI allocators may refuse a zero-sized request */
    return inst->allocator.allocate(count ? count : 1, size);
}

static bool ode_rhs(void *user, double t, const double *x, double *dx);
static bool ode_jacobian(void *user, double t, const double *x, double *J);

/* the Reals at value references vr[0 .. n_states), if they follow each other, else NULL */
static double *consecutive_block(FmuInstance *inst, const unsigned *vr) {
    const size_t n = inst->info->n_states;
    bool consecutive = n > 0;
    for (size_t i = 1; i < n; i++) consecutive &= vr[i] == vr[0] + i;
    return consecutive ? inst->values.real + vr[0] : NULL;
}

FmuInstance *fmu_instance_new(const char *name, bool co_simulation, FmuAllocator allocator,
                              FmuLogSink sink, void *env, bool logging_on) {
    const FmuModelInfo *info = &fmu_model_info;
    if (model_state_count > FMU_MAX_MODEL_STATE) return NULL;
    FmuInstance *inst = allocator.allocate(1, sizeof *inst);
    if (!inst) return NULL;
    inst->info = info;
    inst->allocator = allocator;
    inst->co_simulation = co_simulation;
    inst->log_sink = sink;
    inst->log_env = env;
    inst->logging_on = logging_on;
    /* every declared category is on until the importer chooses (FMI 2.0, 2.1.5) */
    inst->log_categories = info->n_log_categories >= 32 ? ~0u : (1u << info->n_log_categories) - 1u;

    size_t name_length = strlen(name);
    inst->name = allocate(inst, name_length + 1, 1);
    inst->values.real = allocate(inst, info->n_real, sizeof(double));
    inst->values.integer = allocate(inst, info->n_integer, sizeof(int));
    inst->values.boolean = allocate(inst, info->n_boolean, sizeof(int));
    inst->workspace = allocate(inst, model_workspace_size, 1);
    inst->ode_x = allocate(inst, info->n_states, sizeof(double));
    inst->ode_atol = allocate(inst, info->n_states, sizeof(double));
    inst->seed = allocate(inst, info->n_real, sizeof(double));
    inst->tangent = allocate(inst, info->n_real, sizeof(double));
    bool ok = inst->name && inst->values.real && inst->values.integer && inst->values.boolean &&
              inst->workspace && inst->ode_x && inst->ode_atol && inst->seed && inst->tangent;
    if (ok && co_simulation && info->n_states > 0) {
        inst->explicit_ode = ode_explicit_new(info->n_states, ode_rhs, inst);
        ok = inst->explicit_ode != NULL;
        if (ok && ode_cvode_available()) {
            inst->cvode = ode_cvode_new(info->n_states, ode_rhs,
                                        info->provides_directional_derivative ? ode_jacobian : NULL, inst);
            ok = inst->cvode != NULL;
        }
    }
    if (!ok) {
        fmu_instance_free(inst);
        return NULL;
    }
    memcpy(inst->name, name, name_length + 1);
    inst->state_block = consecutive_block(inst, info->state_vr);
    fmu_instance_reset(inst);
    return inst;
}

void fmu_instance_free(FmuInstance *inst) {
    if (!inst) return;
    void (*release)(void *) = inst->allocator.release;
    ode_explicit_free(inst->explicit_ode);
    ode_cvode_free(inst->cvode);
    release(inst->tangent);
    release(inst->seed);
    release(inst->ode_atol);
    release(inst->ode_x);
    release(inst->workspace);
    release(inst->values.boolean);
    release(inst->values.integer);
    release(inst->values.real);
    release(inst->name);
    release(inst);
}

const FmuVariable *fmu_variable(const FmuInstance *inst, FmuType type, unsigned vr) {
    /* codegen sorts the table by type, then value reference */
    const FmuModelInfo *info = inst->info;
    switch (type) {
    case FMU_REAL: return vr < info->n_real ? &info->variables[vr] : NULL;
    case FMU_INTEGER: return vr < info->n_integer ? &info->variables[info->n_real + vr] : NULL;
    case FMU_BOOLEAN:
        return vr < info->n_boolean ? &info->variables[info->n_real + info->n_integer + vr] : NULL;
    }
    return NULL;
}

void fmu_touch(FmuInstance *inst, const FmuVariable *v) {
    const FmuModelInfo *info = inst->info;
    if (v->causality == FMU_PARAMETER) inst->parameters_dirty = true;
    inst->computed = FMU_COMPUTED_NOTHING;
    /* before initialization a state and its start parameter are one value */
    if (v->type == FMU_REAL && info->state_start_vr != NULL &&
        (inst->state & (FMU_INSTANTIATED | FMU_INITIALIZATION_MODE))) {
        for (size_t i = 0; i < info->n_states; i++) {
            if (v->vr == info->state_vr[i]) {
                inst->values.real[info->state_start_vr[i]] = inst->values.real[v->vr];
                inst->parameters_dirty = true;
            } else if (v->vr == info->state_start_vr[i]) {
                inst->values.real[info->state_vr[i]] = inst->values.real[v->vr];
            }
        }
    }
    /* the right-hand side has changed: the last stage of the last step is stale */
    if (inst->explicit_ode) ode_explicit_forget(inst->explicit_ode);
}

/* The `integrator` parameter names an integrator this binary has (where it matters: in
 * Co-Simulation with continuous states). */
static bool integrator_valid(FmuInstance *inst) {
    if (inst->info->integrator_vr < 0) return true;
    const int integrator = inst->values.integer[inst->info->integrator_vr];
    if (integrator != FMU_INTEGRATOR_EXPLICIT && integrator != FMU_INTEGRATOR_CVODE) {
        fmu_log(inst, FMU_LOG_ERROR, "parameter integrator = %d is invalid: it must be 1 (explicit, "
                "Dormand-Prince 5(4)) or 2 (cvode, SUNDIALS CVODE with BDF)", integrator);
        return false;
    }
    if (integrator == FMU_INTEGRATOR_CVODE && inst->co_simulation && inst->info->n_states > 0 && !inst->cvode) {
        fmu_log(inst, FMU_LOG_ERROR, "parameter integrator = 2 (cvode) is not available: this binary was built "
                "without SUNDIALS (from the FMU's sources); use integrator = 1 (explicit)");
        return false;
    }
    return true;
}

/* Validate changed parameters and let the model derive what it needs from them. */
static bool apply_parameters(FmuInstance *inst) {
    if (!inst->parameters_dirty) return true;
    /* both checks run, so that every invalid parameter is reported */
    const bool integrator_ok = integrator_valid(inst);
    if (!model_apply_parameters(inst->workspace, &inst->values, inst) || !integrator_ok) return false;
    inst->parameters_dirty = false;
    inst->computed = FMU_COMPUTED_NOTHING;
    return true;
}

static bool update(FmuInstance *inst, FmuComputed wanted) {
    if (!apply_parameters(inst)) return false;
    if (inst->computed < wanted) {
        if (!model_calculate(inst->workspace, &inst->values, wanted == FMU_COMPUTED_ALL, inst)) return false;
        inst->computed = wanted;
    }
    return true;
}

bool fmu_update(FmuInstance *inst) { return update(inst, FMU_COMPUTED_ALL); }


double fmu_relative_tolerance(const FmuInstance *inst) {
    if (inst->tolerance_defined) return inst->tolerance;
    if (inst->info->tolerance_vr >= 0) return inst->values.real[inst->info->tolerance_vr];
    return DEFAULT_RELATIVE_TOLERANCE;
}

/* the integrators' right-hand side: the model's derivatives at state x, straight from the
 * model (the parameters were applied when the step began) */
static bool ode_rhs(void *user, double t, const double *x, double *dx) {
    FmuInstance *inst = user;
    (void)t;
    return model_derivatives(inst->workspace, &inst->values, x, dx, inst);
}

bool fmu_directional_derivative(FmuInstance *inst, const double *seed, double *tangent, bool outputs) {
    const FmuModelInfo *info = inst->info;
    if (!update(inst, outputs ? FMU_COMPUTED_ALL : FMU_COMPUTED_DERIVATIVES)) return false;
    memcpy(tangent, seed, info->n_real * sizeof *tangent);
    if (!model_directional_derivative(inst->workspace, &inst->values, seed, tangent, outputs, inst)) return false;
    for (size_t k = 0; k < info->n_real; k++) {
        if (!isfinite(tangent[k])) {
            fmu_log(inst, FMU_LOG_ERROR, "the directional derivative of %s is not finite (%g)",
                    info->variables[k].name, tangent[k]);
            return false;
        }
    }
    return true;
}

/* the Jacobian for CVODE, column by column from the model's directional derivatives */
static bool ode_jacobian(void *user, double t, const double *x, double *J) {
    FmuInstance *inst = user;
    const FmuModelInfo *info = inst->info;
    const size_t n = info->n_states;
    (void)t;
    for (size_t i = 0; i < n; i++) inst->values.real[info->state_vr[i]] = x[i];
    inst->computed = FMU_COMPUTED_NOTHING;
    memset(inst->seed, 0, info->n_real * sizeof *inst->seed);
    for (size_t j = 0; j < n; j++) {
        inst->seed[info->state_vr[j]] = 1.0;
        if (!fmu_directional_derivative(inst, inst->seed, inst->tangent, false)) return false;
        inst->seed[info->state_vr[j]] = 0.0;
        for (size_t i = 0; i < n; i++) J[j * n + i] = inst->tangent[info->derivative_vr[i]];
    }
    return true;
}

bool fmu_setup_experiment(FmuInstance *inst, bool tolerance_defined, double tolerance, double start_time,
                          bool stop_time_defined, double stop_time) {
    if (!isfinite(start_time)) {
        fmu_log(inst, FMU_LOG_ERROR, "startTime = %g is not finite", start_time);
        return false;
    }
    if (stop_time_defined && (!isfinite(stop_time) || stop_time < start_time)) {
        fmu_log(inst, FMU_LOG_ERROR, "stopTime = %g must be finite and >= startTime = %g", stop_time, start_time);
        return false;
    }
    if (tolerance_defined && !(tolerance > 0.0 && tolerance < 1.0)) {
        fmu_log(inst, FMU_LOG_ERROR, "tolerance = %g must lie in (0, 1)", tolerance);
        return false;
    }
    inst->tolerance_defined = tolerance_defined;
    inst->tolerance = tolerance;
    inst->start_time = inst->time = start_time;
    inst->stop_time_defined = stop_time_defined;
    inst->stop_time = stop_time;
    return true;
}

bool fmu_set_time(FmuInstance *inst, double time) {
    if (!isfinite(time)) {
        fmu_log(inst, FMU_LOG_ERROR, "time = %g is not finite", time);
        return false;
    }
    inst->time = time;
    inst->computed = FMU_COMPUTED_NOTHING;
    return true;
}

bool fmu_state_array_refused(FmuInstance *inst, const void *array, size_t n, const char *what) {
    if (n != inst->info->n_states)
        fmu_log(inst, FMU_LOG_ERROR, "%s has %zu elements, this model has %zu continuous states", what, n,
                inst->info->n_states);
    else if (n > 0 && !array)
        fmu_log(inst, FMU_LOG_ERROR, "%s is NULL", what);
    return false;
}

bool fmu_refuse_non_finite_state(FmuInstance *inst, const double *x) {
    const FmuModelInfo *info = inst->info;
    size_t i = 0;
    while (isfinite(x[i])) i++;
    fmu_log(inst, FMU_LOG_ERROR, "state %s = %g refused: states must be finite", info->variables[info->state_vr[i]].name,
            x[i]);
    return false;
}

void fmu_store_states(FmuInstance *inst, const double *x) {
    for (size_t i = 0; i < inst->info->n_states; i++) inst->values.real[inst->info->state_vr[i]] = x[i];
    inst->computed = FMU_COMPUTED_NOTHING;
}

bool fmu_get_derivatives(FmuInstance *inst, double *dx) {
    const FmuModelInfo *info = inst->info;
    const size_t n = info->n_states;
    double *real = inst->values.real;
    if (inst->computed >= FMU_COMPUTED_DERIVATIVES) {
        for (size_t i = 0; i < n; i++) dx[i] = real[info->derivative_vr[i]];
        return true;
    }
    if (inst->parameters_dirty && !apply_parameters(inst)) return false;
    /* straight from the model into dx, as the integrators ask. Not kept in the value table: an
     * integrator sets new states next, and a read of der(...) computes them there (fmu_update) */
    const double *x = inst->state_block;
    if (!x) {
        for (size_t i = 0; i < n; i++) inst->ode_x[i] = real[info->state_vr[i]];
        x = inst->ode_x;
    }
    return model_derivatives(inst->workspace, &inst->values, x, dx, inst);
}

bool fmu_get_continuous_states(FmuInstance *inst, double *x, size_t n, const char *what) {
    if (!fmu_state_array_valid(inst, x, n, what)) return false;
    for (size_t i = 0; i < n; i++) x[i] = inst->values.real[inst->info->state_vr[i]];
    return true;
}

bool fmu_get_state_nominals(FmuInstance *inst, double *x, size_t n, const char *what) {
    if (!fmu_state_array_valid(inst, x, n, what)) return false;
    for (size_t i = 0; i < n; i++) x[i] = inst->info->state_nominal[i];
    return true;
}

bool fmu_step_arguments_valid(FmuInstance *inst, double t, double h) {
    /* the master's time must be ours, up to rounding of its own accumulation */
    const double slack = 1e-9 * fmax(1.0, fabs(inst->time));
    if (!isfinite(t) || fabs(t - inst->time) > slack) {
        fmu_log(inst, FMU_LOG_ERROR, "currentCommunicationPoint = %.17g does not match the FMU's time %.17g", t,
                inst->time);
        return false;
    }
    if (!(h > 0.0) || !isfinite(h)) {
        fmu_log(inst, FMU_LOG_ERROR, "communicationStepSize = %g must be finite and > 0", h);
        return false;
    }
    /* the end of the step must be a later finite time: t + h can overflow, or round to t */
    if (!isfinite(t + h) || !(t + h > t)) {
        fmu_log(inst, FMU_LOG_ERROR, "communicationStepSize = %g from t = %.17g: the end of the step, %.17g, is not "
                "a later finite time", h, t, t + h);
        return false;
    }
    if (inst->stop_time_defined && t + h > inst->stop_time + slack) {
        fmu_log(inst, FMU_LOG_ERROR, "step to t = %.17g goes past stopTime = %.17g", t + h, inst->stop_time);
        return false;
    }
    return true;
}

/* Integrate the continuous states over [time, time + h] with the chosen integrator. */
static FmuAdvance integrate(FmuInstance *inst, double h) {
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
    inst->computed = FMU_COMPUTED_NOTHING;
    const bool ok = cvode ? ode_cvode_integrate(inst->cvode, &inst->ode_carry, t0, t1, inst->ode_x, rtol,
                                                inst->ode_atol, &outcome)
                          : ode_explicit_integrate(inst->explicit_ode, &inst->ode_carry, t0, t1, inst->ode_x,
                                                   rtol, inst->ode_atol, &outcome);
    /* the states of the value table: the end of the step, or its start when it failed (x is
     * then untouched; CVODE's Jacobian has evaluated the model through the table meanwhile) */
    for (size_t i = 0; i < info->n_states; i++) inst->values.real[info->state_vr[i]] = inst->ode_x[i];
    inst->computed = FMU_COMPUTED_NOTHING;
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

FmuAdvance fmu_advance(FmuInstance *inst, double h) {
    FmuAdvance result = FMU_ADVANCED;
    /* a model with hidden state decides its discrete behaviour from the values at the
     * start of the step; a purely continuous one needs no more than its parameters */
    if (!(model_state_count > 0 ? fmu_update(inst) : apply_parameters(inst))) return FMU_ADVANCE_FAILED;
    if (inst->info->n_states > 0) {
        result = integrate(inst, h);
        if (result == FMU_ADVANCE_FAILED) return result;
    }
    if (model_state_count > 0) {
        if (!model_step(inst->workspace, &inst->values, inst->time, h, inst)) return FMU_ADVANCE_FAILED;
        inst->computed = FMU_COMPUTED_NOTHING;
    }
    inst->time += h;
    inst->last_successful_time = inst->time;
    /* outputs are computed when read (fmu_update), not here: a master that reads a few
     * of them per step pays for those only */
    return result;
}
