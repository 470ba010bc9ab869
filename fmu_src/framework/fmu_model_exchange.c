/* Model Exchange: the time and the continuous-state vectors an integrator outside the FMU
 * sets and reads, each checked for its size, NULL and finiteness. */
#include <math.h>
#include <string.h>

#include "fmu_model_exchange.h"

FmuStatus fmu_set_time(FmuInstance *inst, double time) {
    if (!isfinite(time)) {
        fmu_log(inst, FMU_LOG_ERROR, "time = %g is not finite", time);
        return FMU_FAILED;
    }
    inst->time = time;
    fmu_values_changed(inst, FMU_CHANGED_VALUES);
    return FMU_OK;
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
    fmu_values_changed(inst, FMU_CHANGED_VALUES);
}

bool fmu_get_derivatives(FmuInstance *inst, double *dx) {
    const FmuModelInfo *info = inst->info;
    const size_t n = info->n_states;
    double *real = inst->values.real;
    if (inst->computed >= FMU_COMPUTED_DERIVATIVES) {
        for (size_t i = 0; i < n; i++) dx[i] = real[info->derivative_vr[i]];
        return true;
    }
    if (inst->parameters_dirty && !fmu_apply_parameters(inst)) return false;
    /* straight from the model into dx, as the integrators ask. Not kept in the value table: an
     * integrator sets new states next, and a read of der(...) computes them there (fmu_update) */
    const double *x = inst->state_block;
    if (!x) {
        for (size_t i = 0; i < n; i++) inst->ode_x[i] = real[info->state_vr[i]];
        x = inst->ode_x;
    }
    return model_derivatives(inst->workspace, &inst->values, x, dx, inst);
}

FmuStatus fmu_get_continuous_states(FmuInstance *inst, double *x, size_t n, const char *what) {
    if (!fmu_state_array_valid(inst, x, n, what)) return FMU_FAILED;
    for (size_t i = 0; i < n; i++) x[i] = inst->values.real[inst->info->state_vr[i]];
    return FMU_OK;
}

FmuStatus fmu_get_state_nominals(FmuInstance *inst, double *x, size_t n, const char *what) {
    if (!fmu_state_array_valid(inst, x, n, what)) return FMU_FAILED;
    for (size_t i = 0; i < n; i++) x[i] = inst->info->state_nominal[i];
    return FMU_OK;
}

FmuStatus fmu_completed_integrator_step(FmuInstance *inst, bool no_set_state_prior, void *enter_event_mode,
                                        void *terminate_simulation, size_t flag_size) {
    (void)no_set_state_prior;   /* nothing is kept for a later fmiXSetFMUState to need */
    if (!fmu_given(inst, enter_event_mode, "enterEventMode") ||
        !fmu_given(inst, terminate_simulation, "terminateSimulation"))
        return FMU_FAILED;
    memset(enter_event_mode, 0, flag_size);
    memset(terminate_simulation, 0, flag_size);
    return FMU_OK;
}

FmuStatus fmu_get_event_indicators(FmuInstance *inst, double *indicators, size_t n, const char *what) {
    (void)indicators;
    if (n == 0) return FMU_OK;
    fmu_log(inst, FMU_LOG_ERROR, "%s = %zu, but this model has no event indicators", what, n);
    return FMU_FAILED;
}
