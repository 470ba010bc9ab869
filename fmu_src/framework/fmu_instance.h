/* The FMI-version-independent part of an FMU instance: value storage, the life-cycle
 * state, lazy evaluation of the model, logging and the Co-Simulation step.
 * The FMI 2.0 and FMI 3.0 layers (fmi2/, fmi3/) map their APIs onto these functions. */
#ifndef FMU_INSTANCE_H
#define FMU_INSTANCE_H

#include <stdbool.h>
#include <stddef.h>

#include "fmu_model.h"
#include "ode_cvode.h"
#include "ode_explicit.h"

/* life-cycle states, as bits so that each API function lists where it may be called */
typedef enum {
    FMU_INSTANTIATED = 1u << 0,
    FMU_INITIALIZATION_MODE = 1u << 1,
    FMU_EVENT_MODE = 1u << 2,
    FMU_CONTINUOUS_TIME_MODE = 1u << 3,
    FMU_STEP_COMPLETE = 1u << 4,
    FMU_STEP_FAILED = 1u << 5,
    FMU_STEP_CANCELED = 1u << 6,
    FMU_TERMINATED = 1u << 7,
    FMU_ERROR = 1u << 8,
    FMU_FATAL = 1u << 9
} FmuState;

/* each level but the first two has its log category (fmu_instance.c) */
typedef enum { FMU_LOG_ERROR, FMU_LOG_WARNING, FMU_LOG_EVENT, FMU_LOG_CALL, FMU_LOG_INTEGRATOR } FmuLogLevel;

/* delivers one formatted message to the importer */
typedef void (*FmuLogSink)(void *env, const char *instance_name, FmuLogLevel level,
                           const char *category, const char *message);

typedef struct {
    void *(*allocate)(size_t count, size_t size);   /* zero-initialized, like calloc */
    void (*release)(void *memory);
} FmuAllocator;

/* how much of the calculated variables is up to date */
typedef enum { FMU_COMPUTED_NOTHING, FMU_COMPUTED_DERIVATIVES, FMU_COMPUTED_ALL } FmuComputed;

struct FmuInstance {
    const FmuModelInfo *info;
    char *name;
    bool co_simulation;
    bool co_simulation_event_mode; /* FMI 3.0 Co-Simulation with eventModeUsed: event mode is one of its states */
    FmuState state;
    FmuValues values;
    void *workspace;

    double time, start_time, stop_time;
    bool stop_time_defined;
    bool tolerance_defined;
    double tolerance;

    bool parameters_dirty;   /* parameters changed since model_apply_parameters */
    FmuComputed computed;    /* what model_calculate has computed since the values last changed */

    const char *call;        /* API function being executed, prefixes every message */
    FmuLogSink log_sink;
    void *log_env;
    bool logging_on;
    unsigned log_categories; /* bit k: info->log_categories[k] is enabled */

    FmuAllocator allocator;
    /* Co-Simulation with continuous states only: the integrators (CVODE where compiled in),
     * what they carry across steps, and whether the stiffness warning has been given */
    OdeExplicit *explicit_ode;
    OdeCvode *cvode;
    OdeCarry ode_carry;
    bool stiffness_warned;
    double *ode_x, *ode_atol;   /* one per continuous state; ode_x also serves fmu_get_derivatives */
    double *state_block;     /* the states inside values.real when their value references are
                              * consecutive (the hot calls then skip the index table), else NULL */
    double *seed, *tangent;  /* work arrays of directional derivatives, one entry per Real */
    double last_successful_time;
};

/* NULL when memory cannot be had (the caller logs). */
FmuInstance *fmu_instance_new(const char *name, bool co_simulation, FmuAllocator allocator,
                              FmuLogSink sink, void *env, bool logging_on);
void fmu_instance_free(FmuInstance *instance);

/* Drop what the integrators carry from step to step (after a reset, or when the FMU state
 * it belonged to is replaced). */
void fmu_forget_integration(FmuInstance *instance);

/* Back to the state right after instantiation: start values, no experiment. */
void fmu_instance_reset(FmuInstance *instance);

/* Log through the sink, prefixed with instance->call. Errors and warnings are always
 * delivered; events and calls only when logging is on and their category enabled. */
void fmu_log(FmuInstance *instance, FmuLogLevel level, const char *format, ...) FMU_PRINTF_FORMAT(3, 4);

/* Which interface type an API function belongs to. */
typedef enum { FMU_ANY_INTERFACE = 0, FMU_ME_ONLY = 1, FMU_CS_ONLY = 2 } FmuInterfaceOnly;

/* Log why instance->call may not be made now, and return false (fmu_call_allowed). */
bool fmu_call_refused(FmuInstance *instance, unsigned mask, FmuInterfaceOnly only, const char *state_description);

/* May instance->call be made now: is the instance of the function's interface type and
 * in one of the states of `mask`? If not, log why ("illegal call sequence: not allowed in
 * <describe(state)>", the layer's name for the current state) and return false. Inline:
 * every API call passes here, and an allowed call costs two tests. */
