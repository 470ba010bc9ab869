/* The contract between a model and the framework.
 *
 * A model provides two things. First, its variable table (FmuModelInfo), generated
 * from its modelDescription.xml by tools/codegen.py, so names, value references and
 * start values are typed once, in the XML. Second, the hooks below, with fixed names,
 * written by hand in the model's C file: model_workspace_size, model_apply_parameters
 * and model_calculate always; the others only when the model has what they serve
 * (continuous states, directional derivatives, hidden state), the framework's defaults
 * (fmu_model_defaults.h) standing in for the rest. The framework and its FMI layers own
 * the API, the state machine, logging, value storage and (for Co-Simulation with
 * continuous states) the integration; a model only computes.
 *
 * Value references are dense per type: Real vr k is values->real[k], and likewise
 * for Integer and Boolean (codegen refuses anything else).
 */
#ifndef FMU_MODEL_H
#define FMU_MODEL_H

#include <stdbool.h>
#include <stddef.h>

typedef enum { FMU_REAL, FMU_INTEGER, FMU_BOOLEAN } FmuType;
typedef enum { FMU_PARAMETER, FMU_CALCULATED_PARAMETER, FMU_INPUT, FMU_OUTPUT, FMU_LOCAL,
               FMU_INDEPENDENT } FmuCausality;
typedef enum { FMU_CONSTANT, FMU_FIXED, FMU_TUNABLE, FMU_DISCRETE, FMU_CONTINUOUS } FmuVariability;
typedef enum { FMU_INITIAL_NONE, FMU_EXACT, FMU_APPROX, FMU_CALCULATED } FmuInitial;

typedef struct {
    const char *name;
    FmuType type;
    unsigned vr;
    FmuCausality causality;
    FmuVariability variability;
    FmuInitial initial;
    double start;                       /* Integer and Boolean starts are stored as double */
    bool enumeration;                   /* an Integer that FMI declares as an Enumeration */
} FmuVariable;

typedef struct {
    const char *model_identifier;
    const char *guid;
    const FmuVariable *variables;
    size_t n_variables;
    size_t n_real, n_integer, n_boolean;
    const unsigned *state_vr;           /* Real vr of each continuous state */
    const unsigned *derivative_vr;      /* Real vr of its derivative */
    const double *state_nominal;
    size_t n_states;
    const char *const *log_categories;
    size_t n_log_categories;
    bool model_exchange, co_simulation;
    int tolerance_vr;                   /* Real vr of the parameter `rtol`, or -1 */
    int integrator_vr;                  /* Integer vr of the Enumeration parameter `integrator`, or -1 */
    bool provides_directional_derivative;
    bool can_get_and_set_state;
    /* Real vr of each continuous state's start parameter `<state>_start`, or NULL when
     * the model has none: before initialization a state and its start parameter are one
     * value (setting either sets both), so the state starts from whichever was set last
     * and the parameter keeps the initial value afterwards */
    const unsigned *state_start_vr;
} FmuModelInfo;

typedef struct {
    double *real;
    int *integer;
    int *boolean;
} FmuValues;

typedef struct FmuInstance FmuInstance;

/* ---- provided by the generated model_variables.c ---- */
extern const FmuModelInfo fmu_model_info;

/* ---- the hooks (those marked optional have defaults in fmu_model_defaults.h) ---- */

/* Bytes of private per-instance workspace the hooks receive (zeroed at instantiation). */
extern const size_t model_workspace_size;

/* Validate the parameters in `values` and build whatever the model derives from them
 * into `workspace`. On invalid input, log why (naming the variable and the value)
 * with fmu_log_error and return false. */
bool model_apply_parameters(void *workspace, const FmuValues *values, FmuInstance *log);

/* Compute the calculated variables from parameters, states and inputs: with outputs,
 * every one of them; without, at least the state derivatives (what an integrator asks
 * for, many times per step: a model may skip the rest). Return false, after logging,
 * when a result would not be finite. */
bool model_calculate(void *workspace, FmuValues *values, bool outputs, FmuInstance *log);

/* Optional (FMU_MODEL_HAS_DERIVATIVES). The state derivatives dx at the continuous states
 * x, every other variable as in `values` (parameters applied): the right-hand side an
 * integrator evaluates many times per step, so nothing is written into `values`. Return
 * false, after logging, when a derivative would not be finite, leaving dx untouched.
 * Models without continuous states are never asked. */
bool model_derivatives(void *workspace, const FmuValues *values, const double *x, double *dx, FmuInstance *log);

/* Optional, with the model state below (FMU_MODEL_HAS_HIDDEN_STATE). Co-Simulation only:
 * advance discrete behaviour over [t, t + h], as decided from the values at the start of
 * the step (model_calculate has run on them, with outputs), after the continuous states
 * (if any) have been integrated. Called only for models with hidden state
 * (model_state_count > 0): without it there is nothing to commit. */
bool model_step(void *workspace, FmuValues *values, double t, double h, FmuInstance *log);

/* Optional (FMU_MODEL_HAS_DIRECTIONAL_DERIVATIVE). Directional derivative of the
 * calculated variables along `seed` (indexed like values->real, non-zero only at
 * continuous states and inputs): write the tangent of every calculated Real variable
 * (without outputs: at least of the state derivatives) into `tangent` at the same index.
 * The values are up to date (model_calculate has run on them, with the same `outputs`).
 * Called only when the model description declares providesDirectionalDerivative. */
bool model_directional_derivative(void *workspace, const FmuValues *values, const double *seed,
                                  double *tangent, bool outputs, FmuInstance *log);

/* Optional, with model_step (FMU_MODEL_HAS_HIDDEN_STATE; the default: none). Model state
 * that is not in the variables (e.g. a mode that a hysteresis remembers),
 * as model_state_count doubles, for FMU state snapshots and their serialization.
 * model_set_state returns false, after logging, for values it cannot take. */
#define FMU_MAX_MODEL_STATE 16   /* model_state_count may not exceed it */
extern const size_t model_state_count;
void model_get_state(const void *workspace, double *state);
bool model_set_state(void *workspace, const double *state, FmuInstance *log);

/* ---- services of the framework to models ---- */

/* printf-style checking of the log formats. mingw-w64 builds use its C99 stdio
 * (__USE_MINGW_ANSI_STDIO, so %zu works with msvcrt), whose formats are GNU's. */
#if defined(__GNUC__) && defined(__MINGW32__)
#define FMU_PRINTF_FORMAT(f, a) __attribute__((format(gnu_printf, f, a)))
#elif defined(__GNUC__)
#define FMU_PRINTF_FORMAT(f, a) __attribute__((format(printf, f, a)))
#else
#define FMU_PRINTF_FORMAT(f, a)
#endif

/* Log an error through the importer's logger, prefixed with the current API call. */
void fmu_log_error(FmuInstance *instance, const char *format, ...) FMU_PRINTF_FORMAT(2, 3);

#endif
