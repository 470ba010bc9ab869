/* Co-Simulation: one communication step, its arguments checked, the continuous states
 * integrated inside the FMU (fmu_integration.c) and the model's discrete behaviour
 * committed. */
#include <math.h>

#include "fmu_core.h"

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

FmuAdvance fmu_advance(FmuInstance *inst, double h) {
    FmuAdvance result = FMU_ADVANCED;
    /* a model with hidden state decides its discrete behaviour from the values at the
     * start of the step; a purely continuous one needs no more than its parameters */
    if (!(model_state_count > 0 ? fmu_update(inst) : fmu_apply_parameters(inst))) return FMU_ADVANCE_FAILED;
    if (inst->info->n_states > 0) {
        result = fmu_integrate(inst, h);
        if (result == FMU_ADVANCE_FAILED) return result;
    }
    if (model_state_count > 0) {
        if (!model_step(inst->workspace, &inst->values, inst->time, h, inst)) return FMU_ADVANCE_FAILED;
        fmu_values_changed(inst, FMU_CHANGED_VALUES);
    }
    inst->time += h;
    inst->last_successful_time = inst->time;
    /* outputs are computed when read (fmu_update), not here: a master that reads a few
     * of them per step pays for those only */
    return result;
}

FmuStatus fmu_do_step(FmuInstance *inst, double t, double h) {
    if (!fmu_step_arguments_valid(inst, t, h)) return FMU_FAILED;
    inst->time = t;
    switch (fmu_advance(inst, h)) {
    case FMU_ADVANCED: return FMU_OK;
    case FMU_ADVANCED_WITH_WARNING: return FMU_WARNING;
    default: return fmu_model_failed(inst);
    }
}
