/* The FMI 3.0 API (Model Exchange and Co-Simulation) over the FMI core (fmu_core.h).
 *
 * As the FMI 2.0 layer (fmi2/fmi2_api.c), it keeps only what is FMI 3.0's own: the
 * signatures, the mask of states in which FMI 3.0 allows each call (one table below,
 * checked before anything else: a refused call returns fmi3Error with a message naming
 * the function and leaves the instance unchanged), its types and value references, and
 * its words for the core's messages. A failure of the model itself (invalid parameters, a
 * failed step) moves the instance to the error state, from which only getters, FMU state
 * functions, fmi3Reset and fmi3FreeInstance are accepted.
 *
 * Value references: FMI 3.0 numbers all variables together. The value reference of a
 * variable is its index in the generated table (sorted by type, then FMI 2.0 value
 * reference: Float64 first, so they keep their FMI 2.0 numbers), and the independent
 * variable `time` comes right after the table (tools/fmi3_description.py, same rule).
 *
 * Every function of fmi3Functions.h is defined, through the header's name macros only,
 * so that a source build with FMI3_FUNCTION_PREFIX gets prefixed names. Those that do
 * not apply to these models (clocks, scheduled execution, configuration mode, types
 * without variables asked for nValueReferences > 0) return fmi3Error with a message. */
#include <limits.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>

#include "fmi3Functions.h"
#include "fmu_core.h"
#include "fmu_model_exchange.h"

/* ---- where each call is allowed (FMI 3.0 state machines, sections 3.2 and 4.2) ---- */

#define STEP_MODE FMU_STEP_COMPLETE   /* the framework's "step complete" is FMI 3.0's Step Mode */
#define ANY_LIVE_STATE                                                                            \
    (FMU_INSTANTIATED | FMU_INITIALIZATION_MODE | FMU_EVENT_MODE | FMU_CONTINUOUS_TIME_MODE |   \
     STEP_MODE | FMU_TERMINATED | FMU_ERROR)
#define READABLE                                                                                  \
    (FMU_INITIALIZATION_MODE | FMU_EVENT_MODE | FMU_CONTINUOUS_TIME_MODE | STEP_MODE | FMU_TERMINATED | \
     FMU_ERROR)
#define SETTABLE_DISCRETE (FMU_INSTANTIATED | FMU_INITIALIZATION_MODE | FMU_EVENT_MODE | STEP_MODE)
#define MODEL_EQUATIONS                                                                           \
    (FMU_INITIALIZATION_MODE | FMU_EVENT_MODE | FMU_CONTINUOUS_TIME_MODE | FMU_TERMINATED | FMU_ERROR)

#define MASK_fmi3SetDebugLogging ANY_LIVE_STATE
#define MASK_fmi3FreeInstance ANY_LIVE_STATE
#define MASK_fmi3EnterInitializationMode FMU_INSTANTIATED
#define MASK_fmi3ExitInitializationMode FMU_INITIALIZATION_MODE
#define MASK_fmi3EnterEventMode (FMU_CONTINUOUS_TIME_MODE | STEP_MODE)
#define MASK_fmi3Terminate (FMU_EVENT_MODE | FMU_CONTINUOUS_TIME_MODE | STEP_MODE)
#define MASK_fmi3Reset ANY_LIVE_STATE
#define MASK_fmi3GetFloat64 READABLE
#define MASK_fmi3GetInt32 READABLE
#define MASK_fmi3GetInt64 READABLE
#define MASK_fmi3GetBoolean READABLE
#define MASK_fmi3SetFloat64 (SETTABLE_DISCRETE | FMU_CONTINUOUS_TIME_MODE)
#define MASK_fmi3SetInt32 SETTABLE_DISCRETE
#define MASK_fmi3SetInt64 SETTABLE_DISCRETE
#define MASK_fmi3SetBoolean SETTABLE_DISCRETE
#define MASK_TYPE_WITHOUT_VARIABLES ANY_LIVE_STATE
#define MASK_fmi3GetFMUState ANY_LIVE_STATE
#define MASK_fmi3SetFMUState ANY_LIVE_STATE
#define MASK_fmi3FreeFMUState ANY_LIVE_STATE
#define MASK_fmi3SerializedFMUStateSize ANY_LIVE_STATE
#define MASK_fmi3SerializeFMUState ANY_LIVE_STATE
#define MASK_fmi3DeserializeFMUState ANY_LIVE_STATE
#define MASK_fmi3GetDirectionalDerivative                                                         \
    (FMU_INITIALIZATION_MODE | FMU_EVENT_MODE | FMU_CONTINUOUS_TIME_MODE | STEP_MODE | FMU_TERMINATED)
#define MASK_fmi3GetAdjointDerivative MASK_fmi3GetDirectionalDerivative
#define MASK_fmi3UpdateDiscreteStates FMU_EVENT_MODE
#define MASK_fmi3EnterContinuousTimeMode FMU_EVENT_MODE
#define MASK_fmi3CompletedIntegratorStep FMU_CONTINUOUS_TIME_MODE
#define MASK_fmi3SetTime (FMU_EVENT_MODE | FMU_CONTINUOUS_TIME_MODE)
#define MASK_fmi3SetContinuousStates FMU_CONTINUOUS_TIME_MODE
#define MASK_fmi3GetContinuousStateDerivatives MODEL_EQUATIONS
#define MASK_fmi3GetEventIndicators MODEL_EQUATIONS
#define MASK_fmi3GetContinuousStates MODEL_EQUATIONS
#define MASK_fmi3GetNominalsOfContinuousStates (MODEL_EQUATIONS | FMU_INSTANTIATED)
#define MASK_fmi3GetNumberOfEventIndicators (MODEL_EQUATIONS | FMU_INSTANTIATED)
#define MASK_fmi3GetNumberOfContinuousStates (MODEL_EQUATIONS | FMU_INSTANTIATED)
#define MASK_fmi3EnterStepMode FMU_EVENT_MODE
#define MASK_fmi3GetOutputDerivatives (STEP_MODE | FMU_TERMINATED | FMU_ERROR)
#define MASK_fmi3DoStep STEP_MODE

