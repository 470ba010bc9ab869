/* Model Exchange, for both FMI layers: the time and the continuous-state vectors an
 * integrator outside the FMU sets and reads, each checked for its size, NULL and
 * finiteness (fmu_model_exchange.c); the hot pair of every integrator inline here. */
#ifndef FMU_MODEL_EXCHANGE_H
#define FMU_MODEL_EXCHANGE_H

#include <stdbool.h>
#include <stddef.h>

#include "fmu_core.h"

/* Out-of-line parts of fmu_set_continuous_states (below): the refusal of a non-finite
 * state (logged), the states stored through the index table. */
bool fmu_refuse_non_finite_state(FmuInstance *instance, const double *x);
void fmu_store_states(FmuInstance *instance, const double *x);

/* Set the time; refuses (and logs) a non-finite one. */
FmuStatus fmu_set_time(FmuInstance *instance, double time);

/* Log why `array` (named `what` in messages) is not a state-sized argument, and return
 * false (fmu_state_array_valid). */
bool fmu_state_array_refused(FmuInstance *instance, const void *array, size_t n, const char *what);

/* Is `array` (named `what` in messages) a state-sized argument: n equal to the number of
 * continuous states and not NULL? Inline, as it guards the integrators' hot calls. */
static inline bool fmu_state_array_valid(FmuInstance *instance, const void *array, size_t n, const char *what) {
    if (n == instance->info->n_states && (array || n == 0)) return true;
    return fmu_state_array_refused(instance, array, n, what);
}

/* Set the continuous states; refuses a wrong size, NULL or a non-finite element, naming it.
 * Inline: with fmu_get_state_derivatives the hot pair of every Model Exchange integrator. */
static inline FmuStatus fmu_set_continuous_states(FmuInstance *instance, const double *x, size_t n,
                                                  const char *what) {
    if (!fmu_state_array_valid(instance, x, n, what)) return FMU_FAILED;
    /* all checked before any is written: a refused call changes nothing. x * 0 is 0 for
     * finite x and NaN for inf or NaN, so one sum tells whether all are finite */
    double probe = 0.0;
    for (size_t i = 0; i < n; i++) probe += x[i] * 0.0;
    if (probe != 0.0) {
        fmu_refuse_non_finite_state(instance, x);
        return FMU_FAILED;
    }
    if (!instance->state_block) {
        fmu_store_states(instance, x);
        return FMU_OK;
    }
    for (size_t i = 0; i < n; i++) instance->state_block[i] = x[i];
    fmu_values_changed(instance, FMU_CHANGED_VALUES);
    return FMU_OK;
}

/* The state derivatives into dx, n of them; a model that cannot compute them fails. */
static inline FmuStatus fmu_get_state_derivatives(FmuInstance *instance, double *dx, size_t n) {
    if (!fmu_state_array_valid(instance, dx, n, "derivatives")) return FMU_FAILED;
    return fmu_get_derivatives(instance, dx) ? FMU_OK : fmu_model_failed(instance);
}

/* Copy the continuous states or their nominal values into x. */
FmuStatus fmu_get_continuous_states(FmuInstance *instance, double *x, size_t n, const char *what);
FmuStatus fmu_get_state_nominals(FmuInstance *instance, double *x, size_t n, const char *what);

/* The end of an integrator step: no event to enter, never a request to stop. Both flags
 * (FMI Booleans of flag_size bytes, false when all bytes are zero: fmi2Boolean is an int,
 * fmi3Boolean a bool) must be given; they are cleared. */
FmuStatus fmu_completed_integrator_step(FmuInstance *instance, bool no_set_state_prior, void *enter_event_mode,
                                        void *terminate_simulation, size_t flag_size);

/* The models have no event indicators: only n = 0 (named `what`) is accepted, and nothing
 * is written into indicators. */
FmuStatus fmu_get_event_indicators(FmuInstance *instance, double *indicators, size_t n, const char *what);

#endif
