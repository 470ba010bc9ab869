/* The FMI-version-independent part of an FMU instance: value storage, the life-cycle
 * state, lazy evaluation of the model, logging and the Co-Simulation step.
 * The FMI 2.0 layer (fmi2/) maps its API onto these functions. */
#ifndef FMU_INSTANCE_H
#define FMU_INSTANCE_H

#include <stdbool.h>
#include <stddef.h>

#include "fmu_model.h"
#include "ode_cvode.h"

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

typedef enum { FMU_LOG_ERROR, FMU_LOG_WARNING, FMU_LOG_EVENT, FMU_LOG_CALL } FmuLogLevel;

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
    OdeSolver *ode;          /* Co-Simulation with continuous states only */
    double *ode_x, *ode_atol;
    double *seed, *tangent;  /* work arrays of directional derivatives, one entry per Real */
    double last_successful_time;
};

/* NULL when memory cannot be had (the caller logs). */
FmuInstance *fmu_instance_new(const char *name, bool co_simulation, FmuAllocator allocator,
                              FmuLogSink sink, void *env, bool logging_on);
void fmu_instance_free(FmuInstance *instance);

/* Back to the state right after instantiation: start values, no experiment. */
void fmu_instance_reset(FmuInstance *instance);

/* Log through the sink, prefixed with instance->call. Errors and warnings are always
 * delivered; events and calls only when logging is on and their category enabled. */
void fmu_log(FmuInstance *instance, FmuLogLevel level, const char *format, ...) FMU_PRINTF_FORMAT(3, 4);

/* Which interface type an API function belongs to. */
typedef enum { FMU_ANY_INTERFACE = 0, FMU_ME_ONLY = 1, FMU_CS_ONLY = 2 } FmuInterfaceOnly;

/* May instance->call be made now: is the instance of the function's interface type and
 * in one of the states of `mask`? If not, log why ("illegal call sequence: not allowed in
 * <state_description>", the layer's name for the current state) and return false. */
bool fmu_call_allowed(FmuInstance *instance, unsigned mask, FmuInterfaceOnly only, const char *state_description);

/* Enable a category by name; false when the model does not declare it. */
bool fmu_enable_log_category(FmuInstance *instance, const char *category, bool on);

/* The variable of that type and value reference, or NULL. */
const FmuVariable *fmu_variable(const FmuInstance *instance, FmuType type, unsigned vr);

/* Record that a variable was written, so that dependent values are recomputed. */
void fmu_touch(FmuInstance *instance, const FmuVariable *variable);

/* Bring every calculated variable up to date (applying changed parameters first). */
bool fmu_update(FmuInstance *instance);

/* Only the state derivatives: what an integrator asks for, without the outputs. */
bool fmu_update_derivatives(FmuInstance *instance);

/* Record the experiment (fmi2SetupExperiment, fmi3EnterInitializationMode); refuses, and
 * logs, a non-finite start, a stop before the start and a tolerance outside (0, 1). */
bool fmu_setup_experiment(FmuInstance *instance, bool tolerance_defined, double tolerance, double start_time,
                          bool stop_time_defined, double stop_time);

/* ---- Model Exchange: time and the continuous-state vectors, checked for both FMI layers ---- */

/* Set the time; refuses (and logs) a non-finite one. */
bool fmu_set_time(FmuInstance *instance, double time);

/* Is `array` (named `what` in messages) a state-sized argument: n equal to the number of
 * continuous states and not NULL? */
bool fmu_state_array_valid(FmuInstance *instance, const void *array, size_t n, const char *what);

/* Set the continuous states; refuses a wrong size, NULL or a non-finite element, naming it. */
bool fmu_set_continuous_states(FmuInstance *instance, const double *x, size_t n, const char *what);

/* Copy the continuous states or their nominal values into x. */
bool fmu_get_continuous_states(FmuInstance *instance, double *x, size_t n, const char *what);
bool fmu_get_state_nominals(FmuInstance *instance, double *x, size_t n, const char *what);

/* Co-Simulation: may a step from communication point t with size h be taken? Logs why
 * not: t must be the instance's time (up to the master's rounding), h finite and > 0,
 * t + h a later finite time, within a defined stop time. Changes nothing. */
bool fmu_step_arguments_valid(FmuInstance *instance, double t, double h);

/* Co-Simulation: advance from instance->time by h, integrating continuous states. */
bool fmu_advance(FmuInstance *instance, double h);

/* Directional derivative of the calculated Reals along seed (one entry per Real vr,
 * non-zero only at continuous states and inputs) into tangent (one entry per Real vr;
 * states and inputs receive their seed); without outputs, only the derivatives'. */
bool fmu_directional_derivative(FmuInstance *instance, const double *seed, double *tangent, bool outputs);

/* The relative tolerance in force: the importer's if it gave one, else `rtol`. */
double fmu_relative_tolerance(const FmuInstance *instance);

#endif