/* Functions of one interface type only. */
#define ME_ONLY FMU_ME_ONLY
#define CS_ONLY FMU_CS_ONLY

/* Enter an API function (FMU_ENTER); returns fmi3Error from the caller when the call is
 * not allowed. */
#define BEGIN_MASK(function, mask, only) FMU_ENTER(instance, function, mask, only, fmi3Error)
#define BEGIN(function, only) BEGIN_MASK(#function, MASK_##function, only)

/* The body of an API function that is one expression of the core (FMU_CALL). */
#define CALL(function, only, expression) FMU_CALL(instance, #function, MASK_##function, only, fmi3Status, expression)

/* the core's status is an fmi3Status */
FMU_STATUS_MATCHES(fmi3OK, fmi3Warning, fmi3Discard, fmi3Error, fmi3Fatal);
#define STATUS(core_call) ((fmi3Status)(core_call))

/* FMI 3.0's words (FmuApi): the step-complete state, the error state, the FMU-state argument and
 * its capability flag, whether a refused set names the state */
static const FmuApi FMI3 = {"step mode", "the error state (call fmi3Reset or fmi3FreeInstance)",
                            "FMUState", "canGetAndSetFMUState", true, ANY_LIVE_STATE};

static fmi3Status null_argument(FmuInstance *inst, const char *name) {
    fmu_given(inst, NULL, name);
    return fmi3Error;
}

/* ---- logging; the instance's environment ---- */

typedef struct {
    fmi3InstanceEnvironment environment;
    fmi3LogMessageCallback log_message;
} Fmi3Environment;

static void fmi3_log_sink(void *env, const char *instance_name, FmuLogLevel level, const char *category,
                          const char *message) {
    const Fmi3Environment *e = env;
    (void)instance_name;
    if (!e->log_message) return;
    const fmi3Status status = level == FMU_LOG_ERROR ? fmi3Error : level == FMU_LOG_WARNING ? fmi3Warning : fmi3OK;
    e->log_message(e->environment, status, category, message);
}

/* ---- inquiry, creation, destruction ---- */

const char *fmi3GetVersion(void) { return fmi3Version; }

fmi3Status fmi3SetDebugLogging(fmi3Instance instance, fmi3Boolean loggingOn, size_t nCategories,
                               const fmi3String categories[]) {
    CALL(fmi3SetDebugLogging, 0, fmu_set_debug_logging(inst, loggingOn, nCategories, categories))
}

/* Log through the importer's logger before an instance exists. */
static void log_without_instance(fmi3InstanceEnvironment environment, fmi3LogMessageCallback log_message,
                                 const char *function, const char *format, ...) {
    if (!log_message) return;
    char message[512];
    int used = snprintf(message, sizeof message, "%s: ", function);
    if (used < 0 || (size_t)used >= sizeof message) used = 0;
    va_list args;
    va_start(args, format);
    vsnprintf(message + used, sizeof message - (size_t)used, format, args);
    va_end(args);
    log_message(environment, fmi3Error, "logStatusError", message);
}

static FmuInstance *instantiate(const char *function, fmi3String instanceName, fmi3String instantiationToken,
                                bool co_simulation, bool event_mode_used, fmi3Boolean loggingOn,
                                fmi3InstanceEnvironment environment, fmi3LogMessageCallback logMessage) {
    const FmuModelInfo *info = &fmu_model_info;
    char why[256];
    const char *refused = fmu_instantiation_refused(instanceName, instantiationToken, "instantiationToken", why,
                                                    sizeof why);
    if (refused) {
        log_without_instance(environment, logMessage, function, "%s", refused);
        return NULL;
    }
    if (co_simulation ? !info->co_simulation : !info->model_exchange) {
        log_without_instance(environment, logMessage, function, "%s does not provide %s", info->model_identifier,
                             co_simulation ? "Co-Simulation" : "Model Exchange");
        return NULL;
    }
    const Fmi3Environment env = {environment, logMessage};
    const FmuAllocator allocator = {calloc, free};
    FmuInstance *inst = fmu_instantiate(function, instanceName, co_simulation, event_mode_used, &FMI3, allocator,
                                        fmi3_log_sink, &env, sizeof env, loggingOn);
    if (!inst) log_without_instance(environment, logMessage, function, "out of memory");
    return inst;
}

fmi3Instance fmi3InstantiateModelExchange(fmi3String instanceName, fmi3String instantiationToken,
                                          fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                          fmi3InstanceEnvironment instanceEnvironment,
                                          fmi3LogMessageCallback logMessage) {
    (void)resourcePath;
    (void)visible;
    return instantiate("fmi3InstantiateModelExchange", instanceName, instantiationToken, false, false, loggingOn,
                       instanceEnvironment, logMessage);
}

