/* The value table: which variable a value reference names, who may write it when, what a
 * write or a read sets in motion. */
#include <math.h>

#include "fmu_core.h"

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
    fmu_values_changed(inst, v->causality == FMU_PARAMETER ? FMU_CHANGED_PARAMETERS : FMU_CHANGED_VALUES);
    /* before initialization a state and its start parameter are one value, except that a
     * non-finite start value stays in the parameter (ExitInitializationMode refuses it, naming
     * it): a state is never handed out non-finite */
    if (v->type == FMU_REAL && info->state_start_vr != NULL &&
        (inst->state & (FMU_INSTANTIATED | FMU_INITIALIZATION_MODE))) {
        for (size_t i = 0; i < info->n_states; i++) {
            if (v->vr == info->state_vr[i]) {
                inst->values.real[info->state_start_vr[i]] = inst->values.real[v->vr];
                fmu_values_changed(inst, FMU_CHANGED_PARAMETERS);
            } else if (v->vr == info->state_start_vr[i] && isfinite(inst->values.real[v->vr])) {
                inst->values.real[info->state_vr[i]] = inst->values.real[v->vr];
            }
        }
    }
    /* the right-hand side has changed: the last stage of the last step is stale */
    if (inst->explicit_ode) ode_explicit_forget(inst->explicit_ode);
}

static const char *causality_name(FmuCausality causality) {
    static const char *const names[] = {"parameter", "calculatedParameter", "input", "output",
                                        "local", "independent"};
    return names[causality];
}

static const char *variability_name(FmuVariability variability) {
    static const char *const names[] = {"constant", "fixed", "tunable", "discrete", "continuous"};
    return names[variability];
}

/* The rules of the FMI 2.0 (3.2.3, 4.2.4) and FMI 3.0 state tables. A parameter always
 * has a start value: codegen gives a parameter without `initial` FMI's default, exact. */
static bool may_write(const FmuInstance *inst, const FmuVariable *v) {
    const bool input = v->causality == FMU_INPUT;
    const bool has_start = v->initial == FMU_EXACT || v->initial == FMU_APPROX || input;
    if (v->variability == FMU_CONSTANT) return false;
    switch (inst->state) {
    case FMU_INSTANTIATED:
    case FMU_INITIALIZATION_MODE: return has_start;
    case FMU_EVENT_MODE:
    case FMU_STEP_COMPLETE: return input || (v->causality == FMU_PARAMETER && v->variability == FMU_TUNABLE);
    case FMU_CONTINUOUS_TIME_MODE: return input && v->variability == FMU_CONTINUOUS;
    default: return false;
    }
}

bool fmu_settable(FmuInstance *inst, const FmuVariable *v, unsigned vr) {
    if (may_write(inst, v)) return true;
    fmu_log(inst, FMU_LOG_ERROR, "variable %s (vr %u, causality %s, variability %s) cannot be set in %s", v->name,
            vr, causality_name(v->causality), variability_name(v->variability),
            inst->api->names_state_not_settable ? fmu_state_name(inst, inst->state) : "this state");
    return false;
}

bool fmu_is_calculated(const FmuVariable *v) {
    return v && (v->initial == FMU_CALCULATED || v->causality == FMU_CALCULATED_PARAMETER);
}

FmuStatus fmu_ready_to_read(FmuInstance *inst, bool calculated_read) {
    if (!calculated_read || fmu_update(inst)) return FMU_OK;
    return fmu_model_failed(inst);
}

bool fmu_real_acceptable(FmuInstance *inst, const FmuVariable *v, double value) {
    if (v->causality == FMU_PARAMETER || isfinite(value)) return true;
    fmu_log(inst, FMU_LOG_ERROR, "%s = %g refused: the value must be finite", v->name, value);
    return false;
}

void fmu_write_real(FmuInstance *inst, const FmuVariable *v, double value) {
    inst->values.real[v->vr] = value;
    fmu_touch(inst, v);
}

void fmu_write_integer(FmuInstance *inst, const FmuVariable *v, int value) {
    inst->values.integer[v->vr] = value;
    fmu_touch(inst, v);
}

void fmu_write_boolean(FmuInstance *inst, const FmuVariable *v, bool value) {
    inst->values.boolean[v->vr] = value ? 1 : 0;
    fmu_touch(inst, v);
}

FmuStatus fmu_values_written(FmuInstance *inst) {
    if ((inst->state & (FMU_EVENT_MODE | FMU_STEP_COMPLETE)) && inst->parameters_dirty && !fmu_update(inst))
        return fmu_model_failed(inst);
    return FMU_OK;
}
