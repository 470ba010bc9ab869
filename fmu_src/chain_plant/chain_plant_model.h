/* The model hooks of a chain plant (fmu_model.h), included once at the end of the plant's
 * <plant>_model.c after its variable table, `static const ChainPlant chain_plant`
 * (chain_plant.h): the hooks read the table as constants, so the hot path is compiled for
 * the plant. Everything a chain plant computes follows from its variables: no hidden
 * state, and the framework's model_step, model_state_count, model_get_state and
 * model_set_state. */
#ifndef CHAIN_PLANT_MODEL_H
#define CHAIN_PLANT_MODEL_H

#include "chain_plant.h"

const size_t model_workspace_size = sizeof(ChainWorkspace);

bool model_apply_parameters(void *workspace, const FmuValues *values, FmuInstance *log) {
    return chain_plant_apply_parameters(&chain_plant, workspace, values->real, log);
}

bool model_derivatives(void *workspace, const FmuValues *values, const double *x, double *dx, FmuInstance *log) {
    return chain_plant_derivatives(&chain_plant, workspace, values->real, x, dx, log);
}

bool model_calculate(void *workspace, FmuValues *values, bool outputs, FmuInstance *log) {
    return chain_plant_calculate(&chain_plant, workspace, values->real, outputs, log);
}

bool model_directional_derivative(void *workspace, const FmuValues *values, const double *seed,
                                  double *tangent, bool outputs, FmuInstance *log) {
    (void)log;
    chain_plant_directional_derivative(&chain_plant, workspace, values->real, seed, tangent, outputs);
    return true;
}

#define FMU_MODEL_HAS_DERIVATIVES
#define FMU_MODEL_HAS_DIRECTIONAL_DERIVATIVE
#include "fmu_model_defaults.h"

#endif
