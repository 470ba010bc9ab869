/* Lazy evaluation and its cache rule: parameters are applied, and the calculated variables
 * computed, only when something needs them (fmu_update.c); every change of what they are
 * computed from says so through fmu_values_changed, the one place that invalidates. */
#ifndef FMU_UPDATE_H
#define FMU_UPDATE_H

#include <stdbool.h>

#include "fmu_instance.h"

/* What changed (fmu_values_changed). */
typedef enum {
    FMU_CHANGED_VALUES,     /* states, inputs, time or the model's workspace: what model_calculate reads */
    FMU_CHANGED_PARAMETERS  /* parameters too: model_apply_parameters must derive from them again */
} FmuChange;

/* The cache rule: after any change nothing computed stays valid, and after a change of
 * parameters they are applied again before the next computation. Inline: every set call
 * and the Model Exchange integrators' hot pair pass here. */
static inline void fmu_values_changed(FmuInstance *instance, FmuChange what) {
    if (what == FMU_CHANGED_PARAMETERS) instance->parameters_dirty = true;
    instance->computed = FMU_COMPUTED_NOTHING;
}

/* Validate changed parameters (and the integrator they choose) and let the model derive
 * what it needs from them; false, logged, when they are invalid. */
bool fmu_apply_parameters(FmuInstance *instance);

/* Bring the calculated variables up to date: all of them, or (FMU_COMPUTED_DERIVATIVES)
 * at least the state derivatives; applies changed parameters first. */
bool fmu_update_to(FmuInstance *instance, FmuComputed wanted);

/* Bring every calculated variable up to date. */
bool fmu_update(FmuInstance *instance);

#endif
