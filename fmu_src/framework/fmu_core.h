/* The FMI core: what each FMI call does, written once for the FMI 2.0 and FMI 3.0 layers.
 *
 * A layer (fmi2/fmi2_api.c, fmi3/fmi3_api.c) keeps only what is its own: the function
 * signatures, the masks of states in which FMI allows each call (the state machine is
 * data, checked by FMU_ENTER), the mapping of its types and value references onto the
 * value table, and its words (FmuApi). Each function here is then the body of a call:
 * it checks the call's arguments, logs why it refuses one, and returns an FmuStatus whose
 * values are those of fmi2Status and fmi3Status. Model Exchange's calls are in
 * fmu_model_exchange.h. A failure of the model itself (invalid parameters, a failed step)
 * moves the instance to the error state (fmu_model_failed). */
#ifndef FMU_CORE_H
#define FMU_CORE_H

#include <stdbool.h>
#include <stddef.h>

#include "fmu_instance.h"
#include "fmu_update.h"

/* the values of fmi2Status and fmi3Status (FMU_STATUS_MATCHES checks it) */
typedef enum { FMU_OK, FMU_WARNING, FMU_DISCARD, FMU_FAILED, FMU_FATAL_STATUS } FmuStatus;

#define FMU_STATUS_MATCHES(ok, warning, discard, error, fatal)                                     \
    typedef char fmu_status_values_match[(int)(ok) == (int)FMU_OK && (int)(warning) == (int)FMU_WARNING && \
                                         (int)(discard) == (int)FMU_DISCARD &&                       \
                                         (int)(error) == (int)FMU_FAILED &&                          \
                                         (int)(fatal) == (int)FMU_FATAL_STATUS ? 1 : -1]

/* Enter an API function: resolve the instance, name the call, check the state; return
 * `refused` from the caller when there is no instance or the call is not allowed now. */
#define FMU_ENTER(handle, function, mask, only, refused)                                           \
    FmuInstance *const inst = (FmuInstance *)(handle);                                             \
    if (!inst) return refused;                                                                     \
    inst->call = (function);                                                                       \
    if (!fmu_call_allowed(inst, mask, only)) return refused;

/* The statements of an API function that is one expression of the core, for a layer whose
 * status type is Status: enter (FMU_ENTER), then return the expression's status. The
 * function keeps its braces: `fmi2Status fmi2Reset(fmi2Component c) { CALL(...) }`. */
#define FMU_CALL(handle, function, mask, only, Status, expression)                                  \
    FMU_ENTER(handle, function, mask, only, (Status)FMU_FAILED) return (Status)(expression);

/* ---- refusals (fmu_log.c) ---- */

/* A failure of the model: the simulation cannot go on with this instance (error state). */
FmuStatus fmu_model_failed(FmuInstance *instance);

/* "not supported: <what>", FMU_FAILED. */
FmuStatus fmu_unsupported(FmuInstance *instance, const char *what);

/* An argument the call needs: true when it is there, else logs "<name> is NULL". */
bool fmu_given(FmuInstance *instance, const void *argument, const char *name);

/* ---- creation and destruction (fmu_instance.c) ---- */

/* Why an instance named `name` cannot be created for the token (`token_word` names it in
 * the message: GUID, instantiationToken), into why; NULL when it can. */
const char *fmu_instantiation_refused(const char *name, const char *token, const char *token_word, char *why,
                                      size_t why_size);

/* A new instance (fmu_instance_new), named `call` in its messages, with the "created"
 * message; NULL when memory cannot be had. */
FmuInstance *fmu_instantiate(const char *call, const char *name, bool co_simulation, bool event_mode_used,
                             const FmuApi *api, FmuAllocator allocator, FmuLogSink sink, const void *env,
                             size_t env_size, bool logging_on);

/* fmiXFreeInstance: free the instance (NULL is fine) unless it is in none of `mask`'s states. */
void fmu_free_instance(FmuInstance *instance, const char *call, unsigned mask);

/* fmiXSetDebugLogging: every category must be one of the model's (checked before anything
 * changes); no categories means all of them. */
FmuStatus fmu_set_debug_logging(FmuInstance *instance, bool logging_on, size_t n_categories,
                                const char *const categories[]);

/* ---- life cycle (fmu_life_cycle.c) ---- */

/* Record the experiment (fmi2SetupExperiment, fmi3EnterInitializationMode); refuses, and
 * logs, a non-finite start, a stop before the start and a tolerance outside (0, 1). */
FmuStatus fmu_setup_experiment(FmuInstance *instance, bool tolerance_defined, double tolerance, double start_time,
                               bool stop_time_defined, double stop_time);