fmi3Instance fmi3InstantiateCoSimulation(fmi3String instanceName, fmi3String instantiationToken,
                                         fmi3String resourcePath, fmi3Boolean visible, fmi3Boolean loggingOn,
                                         fmi3Boolean eventModeUsed, fmi3Boolean earlyReturnAllowed,
                                         const fmi3ValueReference requiredIntermediateVariables[],
                                         size_t nRequiredIntermediateVariables,
                                         fmi3InstanceEnvironment instanceEnvironment,
                                         fmi3LogMessageCallback logMessage,
                                         fmi3IntermediateUpdateCallback intermediateUpdate) {
    (void)resourcePath;
    (void)visible;
    (void)earlyReturnAllowed;   /* this FMU never returns early */
    (void)requiredIntermediateVariables;
    (void)intermediateUpdate;   /* providesIntermediateUpdate is false: never called */
    FmuInstance *inst = instantiate("fmi3InstantiateCoSimulation", instanceName, instantiationToken, true,
                                    eventModeUsed, loggingOn, instanceEnvironment, logMessage);
    if (inst && nRequiredIntermediateVariables > 0)
        fmu_log(inst, FMU_LOG_WARNING, "%zu required intermediate variables ignored: providesIntermediateUpdate "
                "is false, the FMU has no intermediate update mode", nRequiredIntermediateVariables);
    return inst;
}

fmi3Instance fmi3InstantiateScheduledExecution(fmi3String instanceName, fmi3String instantiationToken,
                                               fmi3String resourcePath, fmi3Boolean visible,
                                               fmi3Boolean loggingOn, fmi3InstanceEnvironment instanceEnvironment,
                                               fmi3LogMessageCallback logMessage, fmi3ClockUpdateCallback clockUpdate,
                                               fmi3LockPreemptionCallback lockPreemption,
                                               fmi3UnlockPreemptionCallback unlockPreemption) {
    (void)instanceName;
    (void)instantiationToken;
    (void)resourcePath;
    (void)visible;
    (void)loggingOn;
    (void)clockUpdate;
    (void)lockPreemption;
    (void)unlockPreemption;
    log_without_instance(instanceEnvironment, logMessage, "fmi3InstantiateScheduledExecution",
                         "not supported: this FMU provides Model Exchange and/or Co-Simulation only");
    return NULL;
}

void fmi3FreeInstance(fmi3Instance instance) { fmu_free_instance(instance, "fmi3FreeInstance", MASK_fmi3FreeInstance); }

/* ---- initialization, events, termination, reset ---- */

fmi3Status fmi3EnterInitializationMode(fmi3Instance instance, fmi3Boolean toleranceDefined, fmi3Float64 tolerance,
                                       fmi3Float64 startTime, fmi3Boolean stopTimeDefined, fmi3Float64 stopTime) {
    BEGIN(fmi3EnterInitializationMode, 0)
    const FmuStatus setup = fmu_setup_experiment(inst, toleranceDefined, tolerance, startTime, stopTimeDefined,
                                                 stopTime);
    return STATUS(setup == FMU_OK ? fmu_enter_initialization_mode(inst) : setup);
}

fmi3Status fmi3ExitInitializationMode(fmi3Instance instance) {
    CALL(fmi3ExitInitializationMode, 0, fmu_exit_initialization_mode(inst))
}

fmi3Status fmi3EnterEventMode(fmi3Instance instance) { CALL(fmi3EnterEventMode, 0, fmu_enter_event_mode(inst)) }

fmi3Status fmi3Terminate(fmi3Instance instance) { CALL(fmi3Terminate, 0, fmu_terminate(inst)) }

fmi3Status fmi3Reset(fmi3Instance instance) { CALL(fmi3Reset, 0, fmu_reset(inst)) }

fmi3Status fmi3UpdateDiscreteStates(fmi3Instance instance, fmi3Boolean *discreteStatesNeedUpdate,
                                    fmi3Boolean *terminateSimulation, fmi3Boolean *nominalsOfContinuousStatesChanged,
                                    fmi3Boolean *valuesOfContinuousStatesChanged, fmi3Boolean *nextEventTimeDefined,
                                    fmi3Float64 *nextEventTime) {
    BEGIN(fmi3UpdateDiscreteStates, 0)
    if (!discreteStatesNeedUpdate) return null_argument(inst, "discreteStatesNeedUpdate");
    if (!terminateSimulation) return null_argument(inst, "terminateSimulation");
    if (!nominalsOfContinuousStatesChanged) return null_argument(inst, "nominalsOfContinuousStatesChanged");
    if (!valuesOfContinuousStatesChanged) return null_argument(inst, "valuesOfContinuousStatesChanged");
    if (!nextEventTimeDefined) return null_argument(inst, "nextEventTimeDefined");
    if (!nextEventTime) return null_argument(inst, "nextEventTime");
    /* no discrete states, no time or state events: the values set in event mode just hold */
    if (!fmu_update(inst)) return STATUS(fmu_model_failed(inst));
    *discreteStatesNeedUpdate = fmi3False;
    *terminateSimulation = fmi3False;
    *nominalsOfContinuousStatesChanged = fmi3False;
    *valuesOfContinuousStatesChanged = fmi3False;
    *nextEventTimeDefined = fmi3False;
    *nextEventTime = 0.0;
    return fmi3OK;
}

/* ---- value references ---- */

/* The FMI 3.0 type of a variable, by which its getter and setter are chosen: an FMI 2.0
 * Integer is an Int32, an Enumeration is read and written as Int64. */
typedef enum { FMI3_FLOAT64, FMI3_INT32, FMI3_INT64, FMI3_BOOLEAN } Fmi3Type;

