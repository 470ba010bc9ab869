/* Default model hooks: a model writes the hooks it needs and leaves the rest to these.
 *
 * As with the capability macros of the Modelica Reference FMUs, the model says what it has,
 * then includes this header once, at the end of its C file:
 *
 *     #define FMU_MODEL_HAS_DERIVATIVES              (writes model_derivatives)
 *     #define FMU_MODEL_HAS_DIRECTIONAL_DERIVATIVE   (writes model_directional_derivative)
 *     #define FMU_MODEL_HAS_HIDDEN_STATE             (writes model_step, model_state_count,
 *                                                     model_get_state, model_set_state)
 *     #include "fmu_model_defaults.h"
 *
 * and this header defines each hook of what it does not have, with the behaviour of a
 * model without it: no continuous states, no directional derivatives, nothing but its
 * variables to remember. A model that writes every hook itself need not include it.
 * model_workspace_size, model_apply_parameters and model_calculate are always the model's. */
#ifndef FMU_MODEL_DEFAULTS_H
#define FMU_MODEL_DEFAULTS_H

#include "fmu_model.h"

#ifndef FMU_MODEL_HAS_DERIVATIVES
/* without continuous states there is nothing to derive; a model that declares states in
 * its model description must write this hook */
bool model_derivatives(void *workspace, const FmuValues *values, const double *x, double *dx, FmuInstance *log) {
    (void)workspace;
    (void)values;
    (void)x;
    (void)dx;
    if (fmu_model_info.n_states == 0) return true;
    fmu_log_error(log, "the model has %zu continuous states but no model_derivatives", fmu_model_info.n_states);
    return false;
}
#endif

#ifndef FMU_MODEL_HAS_DIRECTIONAL_DERIVATIVE
/* never called: the framework asks only models whose description declares
 * providesDirectionalDerivative */
bool model_directional_derivative(void *workspace, const FmuValues *values, const double *seed, double *tangent,
                                  bool outputs, FmuInstance *log) {
    (void)workspace;
    (void)values;
    (void)seed;
    (void)tangent;
    (void)outputs;
    fmu_log_error(log, "directional derivatives are not provided by this model");
    return false;
}
#endif

#ifndef FMU_MODEL_HAS_HIDDEN_STATE
/* everything the model computes follows from its variables: nothing to commit at a step
 * (model_step is called only when model_state_count > 0), nothing more in an FMU state */
const size_t model_state_count = 0;

bool model_step(void *workspace, FmuValues *values, double t, double h, FmuInstance *log) {
    (void)workspace;
    (void)values;
    (void)t;
    (void)h;
    (void)log;
    return true;
}

void model_get_state(const void *workspace, double *state) {
    (void)workspace;
    (void)state;
}

bool model_set_state(void *workspace, const double *state, FmuInstance *log) {
    (void)workspace;
    (void)state;
    (void)log;
    return true;
}
#endif

#endif
