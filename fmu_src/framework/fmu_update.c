/* Lazy evaluation: parameters are applied, and the calculated variables computed, only
 * when something needs them, and only as far as it needs (the state derivatives alone for
 * an integrator, every output for a read). */
#include "fmu_core.h"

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

bool fmu_apply_parameters(FmuInstance *inst) {
    if (!inst->parameters_dirty) return true;
    /* both checks run, so that every invalid parameter is reported */
    const bool integrator_ok = integrator_valid(inst);
    if (!model_apply_parameters(inst->workspace, &inst->values, inst) || !integrator_ok) return false;
    inst->parameters_dirty = false;
    fmu_values_changed(inst, FMU_CHANGED_VALUES);
    return true;
}

bool fmu_update_to(FmuInstance *inst, FmuComputed wanted) {
    if (!fmu_apply_parameters(inst)) return false;
    if (inst->computed < wanted) {
        if (!model_calculate(inst->workspace, &inst->values, wanted == FMU_COMPUTED_ALL, inst)) return false;
        inst->computed = wanted;
    }
    return true;
}

bool fmu_update(FmuInstance *inst) { return fmu_update_to(inst, FMU_COMPUTED_ALL); }