static Fmi3Type fmi3_type(const FmuVariable *v) {
    switch (v->type) {
    case FMU_REAL: return FMI3_FLOAT64;
    case FMU_INTEGER: return v->enumeration ? FMI3_INT64 : FMI3_INT32;
    default: return FMI3_BOOLEAN;
    }
}

static const char *type_name(Fmi3Type type) {
    static const char *const names[] = {"Float64", "Int32", "Int64", "Boolean"};
    return names[type];
}

/* the FMI 3.0 value reference of `time`: right after the variable table */
static fmi3ValueReference time_vr(const FmuInstance *inst) { return (fmi3ValueReference)inst->info->n_variables; }

/* The variable with FMI 3.0 value reference vr, or NULL (for `time` too). */
static const FmuVariable *variable_of(const FmuInstance *inst, fmi3ValueReference vr) {
    return vr < inst->info->n_variables ? &inst->info->variables[vr] : NULL;
}

/* Resolve and check all value references before anything is read or written, so a refused
 * call changes nothing. `time` is a Float64 that can be read, never set. */
static bool check_references(FmuInstance *inst, Fmi3Type type, const fmi3ValueReference vr[], size_t nvr,
                             const void *values, size_t n_values, bool for_setting) {
    if (nvr == 0 && n_values == 0) return true;
    if (!vr || !values) {
        fmu_log(inst, FMU_LOG_ERROR, "%s is NULL with nValueReferences = %zu", !vr ? "valueReferences" : "values", nvr);
        return false;
    }
    if (n_values != nvr) {
        fmu_log(inst, FMU_LOG_ERROR, "nValues = %zu, but the %zu variables asked for are scalars", n_values, nvr);
        return false;
    }
    for (size_t k = 0; k < nvr; k++) {
        const FmuVariable *v = variable_of(inst, vr[k]);
        if (type == FMI3_FLOAT64 && vr[k] == time_vr(inst)) {
            if (!for_setting) continue;
            fmu_log(inst, FMU_LOG_ERROR, "time (vr %u) is the independent variable: it cannot be set", vr[k]);
            return false;
        }
        if (!v) {
            fmu_log(inst, FMU_LOG_ERROR, "unknown value reference %u", vr[k]);
            return false;
        }
        if (fmi3_type(v) != type) {
            fmu_log(inst, FMU_LOG_ERROR, "vr %u is %s, a %s variable, not %s", vr[k], v->name,
                    type_name(fmi3_type(v)), type_name(type));
            return false;
        }
        if (for_setting && !fmu_settable(inst, v, vr[k])) return false;
    }
    return true;
}

/* May the variables be read? Logs why not. Brings their values up to date. */
static bool readable(FmuInstance *inst, Fmi3Type type, const fmi3ValueReference vr[], size_t nvr, const void *values,
                     size_t n_values) {
    if (!check_references(inst, type, vr, nvr, values, n_values, false)) return false;
    bool calculated = false;
    for (size_t k = 0; k < nvr; k++) calculated = calculated || fmu_is_calculated(variable_of(inst, vr[k]));
    return fmu_ready_to_read(inst, calculated) == FMU_OK;
}

/* ---- getting and setting values ---- */

fmi3Status fmi3GetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          fmi3Float64 values[], size_t nValues) {
    BEGIN(fmi3GetFloat64, 0)
    if (!readable(inst, FMI3_FLOAT64, valueReferences, nValueReferences, values, nValues)) return fmi3Error;
    for (size_t k = 0; k < nValueReferences; k++) {
        const FmuVariable *v = variable_of(inst, valueReferences[k]);
        values[k] = v ? inst->values.real[v->vr] : inst->time;
    }
    return fmi3OK;
}

fmi3Status fmi3GetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        fmi3Int32 values[], size_t nValues) {
    BEGIN(fmi3GetInt32, 0)
    if (!readable(inst, FMI3_INT32, valueReferences, nValueReferences, values, nValues)) return fmi3Error;
    for (size_t k = 0; k < nValueReferences; k++)
        values[k] = (fmi3Int32)inst->values.integer[variable_of(inst, valueReferences[k])->vr];
    return fmi3OK;
}

fmi3Status fmi3GetInt64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        fmi3Int64 values[], size_t nValues) {
    BEGIN(fmi3GetInt64, 0)
    if (!readable(inst, FMI3_INT64, valueReferences, nValueReferences, values, nValues)) return fmi3Error;
    for (size_t k = 0; k < nValueReferences; k++)
        values[k] = (fmi3Int64)inst->values.integer[variable_of(inst, valueReferences[k])->vr];
    return fmi3OK;
}

fmi3Status fmi3GetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          fmi3Boolean values[], size_t nValues) {
    BEGIN(fmi3GetBoolean, 0)
    if (!readable(inst, FMI3_BOOLEAN, valueReferences, nValueReferences, values, nValues)) return fmi3Error;
    for (size_t k = 0; k < nValueReferences; k++)
        values[k] = inst->values.boolean[variable_of(inst, valueReferences[k])->vr] != 0;
    return fmi3OK;
}

fmi3Status fmi3SetFloat64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          const fmi3Float64 values[], size_t nValues) {
    BEGIN(fmi3SetFloat64, 0)
    if (!check_references(inst, FMI3_FLOAT64, valueReferences, nValueReferences, values, nValues, true))
        return fmi3Error;
    for (size_t k = 0; k < nValueReferences; k++)
        if (!fmu_real_acceptable(inst, variable_of(inst, valueReferences[k]), values[k])) return fmi3Error;
    for (size_t k = 0; k < nValueReferences; k++)
        fmu_write_real(inst, variable_of(inst, valueReferences[k]), values[k]);
    return STATUS(fmu_values_written(inst));
}

