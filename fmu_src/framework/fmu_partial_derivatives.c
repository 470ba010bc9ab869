/* Partial derivatives of the calculated Reals with respect to the continuous states and
 * the inputs, from the model's forward tangents: directional (J seed) and adjoint
 * (seed^T J, one tangent per known). */
#include <math.h>
#include <string.h>

#include "fmu_core.h"

bool fmu_directional_derivative(FmuInstance *inst, const double *seed, double *tangent, bool outputs) {
    const FmuModelInfo *info = inst->info;
    if (!fmu_update_to(inst, outputs ? FMU_COMPUTED_ALL : FMU_COMPUTED_DERIVATIVES)) return false;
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

bool fmu_is_known(const FmuInstance *inst, const FmuVariable *v) {
    if (v->type != FMU_REAL) return false;
    if (v->causality == FMU_INPUT) return true;
    for (size_t i = 0; i < inst->info->n_states; i++)
        if (inst->info->state_vr[i] == v->vr) return true;
    return false;
}

FmuStatus fmu_directional(FmuInstance *inst, const unsigned unknown[], size_t n_unknown, const unsigned known[],
                          size_t n_known, const double seed[], double sensitivity[]) {
    memset(inst->seed, 0, inst->info->n_real * sizeof *inst->seed);
    for (size_t k = 0; k < n_known; k++) inst->seed[known[k]] += seed[k];
    if (!fmu_directional_derivative(inst, inst->seed, inst->tangent, true)) return fmu_model_failed(inst);
    for (size_t i = 0; i < n_unknown; i++) sensitivity[i] = inst->tangent[unknown[i]];
    return FMU_OK;
}

FmuStatus fmu_adjoint(FmuInstance *inst, const unsigned unknown[], size_t n_unknown, const unsigned known[],
                      size_t n_known, const double seed[], double sensitivity[]) {
    memset(inst->seed, 0, inst->info->n_real * sizeof *inst->seed);
    for (size_t k = 0; k < n_known; k++) {
        inst->seed[known[k]] = 1.0;
        const bool ok = fmu_directional_derivative(inst, inst->seed, inst->tangent, true);
        inst->seed[known[k]] = 0.0;
        if (!ok) return fmu_model_failed(inst);
        double sum = 0.0;
        for (size_t i = 0; i < n_unknown; i++) sum += seed[i] * inst->tangent[unknown[i]];
        if (!isfinite(sum)) {   /* finite seeds whose products with the Jacobian overflow */
            fmu_log(inst, FMU_LOG_ERROR, "the adjoint derivative with respect to %s is not finite (%g)",
                    inst->info->variables[known[k]].name, sum);
            return fmu_model_failed(inst);
        }
        sensitivity[k] = sum;
    }
    return FMU_OK;
}
