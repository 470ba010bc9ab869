/* The FMI-version-independent state of an FMU instance and the services the framework's
 * files give each other: the instance and its life-cycle state, logging, the call check,
 * the value table, the Model Exchange vectors, the Co-Simulation
 * step and its integrators. What an FMI call does is in fmu_core.h, which the FMI 2.0 and
 * FMI 3.0 layers (fmi2/, fmi3/) map their APIs onto; a model sees only fmu_model.h. */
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
    FMU_STEP_COMPLETE = 1u << 4,   /* FMI 3.0: step mode */
    FMU_STEP_FAILED = 1u << 5,
    FMU_STEP_CANCELED = 1u << 6,
    FMU_TERMINATED = 1u << 7,
    FMU_ERROR = 1u << 8,
    FMU_FATAL = 1u << 9
} FmuState;

/* each level but the first two has its log category (fmu_log.c) */
typedef enum { FMU_LOG_ERROR, FMU_LOG_WARNING, FMU_LOG_EVENT, FMU_LOG_CALL, FMU_LOG_INTEGRATOR } FmuLogLevel;

/* delivers one formatted message to the importer */
typedef void (*FmuLogSink)(void *env, const char *instance_name, FmuLogLevel level,
                           const char *category, const char *message);

typedef struct {
    void *(*allocate)(size_t count, size_t size);   /* zero-initialized, like calloc */
    void (*release)(void *memory);
} FmuAllocator;

/* The words in which an FMI version names what the core's messages speak of. */
typedef struct {
    const char *step_state;        /* FmuState FMU_STEP_COMPLETE */
    const char *error_state;       /* FmuState FMU_ERROR, with the calls that leave it */
    const char *fmu_state;         /* the FMU-state argument of the FMU-state calls */
    const char *can_get_and_set;   /* the capability flag of the FMU-state calls */
    bool names_state_not_settable; /* a variable that cannot be set: name the state ("in event mode"),
                                    * or not ("in this state", FMI 2.0) */
    unsigned life_cycle_states;    /* the FmuState bits of this version's state machines: an FMU state
                                    * that names another one is refused (FMI 3.0 has no step failed) */
} FmuApi;

/* how much of the calculated variables is up to date */
typedef enum { FMU_COMPUTED_NOTHING, FMU_COMPUTED_DERIVATIVES, FMU_COMPUTED_ALL } FmuComputed;

struct FmuInstance {
    const FmuModelInfo *info;
    const FmuApi *api;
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

    /* the cache of lazy evaluation: written by fmu_update.h and fmu_update.c only */
    bool parameters_dirty;   /* parameters changed since model_apply_parameters */
    FmuComputed computed;    /* what model_calculate has computed since the values last changed */