fmi3Status fmi3SetInt32(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        const fmi3Int32 values[], size_t nValues) {
    BEGIN(fmi3SetInt32, 0)
    if (!check_references(inst, FMI3_INT32, valueReferences, nValueReferences, values, nValues, true))
        return fmi3Error;
    for (size_t k = 0; k < nValueReferences; k++)
        fmu_write_integer(inst, variable_of(inst, valueReferences[k]), (int)values[k]);
    return STATUS(fmu_values_written(inst));
}

fmi3Status fmi3SetInt64(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                        const fmi3Int64 values[], size_t nValues) {
    BEGIN(fmi3SetInt64, 0)
    if (!check_references(inst, FMI3_INT64, valueReferences, nValueReferences, values, nValues, true))
        return fmi3Error;
    /* the value table holds C ints: anything beyond is refused, not truncated into range */
    for (size_t k = 0; k < nValueReferences; k++) {
        if (values[k] < INT_MIN || values[k] > INT_MAX) {
            fmu_log(inst, FMU_LOG_ERROR, "%s = %lld refused: out of range", variable_of(inst, valueReferences[k])->name,
                    (long long)values[k]);
            return fmi3Error;
        }
    }
    for (size_t k = 0; k < nValueReferences; k++)
        fmu_write_integer(inst, variable_of(inst, valueReferences[k]), (int)values[k]);
    return STATUS(fmu_values_written(inst));
}

fmi3Status fmi3SetBoolean(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                          const fmi3Boolean values[], size_t nValues) {
    BEGIN(fmi3SetBoolean, 0)
    if (!check_references(inst, FMI3_BOOLEAN, valueReferences, nValueReferences, values, nValues, true))
        return fmi3Error;
    for (size_t k = 0; k < nValueReferences; k++)
        fmu_write_boolean(inst, variable_of(inst, valueReferences[k]), values[k]);
    return STATUS(fmu_values_written(inst));
}

/* Types these models have no variables of (and clocks): an access to nothing succeeds,
 * any value reference is refused, naming the variable it does belong to. */
static fmi3Status no_variables(FmuInstance *inst, const char *type, const fmi3ValueReference vr[], size_t nvr) {
    if (nvr == 0) return fmi3OK;
    if (!vr) return null_argument(inst, "valueReferences");
    const FmuVariable *v = variable_of(inst, vr[0]);
    if (v)
        fmu_log(inst, FMU_LOG_ERROR, "vr %u is %s, a %s variable: this FMU has no %s variables", vr[0], v->name,
                type_name(fmi3_type(v)), type);
    else if (vr[0] == time_vr(inst))
        fmu_log(inst, FMU_LOG_ERROR, "vr %u is time, a Float64 variable: this FMU has no %s variables", vr[0], type);
    else
        fmu_log(inst, FMU_LOG_ERROR, "unknown value reference %u: this FMU has no %s variables", vr[0], type);
    return fmi3Error;
}