FmuStatus fmu_enter_initialization_mode(FmuInstance *instance);

/* Every calculated variable up to date, then Co-Simulation goes on in step mode, Model
 * Exchange and Co-Simulation with event mode in event mode. */
FmuStatus fmu_exit_initialization_mode(FmuInstance *instance);

/* Event mode; refused for Co-Simulation without eventModeUsed. */
FmuStatus fmu_enter_event_mode(FmuInstance *instance);
FmuStatus fmu_enter_continuous_time_mode(FmuInstance *instance);
FmuStatus fmu_enter_step_mode(FmuInstance *instance);
FmuStatus fmu_terminate(FmuInstance *instance);
FmuStatus fmu_reset(FmuInstance *instance);

/* ---- values (fmu_values.c) ---- */

/* May variable v be written in the instance's current state? If not, log why (naming the
 * variable, its vr in the layer's numbering, causality and variability) and return false. */
bool fmu_settable(FmuInstance *instance, const FmuVariable *v, unsigned vr);

/* Is v (NULL: none) computed from others, so that a read must bring it up to date? */
bool fmu_is_calculated(const FmuVariable *v);

/* Before a read: when a calculated variable is read, bring every one up to date (in every
 * state: after fmiXTerminate the final values must be readable). When they cannot be
 * computed the read fails rather than hand out stale or non-finite numbers. */
FmuStatus fmu_ready_to_read(FmuInstance *instance, bool calculated_read);

/* A Real value for v, checked before anything is written: inputs and states must be finite
 * at once; parameters are judged as a whole when initialization ends, where their
 * relations are known. */
bool fmu_real_acceptable(FmuInstance *instance, const FmuVariable *v, double value);

/* Write one value of v (of that type) into the table. */
void fmu_write_real(FmuInstance *instance, const FmuVariable *v, double value);
void fmu_write_integer(FmuInstance *instance, const FmuVariable *v, int value);
void fmu_write_boolean(FmuInstance *instance, const FmuVariable *v, bool value);

/* After the writes of a set call: a tunable parameter changed after initialization takes
 * effect now. */
FmuStatus fmu_values_written(FmuInstance *instance);

/* ---- FMU state (fmu_snapshot.c; an fmiXFMUstate is an FmuSnapshot) ---- */

FmuStatus fmu_get_fmu_state(FmuInstance *instance, void **state);
FmuStatus fmu_set_fmu_state(FmuInstance *instance, const void *state);
FmuStatus fmu_free_fmu_state(FmuInstance *instance, void **state);
FmuStatus fmu_serialized_fmu_state_size(FmuInstance *instance, const void *state, size_t *size);
FmuStatus fmu_serialize_fmu_state(FmuInstance *instance, const void *state, unsigned char *bytes, size_t size);
FmuStatus fmu_deserialize_fmu_state(FmuInstance *instance, const unsigned char *bytes, size_t size, void **state);

/* ---- partial derivatives (fmu_partial_derivatives.c); arguments checked by the layer ---- */

/* Can v be a known of a partial derivative: a continuous state or an input? */
bool fmu_is_known(const FmuInstance *instance, const FmuVariable *v);

/* sensitivity[i] = sum_k d unknown[i] / d known[k] * seed[k], unknown[] and known[] Real vrs. */
FmuStatus fmu_directional(FmuInstance *instance, const unsigned unknown[], size_t n_unknown, const unsigned known[],
                          size_t n_known, const double seed[], double sensitivity[]);

/* sensitivity[k] = sum_i seed[i] * d unknown[i] / d known[k]: one column of the Jacobian per
 * known, from the same forward tangents as the directional derivative. */
FmuStatus fmu_adjoint(FmuInstance *instance, const unsigned unknown[], size_t n_unknown, const unsigned known[],
                      size_t n_known, const double seed[], double sensitivity[]);

/* ---- Model Exchange: fmu_model_exchange.h ---- */

/* ---- Co-Simulation (fmu_co_simulation.c) ---- */

/* May a step from communication point t with size h be taken? Logs why not: t must be the
 * instance's time (up to the master's rounding), h finite and > 0, t + h a later finite
 * time, within a defined stop time. Changes nothing. */
bool fmu_step_arguments_valid(FmuInstance *instance, double t, double h);

/* One communication step from t with size h, refused as fmu_step_arguments_valid says;
 * FMU_WARNING when the step succeeded with a warning; a failed step moves the instance to
 * the error state. */
FmuStatus fmu_do_step(FmuInstance *instance, double t, double h);

#endif