static inline bool fmu_call_allowed(FmuInstance *instance, unsigned mask, FmuInterfaceOnly only,
                                    const char *(*describe)(FmuState state)) {
    const bool interface_ok = only == FMU_ANY_INTERFACE || (only == FMU_CS_ONLY) == instance->co_simulation;
    if (interface_ok && (instance->state & mask)) return true;
    return fmu_call_refused(instance, mask, only, describe(instance->state));
}

/* Enable a category by name; false when the model does not declare it. */
bool fmu_enable_log_category(FmuInstance *instance, const char *category, bool on);

/* The variable of that type and value reference, or NULL. */
const FmuVariable *fmu_variable(const FmuInstance *instance, FmuType type, unsigned vr);

/* Record that a variable was written, so that dependent values are recomputed. */
void fmu_touch(FmuInstance *instance, const FmuVariable *variable);

/* Bring every calculated variable up to date (applying changed parameters first). */
bool fmu_update(FmuInstance *instance);


/* Record the experiment (fmi2SetupExperiment, fmi3EnterInitializationMode); refuses, and
 * logs, a non-finite start, a stop before the start and a tolerance outside (0, 1). */
bool fmu_setup_experiment(FmuInstance *instance, bool tolerance_defined, double tolerance, double start_time,
                          bool stop_time_defined, double stop_time);

/* ---- Model Exchange: time and the continuous-state vectors, checked for both FMI layers ---- */

/* Set the time; refuses (and logs) a non-finite one. */
bool fmu_set_time(FmuInstance *instance, double time);

/* Log why `array` (named `what` in messages) is not a state-sized argument, and return
 * false (fmu_state_array_valid). */
bool fmu_state_array_refused(FmuInstance *instance, const void *array, size_t n, const char *what);

/* Is `array` (named `what` in messages) a state-sized argument: n equal to the number of
 * continuous states and not NULL? Inline, as it guards the integrators' hot calls. */
static inline bool fmu_state_array_valid(FmuInstance *instance, const void *array, size_t n, const char *what) {
    if (n == instance->info->n_states && (array || n == 0)) return true;
    return fmu_state_array_refused(instance, array, n, what);
}

/* Out-of-line parts of fmu_set_continuous_states: the refusal of a non-finite state
 * (logged), the states stored through the index table. */
bool fmu_refuse_non_finite_state(FmuInstance *instance, const double *x);
void fmu_store_states(FmuInstance *instance, const double *x);

/* Set the continuous states; refuses a wrong size, NULL or a non-finite element, naming it.
 * Inline: with fmu_get_derivatives the hot pair of every Model Exchange integrator. */
static inline bool fmu_set_continuous_states(FmuInstance *instance, const double *x, size_t n, const char *what) {
    if (!fmu_state_array_valid(instance, x, n, what)) return false;
    /* all checked before any is written: a refused call changes nothing. x * 0 is 0 for
     * finite x and NaN for inf or NaN, so one sum tells whether all are finite */
    double probe = 0.0;
    for (size_t i = 0; i < n; i++) probe += x[i] * 0.0;
    if (probe != 0.0) return fmu_refuse_non_finite_state(instance, x);
    if (!instance->state_block) {
        fmu_store_states(instance, x);
        return true;
    }
    for (size_t i = 0; i < n; i++) instance->state_block[i] = x[i];
    instance->computed = FMU_COMPUTED_NOTHING;
    return true;
}

/* The state derivatives into dx (one per continuous state: check it with
 * fmu_state_array_valid): those of the value table when they are up to date, else computed
 * by the model; false (logged) when they cannot be computed. */
bool fmu_get_derivatives(FmuInstance *instance, double *dx);

/* Copy the continuous states or their nominal values into x. */
bool fmu_get_continuous_states(FmuInstance *instance, double *x, size_t n, const char *what);
bool fmu_get_state_nominals(FmuInstance *instance, double *x, size_t n, const char *what);

/* Co-Simulation: may a step from communication point t with size h be taken? Logs why
 * not: t must be the instance's time (up to the master's rounding), h finite and > 0,
 * t + h a later finite time, within a defined stop time. Changes nothing. */
bool fmu_step_arguments_valid(FmuInstance *instance, double t, double h);

/* The values of the `integrator` parameter (FmuModelInfo.integrator_vr). */
typedef enum { FMU_INTEGRATOR_EXPLICIT = 1, FMU_INTEGRATOR_CVODE = 2 } FmuIntegrator;

typedef enum { FMU_ADVANCE_FAILED, FMU_ADVANCED, FMU_ADVANCED_WITH_WARNING } FmuAdvance;

/* Co-Simulation: advance from instance->time by h, integrating continuous states with the
 * integrator the `integrator` parameter selects. A step that succeeded but logged a
 * warning (the explicit integrator found the problem stiff) says so. */
FmuAdvance fmu_advance(FmuInstance *instance, double h);

/* Directional derivative of the calculated Reals along seed (one entry per Real vr,
 * non-zero only at continuous states and inputs) into tangent (one entry per Real vr;
 * states and inputs receive their seed); without outputs, only the derivatives'. */
bool fmu_directional_derivative(FmuInstance *instance, const double *seed, double *tangent, bool outputs);

/* The relative tolerance in force: the importer's if it gave one, else `rtol`. */
double fmu_relative_tolerance(const FmuInstance *instance);

#endif