#define NO_VARIABLES_GETTER(Name, Type, CType)                                                   \
    fmi3Status Name(fmi3Instance instance, const fmi3ValueReference valueReferences[],            \
                    size_t nValueReferences, CType values[], size_t nValues) {                    \
        BEGIN_MASK(#Name, READABLE, 0)                                                             \
        (void)values;                                                                              \
        (void)nValues;                                                                             \
        return no_variables(inst, Type, valueReferences, nValueReferences);                        \
    }
#define NO_VARIABLES_SETTER(Name, Type, CType, mask)                                             \
    fmi3Status Name(fmi3Instance instance, const fmi3ValueReference valueReferences[],            \
                    size_t nValueReferences, const CType values[], size_t nValues) {              \
        BEGIN_MASK(#Name, mask, 0)                                                                 \
        (void)values;                                                                              \
        (void)nValues;                                                                             \
        return no_variables(inst, Type, valueReferences, nValueReferences);                        \
    }

NO_VARIABLES_GETTER(fmi3GetFloat32, "Float32", fmi3Float32)
NO_VARIABLES_GETTER(fmi3GetInt8, "Int8", fmi3Int8)
NO_VARIABLES_GETTER(fmi3GetUInt8, "UInt8", fmi3UInt8)
NO_VARIABLES_GETTER(fmi3GetInt16, "Int16", fmi3Int16)
NO_VARIABLES_GETTER(fmi3GetUInt16, "UInt16", fmi3UInt16)
NO_VARIABLES_GETTER(fmi3GetUInt32, "UInt32", fmi3UInt32)
NO_VARIABLES_GETTER(fmi3GetUInt64, "UInt64", fmi3UInt64)
NO_VARIABLES_GETTER(fmi3GetString, "String", fmi3String)
NO_VARIABLES_SETTER(fmi3SetFloat32, "Float32", fmi3Float32, MASK_fmi3SetFloat64)
NO_VARIABLES_SETTER(fmi3SetInt8, "Int8", fmi3Int8, SETTABLE_DISCRETE)
NO_VARIABLES_SETTER(fmi3SetUInt8, "UInt8", fmi3UInt8, SETTABLE_DISCRETE)
NO_VARIABLES_SETTER(fmi3SetInt16, "Int16", fmi3Int16, SETTABLE_DISCRETE)
NO_VARIABLES_SETTER(fmi3SetUInt16, "UInt16", fmi3UInt16, SETTABLE_DISCRETE)
NO_VARIABLES_SETTER(fmi3SetUInt32, "UInt32", fmi3UInt32, SETTABLE_DISCRETE)
NO_VARIABLES_SETTER(fmi3SetUInt64, "UInt64", fmi3UInt64, SETTABLE_DISCRETE)
NO_VARIABLES_SETTER(fmi3SetString, "String", fmi3String, SETTABLE_DISCRETE)

fmi3Status fmi3GetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         size_t valueSizes[], fmi3Binary values[], size_t nValues) {
    BEGIN_MASK("fmi3GetBinary", READABLE, 0)
    (void)valueSizes;
    (void)values;
    (void)nValues;
    return no_variables(inst, "Binary", valueReferences, nValueReferences);
}

fmi3Status fmi3SetBinary(fmi3Instance instance, const fmi3ValueReference valueReferences[], size_t nValueReferences,
                         const size_t valueSizes[], const fmi3Binary values[], size_t nValues) {
    BEGIN_MASK("fmi3SetBinary", SETTABLE_DISCRETE, 0)
    (void)valueSizes;
    (void)values;
    (void)nValues;
    return no_variables(inst, "Binary", valueReferences, nValueReferences);
}

/* ---- clocks: none ---- */

/* A call on clocks of an FMU that has none: any value reference is refused, naming it
 * (no_variables); `parameters` are the call's after nValueReferences, `unused` casts them to
 * void. */
#define NO_CLOCKS(Name, parameters, unused)                                                       \
    fmi3Status Name(fmi3Instance instance, const fmi3ValueReference valueReferences[],            \
                    size_t nValueReferences, PARAMETERS parameters) {                             \
        BEGIN_MASK(#Name, ANY_LIVE_STATE, 0)                                                       \
        unused;                                                                                    \
        return no_variables(inst, "Clock", valueReferences, nValueReferences);                     \
    }
#define PARAMETERS(...) __VA_ARGS__

NO_CLOCKS(fmi3GetClock, (fmi3Clock values[]), (void)values)
NO_CLOCKS(fmi3SetClock, (const fmi3Clock values[]), (void)values)
NO_CLOCKS(fmi3GetIntervalDecimal, (fmi3Float64 intervals[], fmi3IntervalQualifier qualifiers[]),
          (void)intervals; (void)qualifiers)
NO_CLOCKS(fmi3GetIntervalFraction,
          (fmi3UInt64 counters[], fmi3UInt64 resolutions[], fmi3IntervalQualifier qualifiers[]),
          (void)counters; (void)resolutions; (void)qualifiers)
NO_CLOCKS(fmi3GetShiftDecimal, (fmi3Float64 shifts[]), (void)shifts)
NO_CLOCKS(fmi3GetShiftFraction, (fmi3UInt64 counters[], fmi3UInt64 resolutions[]), (void)counters; (void)resolutions)
NO_CLOCKS(fmi3SetIntervalDecimal, (const fmi3Float64 intervals[]), (void)intervals)
NO_CLOCKS(fmi3SetIntervalFraction, (const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]),
          (void)counters; (void)resolutions)
NO_CLOCKS(fmi3SetShiftDecimal, (const fmi3Float64 shifts[]), (void)shifts)
NO_CLOCKS(fmi3SetShiftFraction, (const fmi3UInt64 counters[], const fmi3UInt64 resolutions[]),
          (void)counters; (void)resolutions)

fmi3Status fmi3ActivateModelPartition(fmi3Instance instance, fmi3ValueReference clockReference,
                                      fmi3Float64 activationTime) {
    BEGIN_MASK("fmi3ActivateModelPartition", ANY_LIVE_STATE, 0)
    (void)clockReference;
    (void)activationTime;
    return STATUS(fmu_unsupported(inst, "scheduled execution: this FMU has no clocks and no model partitions"));
}

fmi3Status fmi3EvaluateDiscreteStates(fmi3Instance instance) {
    BEGIN_MASK("fmi3EvaluateDiscreteStates", ANY_LIVE_STATE, 0)
    return STATUS(fmu_unsupported(inst, "providesEvaluateDiscreteStates is false (the model has no discrete states)"));
}

/* ---- configuration mode and dependencies: not provided ---- */

fmi3Status fmi3EnterConfigurationMode(fmi3Instance instance) {
    BEGIN_MASK("fmi3EnterConfigurationMode", ANY_LIVE_STATE, 0)
    return STATUS(fmu_unsupported(inst, "configuration mode: this FMU has no structural parameters"));
}

fmi3Status fmi3ExitConfigurationMode(fmi3Instance instance) {
    BEGIN_MASK("fmi3ExitConfigurationMode", ANY_LIVE_STATE, 0)
    return STATUS(fmu_unsupported(inst, "configuration mode: this FMU has no structural parameters"));
}

fmi3Status fmi3GetNumberOfVariableDependencies(fmi3Instance instance, fmi3ValueReference valueReference,
                                               size_t *nDependencies) {
    BEGIN_MASK("fmi3GetNumberOfVariableDependencies", ANY_LIVE_STATE, 0)
    (void)valueReference;
    (void)nDependencies;
    return STATUS(fmu_unsupported(inst, "providesPerElementDependencies is false: the ModelStructure of the model "
                             "description lists the dependencies"));
}

fmi3Status fmi3GetVariableDependencies(fmi3Instance instance, fmi3ValueReference dependent,
                                       size_t elementIndicesOfDependent[], fmi3ValueReference independents[],
                                       size_t elementIndicesOfIndependents[], fmi3DependencyKind dependencyKinds[],
                                       size_t nDependencies) {
    BEGIN_MASK("fmi3GetVariableDependencies", ANY_LIVE_STATE, 0)
    (void)dependent;
    (void)elementIndicesOfDependent;
    (void)independents;
    (void)elementIndicesOfIndependents;
    (void)dependencyKinds;
    (void)nDependencies;
    return STATUS(fmu_unsupported(inst, "providesPerElementDependencies is false: the ModelStructure of the model "
                             "description lists the dependencies"));
}

/* ---- FMU state (fmu_snapshot.c) ---- */

fmi3Status fmi3GetFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    CALL(fmi3GetFMUState, 0, fmu_get_fmu_state(inst, FMUState))
}