    const char *call;        /* API function being executed, prefixes every message */
    FmuLogSink log_sink;
    void *log_env;           /* the sink's environment: the instance's own copy */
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

/* ---- the instance (fmu_instance.c) ---- */

/* NULL when memory cannot be had (the caller logs). The sink's environment, env_size bytes
 * at env, is copied into the instance (the importer's may be temporary). */
FmuInstance *fmu_instance_new(const char *name, bool co_simulation, const FmuApi *api, FmuAllocator allocator,
                              FmuLogSink sink, const void *env, size_t env_size, bool logging_on);
void fmu_instance_free(FmuInstance *instance);

/* Back to the state right after instantiation: start values, no experiment. */
void fmu_instance_reset(FmuInstance *instance);

/* ---- logging (fmu_log.c) ---- */

/* Log through the sink, prefixed with instance->call. Errors and warnings are always
 * delivered; events and calls only when logging is on and their category enabled. */
void fmu_log(FmuInstance *instance, FmuLogLevel level, const char *format, ...) FMU_PRINTF_FORMAT(3, 4);

/* Enable a category by name; false when the model does not declare it. */
bool fmu_enable_log_category(FmuInstance *instance, const char *category, bool on);

/* ---- the call check (fmu_log.c) ---- */

/* Which interface type an API function belongs to. */
typedef enum { FMU_ANY_INTERFACE = 0, FMU_ME_ONLY = 1, FMU_CS_ONLY = 2 } FmuInterfaceOnly;

/* Log why instance->call may not be made now, and return false (fmu_call_allowed). */
bool fmu_call_refused(FmuInstance *instance, unsigned mask, FmuInterfaceOnly only);

/* May instance->call be made now: is the instance of the function's interface type and
 * in one of the states of `mask`? If not, log why ("illegal call sequence: not allowed in
 * <the state, in the FMI version's words>") and return false. Inline: every API call
 * passes here, and an allowed call costs two tests. */
static inline bool fmu_call_allowed(FmuInstance *instance, unsigned mask, FmuInterfaceOnly only) {
    const bool interface_ok = only == FMU_ANY_INTERFACE || (only == FMU_CS_ONLY) == instance->co_simulation;
    if (interface_ok && (instance->state & mask)) return true;
    return fmu_call_refused(instance, mask, only);
}

/* The state, in the words of the instance's FMI version. */
const char *fmu_state_name(const FmuInstance *instance, FmuState state);

/* ---- the value table (fmu_values.c) ---- */

/* The variable of that type and value reference, or NULL. */
const FmuVariable *fmu_variable(const FmuInstance *instance, FmuType type, unsigned vr);

/* Record that a variable was written, so that dependent values are recomputed. */
void fmu_touch(FmuInstance *instance, const FmuVariable *variable);

/* ---- Model Exchange: the state derivatives, for the integrators too
 * (fmu_model_exchange.c) ---- */

/* The state derivatives into dx (one per continuous state: check it with
 * fmu_state_array_valid, fmu_model_exchange.h): those of the value table when they are up to date, else computed
 * by the model; false (logged) when they cannot be computed. */
bool fmu_get_derivatives(FmuInstance *instance, double *dx);

/* ---- Co-Simulation: the step (fmu_co_simulation.c) and its integrators (fmu_integration.c) ---- */

/* The values of the `integrator` parameter (FmuModelInfo.integrator_vr). */
typedef enum { FMU_INTEGRATOR_EXPLICIT = 1, FMU_INTEGRATOR_CVODE = 2 } FmuIntegrator;

typedef enum { FMU_ADVANCE_FAILED, FMU_ADVANCED, FMU_ADVANCED_WITH_WARNING } FmuAdvance;

/* Co-Simulation: advance from instance->time by h, integrating continuous states with the
 * integrator the `integrator` parameter selects. A step that succeeded but logged a
 * warning (the explicit integrator found the problem stiff) says so. */
FmuAdvance fmu_advance(FmuInstance *instance, double h);

/* Create the integrators of a Co-Simulation instance with continuous states (CVODE where
 * this binary has it); false when memory cannot be had. */
bool fmu_integrators_new(FmuInstance *instance);
void fmu_integrators_free(FmuInstance *instance);

/* Drop what the integrators carry from step to step (after a reset, or when the FMU state
 * it belonged to is replaced). */
void fmu_forget_integration(FmuInstance *instance);

/* Integrate the continuous states over [time, time + h] with the chosen integrator; logs
 * the counters, a failure, and (once) the stiffness warning. */
FmuAdvance fmu_integrate(FmuInstance *instance, double h);

/* The relative tolerance in force: the importer's if it gave one, else `rtol`. */
double fmu_relative_tolerance(const FmuInstance *instance);

/* ---- partial derivatives (fmu_partial_derivatives.c) ---- */

/* Directional derivative of the calculated Reals along seed (one entry per Real vr,
 * non-zero only at continuous states and inputs) into tangent (one entry per Real vr;
 * states and inputs receive their seed); without outputs, only the derivatives'. */
bool fmu_directional_derivative(FmuInstance *instance, const double *seed, double *tangent, bool outputs);

#endif