fmi3Status fmi3SetFMUState(fmi3Instance instance, fmi3FMUState FMUState) {
    CALL(fmi3SetFMUState, 0, fmu_set_fmu_state(inst, FMUState))
}

fmi3Status fmi3FreeFMUState(fmi3Instance instance, fmi3FMUState *FMUState) {
    CALL(fmi3FreeFMUState, 0, fmu_free_fmu_state(inst, FMUState))
}

fmi3Status fmi3SerializedFMUStateSize(fmi3Instance instance, fmi3FMUState FMUState, size_t *size) {
    CALL(fmi3SerializedFMUStateSize, 0, fmu_serialized_fmu_state_size(inst, FMUState, size))
}

fmi3Status fmi3SerializeFMUState(fmi3Instance instance, fmi3FMUState FMUState, fmi3Byte serializedState[],
                                 size_t size) {
    CALL(fmi3SerializeFMUState, 0, fmu_serialize_fmu_state(inst, FMUState, serializedState, size))
}

fmi3Status fmi3DeserializeFMUState(fmi3Instance instance, const fmi3Byte serializedState[], size_t size,
                                   fmi3FMUState *FMUState) {
    CALL(fmi3DeserializeFMUState, 0, fmu_deserialize_fmu_state(inst, serializedState, size, FMUState))
}

/* ---- partial derivatives ---- */

/* Check the arguments shared by the directional and the adjoint derivative: knowns are
 * continuous states or inputs, unknowns any Float64 variable of the table, and the seed
 * and sensitivity have n_seed and n_sensitivity elements. */
static bool derivative_arguments(FmuInstance *inst, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                 const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                 size_t nSeed, size_t n_seed, const fmi3Float64 sensitivity[], size_t nSensitivity,
                                 size_t n_sensitivity) {
    const FmuModelInfo *info = inst->info;
    if (!info->provides_directional_derivative) {
        fmu_unsupported(inst, "providesDirectionalDerivatives is false");
        return false;
    }
    if ((nKnowns > 0 && !knowns) || (nUnknowns > 0 && !unknowns) || (nSeed > 0 && !seed) ||
        (nSensitivity > 0 && !sensitivity)) {
        fmu_log(inst, FMU_LOG_ERROR, "NULL array with nUnknowns = %zu, nKnowns = %zu, nSeed = %zu, "
                "nSensitivity = %zu", nUnknowns, nKnowns, nSeed, nSensitivity);
        return false;
    }
    if (nSeed != n_seed || nSensitivity != n_sensitivity) {
        fmu_log(inst, FMU_LOG_ERROR, "nSeed = %zu and nSensitivity = %zu must be %zu and %zu (all variables are "
                "scalars)", nSeed, nSensitivity, n_seed, n_sensitivity);
        return false;
    }
    for (size_t k = 0; k < nKnowns; k++) {
        const FmuVariable *v = variable_of(inst, knowns[k]);
        if (!v || !fmu_is_known(inst, v)) {
            fmu_log(inst, FMU_LOG_ERROR, "known vr %u is not a continuous state or input", knowns[k]);
            return false;
        }
    }
    for (size_t k = 0; k < nUnknowns; k++) {
        const FmuVariable *v = variable_of(inst, unknowns[k]);
        if (!v || v->type != FMU_REAL) {
            fmu_log(inst, FMU_LOG_ERROR, "unknown vr %u is not a Float64 variable of the model", unknowns[k]);
            return false;
        }
    }
    for (size_t k = 0; k < nSeed; k++) {
        if (!isfinite(seed[k])) {
            fmu_log(inst, FMU_LOG_ERROR, "seed[%zu] = %g is not finite", k, seed[k]);
            return false;
        }
    }
    return true;
}

fmi3Status fmi3GetDirectionalDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                        const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                        size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
    BEGIN(fmi3GetDirectionalDerivative, 0)
    if (!derivative_arguments(inst, unknowns, nUnknowns, knowns, nKnowns, seed, nSeed, nKnowns, sensitivity,
                              nSensitivity, nUnknowns))
        return fmi3Error;
    /* Float64 value references are the Real indices of the table */
    return STATUS(fmu_directional(inst, unknowns, nUnknowns, knowns, nKnowns, seed, sensitivity));
}

/* seed^T J, one column of the Jacobian J = d unknowns / d knowns per known, from the same
 * forward tangents as the directional derivative */
fmi3Status fmi3GetAdjointDerivative(fmi3Instance instance, const fmi3ValueReference unknowns[], size_t nUnknowns,
                                    const fmi3ValueReference knowns[], size_t nKnowns, const fmi3Float64 seed[],
                                    size_t nSeed, fmi3Float64 sensitivity[], size_t nSensitivity) {
    BEGIN(fmi3GetAdjointDerivative, 0)
    if (!derivative_arguments(inst, unknowns, nUnknowns, knowns, nKnowns, seed, nSeed, nUnknowns, sensitivity,
                              nSensitivity, nKnowns))
        return fmi3Error;
    return STATUS(fmu_adjoint(inst, unknowns, nUnknowns, knowns, nKnowns, seed, sensitivity));
}

/* ---- Model Exchange ---- */

fmi3Status fmi3EnterContinuousTimeMode(fmi3Instance instance) {
    CALL(fmi3EnterContinuousTimeMode, ME_ONLY, fmu_enter_continuous_time_mode(inst))
}

fmi3Status fmi3CompletedIntegratorStep(fmi3Instance instance, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi3Boolean *enterEventMode, fmi3Boolean *terminateSimulation) {
    CALL(fmi3CompletedIntegratorStep, ME_ONLY,
         fmu_completed_integrator_step(inst, noSetFMUStatePriorToCurrentPoint, enterEventMode, terminateSimulation,
                                       sizeof(fmi3Boolean)))
}

fmi3Status fmi3SetTime(fmi3Instance instance, fmi3Float64 time) { CALL(fmi3SetTime, ME_ONLY, fmu_set_time(inst, time)) }

fmi3Status fmi3SetContinuousStates(fmi3Instance instance, const fmi3Float64 continuousStates[],
                                   size_t nContinuousStates) {
    CALL(fmi3SetContinuousStates, ME_ONLY,
         fmu_set_continuous_states(inst, continuousStates, nContinuousStates, "continuousStates"))
}

fmi3Status fmi3GetContinuousStateDerivatives(fmi3Instance instance, fmi3Float64 derivatives[],
                                             size_t nContinuousStates) {
    CALL(fmi3GetContinuousStateDerivatives, ME_ONLY, fmu_get_state_derivatives(inst, derivatives, nContinuousStates))
}

fmi3Status fmi3GetEventIndicators(fmi3Instance instance, fmi3Float64 eventIndicators[], size_t nEventIndicators) {
    CALL(fmi3GetEventIndicators, ME_ONLY,
         fmu_get_event_indicators(inst, eventIndicators, nEventIndicators, "nEventIndicators"))
}

fmi3Status fmi3GetContinuousStates(fmi3Instance instance, fmi3Float64 continuousStates[], size_t nContinuousStates) {
    CALL(fmi3GetContinuousStates, ME_ONLY,
         fmu_get_continuous_states(inst, continuousStates, nContinuousStates, "continuousStates"))
}

fmi3Status fmi3GetNominalsOfContinuousStates(fmi3Instance instance, fmi3Float64 nominals[],
                                             size_t nContinuousStates) {
    CALL(fmi3GetNominalsOfContinuousStates, ME_ONLY,
         fmu_get_state_nominals(inst, nominals, nContinuousStates, "nominals"))
}

fmi3Status fmi3GetNumberOfEventIndicators(fmi3Instance instance, size_t *nEventIndicators) {
    BEGIN(fmi3GetNumberOfEventIndicators, ME_ONLY)
    if (!nEventIndicators) return null_argument(inst, "nEventIndicators");
    *nEventIndicators = 0;
    return fmi3OK;
}

fmi3Status fmi3GetNumberOfContinuousStates(fmi3Instance instance, size_t *nContinuousStates) {
    BEGIN(fmi3GetNumberOfContinuousStates, ME_ONLY)
    if (!nContinuousStates) return null_argument(inst, "nContinuousStates");
    *nContinuousStates = inst->info->n_states;
    return fmi3OK;
}

/* ---- Co-Simulation ---- */

fmi3Status fmi3EnterStepMode(fmi3Instance instance) { CALL(fmi3EnterStepMode, CS_ONLY, fmu_enter_step_mode(inst)) }

fmi3Status fmi3GetOutputDerivatives(fmi3Instance instance, const fmi3ValueReference valueReferences[],
                                    size_t nValueReferences, const fmi3Int32 orders[], fmi3Float64 values[],
                                    size_t nValues) {
    BEGIN(fmi3GetOutputDerivatives, CS_ONLY)
    (void)valueReferences;
    (void)orders;
    (void)values;
    if (nValueReferences == 0 && nValues == 0) return fmi3OK;
    return STATUS(fmu_unsupported(inst, "maxOutputDerivativeOrder is 0"));
}

fmi3Status fmi3DoStep(fmi3Instance instance, fmi3Float64 currentCommunicationPoint,
                      fmi3Float64 communicationStepSize, fmi3Boolean noSetFMUStatePriorToCurrentPoint,
                      fmi3Boolean *eventHandlingNeeded, fmi3Boolean *terminateSimulation, fmi3Boolean *earlyReturn,
                      fmi3Float64 *lastSuccessfulTime) {
    BEGIN(fmi3DoStep, CS_ONLY)
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!eventHandlingNeeded) return null_argument(inst, "eventHandlingNeeded");
    if (!terminateSimulation) return null_argument(inst, "terminateSimulation");
    if (!earlyReturn) return null_argument(inst, "earlyReturn");
    if (!lastSuccessfulTime) return null_argument(inst, "lastSuccessfulTime");
    /* refused arguments leave the outputs as they were */
    if (!fmu_step_arguments_valid(inst, currentCommunicationPoint, communicationStepSize)) return fmi3Error;
    /* no events, never an early return, never a request to stop */
    *eventHandlingNeeded = *terminateSimulation = *earlyReturn = fmi3False;
    const FmuStatus status = fmu_do_step(inst, currentCommunicationPoint, communicationStepSize);
    *lastSuccessfulTime = inst->last_successful_time;
    return STATUS(status);
}
