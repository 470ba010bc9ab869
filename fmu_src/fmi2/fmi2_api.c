/* The FMI 2.0 API (Model Exchange and Co-Simulation) over the framework core.
 *
 * Every function first checks its instance pointer and the life-cycle state
 * against the mask of states in which FMI 2.0 allows the call (one table below);
 * a refused call returns fmi2Error with a message naming the function and leaves
 * the instance unchanged. A failure of the model itself (invalid parameters, a
 * failed integration step) moves the instance to the error state, from which only
 * getters, fmi2Reset and fmi2FreeInstance are accepted. */
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmu_instance.h"
#include "fmu_state.h"

/* ---- where each call is allowed (FMI 2.0 state machines, sections 3.2.3 and 4.2.4) ---- */

#define ANY_LIVE_STATE                                                                            \
    (FMU_INSTANTIATED | FMU_INITIALIZATION_MODE | FMU_EVENT_MODE | FMU_CONTINUOUS_TIME_MODE |   \
     FMU_STEP_COMPLETE | FMU_STEP_FAILED | FMU_STEP_CANCELED | FMU_TERMINATED | FMU_ERROR)
#define AFTER_INSTANTIATION (ANY_LIVE_STATE & ~FMU_INSTANTIATED)

#define MASK_fmi2SetDebugLogging ANY_LIVE_STATE
#define MASK_fmi2SetupExperiment FMU_INSTANTIATED
#define MASK_fmi2EnterInitializationMode FMU_INSTANTIATED
#define MASK_fmi2ExitInitializationMode FMU_INITIALIZATION_MODE
#define MASK_fmi2Terminate (FMU_EVENT_MODE | FMU_CONTINUOUS_TIME_MODE | FMU_STEP_COMPLETE | FMU_STEP_FAILED)
#define MASK_fmi2Reset ANY_LIVE_STATE
#define MASK_fmi2GetReal AFTER_INSTANTIATION
#define MASK_fmi2GetInteger AFTER_INSTANTIATION
#define MASK_fmi2GetBoolean AFTER_INSTANTIATION
#define MASK_fmi2GetString AFTER_INSTANTIATION
#define MASK_fmi2SetReal                                                                          \
    (FMU_INSTANTIATED | FMU_INITIALIZATION_MODE | FMU_EVENT_MODE | FMU_CONTINUOUS_TIME_MODE |   \
     FMU_STEP_COMPLETE)
#define MASK_fmi2SetInteger (FMU_INSTANTIATED | FMU_INITIALIZATION_MODE | FMU_EVENT_MODE | FMU_STEP_COMPLETE)
#define MASK_fmi2SetBoolean MASK_fmi2SetInteger
#define MASK_fmi2SetString MASK_fmi2SetInteger
#define MASK_fmi2GetFMUstate ANY_LIVE_STATE
#define MASK_fmi2SetFMUstate ANY_LIVE_STATE
#define MASK_fmi2FreeFMUstate ANY_LIVE_STATE
#define MASK_fmi2SerializedFMUstateSize ANY_LIVE_STATE
#define MASK_fmi2SerializeFMUstate ANY_LIVE_STATE
#define MASK_fmi2DeSerializeFMUstate ANY_LIVE_STATE
#define MASK_fmi2GetDirectionalDerivative AFTER_INSTANTIATION
#define MASK_fmi2EnterEventMode (FMU_EVENT_MODE | FMU_CONTINUOUS_TIME_MODE)
#define MASK_fmi2NewDiscreteStates FMU_EVENT_MODE
#define MASK_fmi2EnterContinuousTimeMode FMU_EVENT_MODE
#define MASK_fmi2CompletedIntegratorStep FMU_CONTINUOUS_TIME_MODE
#define MASK_fmi2SetTime (FMU_EVENT_MODE | FMU_CONTINUOUS_TIME_MODE)
#define MASK_fmi2SetContinuousStates FMU_CONTINUOUS_TIME_MODE
#define MASK_fmi2GetDerivatives                                                                   \
    (FMU_INITIALIZATION_MODE | FMU_EVENT_MODE | FMU_CONTINUOUS_TIME_MODE | FMU_TERMINATED | FMU_ERROR)
#define MASK_fmi2GetEventIndicators MASK_fmi2GetDerivatives
#define MASK_fmi2GetContinuousStates MASK_fmi2GetDerivatives
#define MASK_fmi2GetNominalsOfContinuousStates                                                    \
    (FMU_INSTANTIATED | FMU_EVENT_MODE | FMU_CONTINUOUS_TIME_MODE | FMU_TERMINATED | FMU_ERROR)
#define MASK_fmi2SetRealInputDerivatives (FMU_INSTANTIATED | FMU_INITIALIZATION_MODE | FMU_STEP_COMPLETE)
#define MASK_fmi2GetRealOutputDerivatives                                                         \
    (FMU_STEP_COMPLETE | FMU_STEP_FAILED | FMU_STEP_CANCELED | FMU_TERMINATED | FMU_ERROR)
#define MASK_fmi2DoStep FMU_STEP_COMPLETE
#define MASK_fmi2CancelStep FMU_STEP_CANCELED
#define MASK_fmi2GetStatus (FMU_STEP_COMPLETE | FMU_STEP_FAILED | FMU_STEP_CANCELED | FMU_TERMINATED)
#define MASK_fmi2GetRealStatus MASK_fmi2GetStatus
#define MASK_fmi2GetIntegerStatus MASK_fmi2GetStatus
#define MASK_fmi2GetBooleanStatus MASK_fmi2GetStatus
#define MASK_fmi2GetStringStatus MASK_fmi2GetStatus

/* Functions of one interface type only. */
#define ME_ONLY FMU_ME_ONLY
#define CS_ONLY FMU_CS_ONLY

/* Enter an API function: resolve the instance, name the call, check the state.
 * Returns fmi2Error from the caller when the call is not allowed. */
#define BEGIN(function, only)                                                                     \
    FmuInstance *inst = (FmuInstance *)c;                                                          \
    if (!inst) return fmi2Error;                                                                   \
    inst->call = #function;                                                                        \
    if (!allowed(inst, MASK_##function, only)) return fmi2Error;

/* the current state, in the words of FMI 2.0 */
static const char *state_name(FmuState state) {
    switch (state) {
    case FMU_INSTANTIATED: return "the instantiated state";
    case FMU_INITIALIZATION_MODE: return "initialization mode";
    case FMU_EVENT_MODE: return "event mode";
    case FMU_CONTINUOUS_TIME_MODE: return "continuous-time mode";
    case FMU_STEP_COMPLETE: return "the step-complete state";
    case FMU_TERMINATED: return "the terminated state";
    case FMU_ERROR: return "the error state (call fmi2Reset or fmi2FreeInstance)";
    default: return "this state";
    }
}

static inline bool allowed(FmuInstance *inst, unsigned mask, FmuInterfaceOnly only) {
    return fmu_call_allowed(inst, mask, only, state_name);
}

/* A failure of the model: the simulation cannot go on with this instance. */
static fmi2Status model_failed(FmuInstance *inst) {
    inst->state = FMU_ERROR;
    return fmi2Error;
}

static fmi2Status unsupported(FmuInstance *inst, const char *what) {
    fmu_log(inst, FMU_LOG_ERROR, "not supported: %s", what);
    return fmi2Error;
}

/* an argument the call needs: log its name when it is NULL */
static bool not_null(FmuInstance *inst, const void *pointer, const char *name) {
    if (pointer) return true;
    fmu_log(inst, FMU_LOG_ERROR, "%s is NULL", name);
    return false;
}

/* ---- logging ---- */

typedef struct {
    fmi2CallbackFunctions callbacks;
} Fmi2Environment;

static void fmi2_log_sink(void *env, const char *instance_name, FmuLogLevel level,
                          const char *category, const char *message) {
    const fmi2CallbackFunctions *cb = env;
    if (!cb->logger) return;
    fmi2Status status = level == FMU_LOG_ERROR ? fmi2Error : level == FMU_LOG_WARNING ? fmi2Warning : fmi2OK;
    /* pass the message as an argument: it may contain '%' */
    cb->logger(cb->componentEnvironment, instance_name, status, category, "%s", message);
}

/* ---- inquiry, creation, destruction ---- */

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean loggingOn, size_t nCategories,
                               const fmi2String categories[]) {
    BEGIN(fmi2SetDebugLogging, 0)
    if (nCategories > 0 && !categories) {
        fmu_log(inst, FMU_LOG_ERROR, "categories is NULL but nCategories = %zu", nCategories);
        return fmi2Error;
    }
    /* check every category before changing anything */
    for (size_t k = 0; k < nCategories; k++) {
        bool known = false;
        for (size_t j = 0; categories[k] && j < inst->info->n_log_categories; j++)
            known = known || strcmp(categories[k], inst->info->log_categories[j]) == 0;
        if (!known) {
            fmu_log(inst, FMU_LOG_ERROR, "unknown log category \"%s\"", categories[k] ? categories[k] : "(NULL)");
            return fmi2Error;
        }
    }
    inst->logging_on = loggingOn != fmi2False;
    if (nCategories == 0) {
        for (size_t k = 0; k < inst->info->n_log_categories; k++)
            fmu_enable_log_category(inst, inst->info->log_categories[k], true);
    } else {
        /* only the listed categories */
        for (size_t k = 0; k < inst->info->n_log_categories; k++) {
            bool listed = false;
            for (size_t j = 0; j < nCategories; j++)
                listed = listed || strcmp(categories[j], inst->info->log_categories[k]) == 0;
            fmu_enable_log_category(inst, inst->info->log_categories[k], listed);
        }
    }
    return fmi2OK;
}

/* Log through the importer's logger before an instance exists. */
static void log_without_instance(const fmi2CallbackFunctions *functions, fmi2String instanceName,
                                 const char *message) {
    if (functions && functions->logger)
        functions->logger(functions->componentEnvironment, instanceName ? instanceName : "?",
                          fmi2Error, "logStatusError", "fmi2Instantiate: %s", message);
}

fmi2Component fmi2Instantiate(fmi2String instanceName, fmi2Type fmuType, fmi2String fmuGUID,
                              fmi2String fmuResourceLocation, const fmi2CallbackFunctions *functions,
                              fmi2Boolean visible, fmi2Boolean loggingOn) {
    const FmuModelInfo *info = &fmu_model_info;
    (void)fmuResourceLocation;
    (void)visible;
    if (!functions || !functions->allocateMemory || !functions->freeMemory) {
        log_without_instance(functions, instanceName, "the callback functions or their memory allocators are NULL");
        return NULL;
    }
    if (!instanceName || !instanceName[0]) {
        log_without_instance(functions, instanceName, "instanceName must be a non-empty string");
        return NULL;
    }
    if (!fmuGUID || strcmp(fmuGUID, info->guid) != 0) {
        char message[256];
        snprintf(message, sizeof message, "GUID \"%s\" does not match this FMU's \"%s\"",
                 fmuGUID ? fmuGUID : "(NULL)", info->guid);
        log_without_instance(functions, instanceName, message);
        return NULL;
    }
    if ((fmuType == fmi2ModelExchange && !info->model_exchange) ||
        (fmuType == fmi2CoSimulation && !info->co_simulation) ||
        (fmuType != fmi2ModelExchange && fmuType != fmi2CoSimulation)) {
        log_without_instance(functions, instanceName, "this FMU does not provide the requested interface type");
        return NULL;
    }

    /* the callbacks live in the instance's own memory: the importer's struct may be temporary */
    Fmi2Environment *env = functions->allocateMemory(1, sizeof *env);
    if (!env) {
        log_without_instance(functions, instanceName, "out of memory");
        return NULL;
    }
    env->callbacks = *functions;
    FmuAllocator allocator = {functions->allocateMemory, functions->freeMemory};
    FmuInstance *inst = fmu_instance_new(instanceName, fmuType == fmi2CoSimulation, allocator,
                                         fmi2_log_sink, &env->callbacks, loggingOn != fmi2False);
    if (!inst) {
        functions->freeMemory(env);
        log_without_instance(functions, instanceName, "out of memory");
        return NULL;
    }
    inst->call = "fmi2Instantiate";
    fmu_log(inst, FMU_LOG_CALL, "instance of %s created for %s", info->model_identifier,
            inst->co_simulation ? "Co-Simulation" : "Model Exchange");
    return inst;
}

void fmi2FreeInstance(fmi2Component c) {
    FmuInstance *inst = (FmuInstance *)c;
    if (!inst) return;
    inst->call = "fmi2FreeInstance";
    if (!allowed(inst, ANY_LIVE_STATE, FMU_ANY_INTERFACE)) return;
    void (*release)(void *) = inst->allocator.release;
    Fmi2Environment *env = inst->log_env;
    fmu_instance_free(inst);
    release(env);
}

/* ---- initialization, termination, reset ---- */

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    BEGIN(fmi2SetupExperiment, 0)
    const bool ok = fmu_setup_experiment(inst, toleranceDefined != fmi2False, tolerance, startTime,
                                         stopTimeDefined != fmi2False, stopTime);
    return ok ? fmi2OK : fmi2Error;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    BEGIN(fmi2EnterInitializationMode, 0)
    inst->state = FMU_INITIALIZATION_MODE;
    return fmi2OK;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    BEGIN(fmi2ExitInitializationMode, 0)
    if (!fmu_update(inst)) return model_failed(inst);
    inst->last_successful_time = inst->time;
    inst->state = inst->co_simulation ? FMU_STEP_COMPLETE : FMU_EVENT_MODE;
    return fmi2OK;
}

fmi2Status fmi2Terminate(fmi2Component c) {
    BEGIN(fmi2Terminate, 0)
    inst->state = FMU_TERMINATED;
    return fmi2OK;
}

fmi2Status fmi2Reset(fmi2Component c) {
    BEGIN(fmi2Reset, 0)
    fmu_instance_reset(inst);
    return fmi2OK;
}

/* ---- getting and setting values ---- */

/* May variable v be written in the instance's current state? (FMI 2.0, 3.2.3 / 4.2.4) */
static bool settable(const FmuInstance *inst, const FmuVariable *v) {
    const bool input = v->causality == FMU_INPUT;
    const bool has_start = v->initial == FMU_EXACT || v->initial == FMU_APPROX || input;
    if (v->variability == FMU_CONSTANT) return false;
    switch (inst->state) {
    case FMU_INSTANTIATED:
    case FMU_INITIALIZATION_MODE: return has_start;
    case FMU_EVENT_MODE:
    case FMU_STEP_COMPLETE: return input || (v->causality == FMU_PARAMETER && v->variability == FMU_TUNABLE);
    case FMU_CONTINUOUS_TIME_MODE: return input && v->variability == FMU_CONTINUOUS;
    default: return false;
    }
}

static const char *causality_name(FmuCausality causality) {
    static const char *const names[] = {"parameter", "calculatedParameter", "input", "output",
                                        "local", "independent"};
    return names[causality];
}

static const char *variability_name(FmuVariability variability) {
    static const char *const names[] = {"constant", "fixed", "tunable", "discrete", "continuous"};
    return names[variability];
}

static const char *type_name(FmuType type) {
    return type == FMU_REAL ? "Real" : type == FMU_INTEGER ? "Integer" : "Boolean";
}

/* Resolve and check all value references before anything is read or written, so a
 * refused call changes nothing. */
static bool check_references(FmuInstance *inst, FmuType type, const fmi2ValueReference vr[],
                             size_t nvr, const void *values, bool for_setting) {
    if (nvr == 0) return true;
    if (!vr || !values) {
        fmu_log(inst, FMU_LOG_ERROR, "%s is NULL with nvr = %zu", !vr ? "vr" : "value", nvr);
        return false;
    }
    for (size_t k = 0; k < nvr; k++) {
        const FmuVariable *v = fmu_variable(inst, type, vr[k]);
        if (!v) {
            fmu_log(inst, FMU_LOG_ERROR, "unknown %s value reference %u", type_name(type), vr[k]);
            return false;
        }
        if (for_setting && !settable(inst, v)) {
            fmu_log(inst, FMU_LOG_ERROR, "variable %s (vr %u, causality %s, variability %s) cannot be set in this state",
                    v->name, vr[k], causality_name(v->causality), variability_name(v->variability));
            return false;
        }
    }
    return true;
}

/* Values that depend on others are brought up to date before they are read, in every
 * state (after fmi2Terminate the final values must be readable). When they cannot be
 * computed the read fails rather than hand out stale or non-finite numbers. */
static fmi2Status update_for_reading(FmuInstance *inst, FmuType type, const fmi2ValueReference vr[], size_t nvr) {
    bool calculated = false;
    for (size_t k = 0; k < nvr && !calculated; k++) {
        const FmuVariable *v = fmu_variable(inst, type, vr[k]);
        calculated = v->initial == FMU_CALCULATED || v->causality == FMU_CALCULATED_PARAMETER;
    }
    if (!calculated || fmu_update(inst)) return fmi2OK;
    return model_failed(inst);
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    BEGIN(fmi2GetReal, 0)
    if (!check_references(inst, FMU_REAL, vr, nvr, value, false)) return fmi2Error;
    if (update_for_reading(inst, FMU_REAL, vr, nvr) != fmi2OK) return fmi2Error;
    for (size_t k = 0; k < nvr; k++) value[k] = inst->values.real[vr[k]];
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    BEGIN(fmi2GetInteger, 0)
    if (!check_references(inst, FMU_INTEGER, vr, nvr, value, false)) return fmi2Error;
    if (update_for_reading(inst, FMU_INTEGER, vr, nvr) != fmi2OK) return fmi2Error;
    for (size_t k = 0; k < nvr; k++) value[k] = inst->values.integer[vr[k]];
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    BEGIN(fmi2GetBoolean, 0)
    if (!check_references(inst, FMU_BOOLEAN, vr, nvr, value, false)) return fmi2Error;
    if (update_for_reading(inst, FMU_BOOLEAN, vr, nvr) != fmi2OK) return fmi2Error;
    for (size_t k = 0; k < nvr; k++) value[k] = inst->values.boolean[vr[k]];
    return fmi2OK;
}

/* the models here have no String variables: every String access with nvr > 0 is refused */
static fmi2Status no_strings(FmuInstance *inst, const fmi2ValueReference vr[], const void *value) {
    if (!vr || !value)
        fmu_log(inst, FMU_LOG_ERROR, "%s is NULL", !vr ? "vr" : "value");
    else
        fmu_log(inst, FMU_LOG_ERROR, "unknown String value reference %u: this FMU has no String variables", vr[0]);
    return fmi2Error;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    BEGIN(fmi2GetString, 0)
    if (nvr == 0) return fmi2OK;
    return no_strings(inst, vr, value);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    BEGIN(fmi2SetReal, 0)
    if (!check_references(inst, FMU_REAL, vr, nvr, value, true)) return fmi2Error;
    /* inputs and states must be finite at once; parameters are judged as a whole in
     * fmi2ExitInitializationMode, where their relations are known */
    for (size_t k = 0; k < nvr; k++) {
        const FmuVariable *v = fmu_variable(inst, FMU_REAL, vr[k]);
        if (v->causality != FMU_PARAMETER && !isfinite(value[k])) {
            fmu_log(inst, FMU_LOG_ERROR, "%s = %g refused: the value must be finite", v->name, value[k]);
            return fmi2Error;
        }
    }
    for (size_t k = 0; k < nvr; k++) {
        inst->values.real[vr[k]] = value[k];
        fmu_touch(inst, fmu_variable(inst, FMU_REAL, vr[k]));
    }
    /* a tunable parameter changed after initialization takes effect now */
    if ((inst->state & (FMU_EVENT_MODE | FMU_STEP_COMPLETE)) && inst->parameters_dirty)
        if (!fmu_update(inst)) return model_failed(inst);
    return fmi2OK;
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    BEGIN(fmi2SetInteger, 0)
    if (!check_references(inst, FMU_INTEGER, vr, nvr, value, true)) return fmi2Error;
    for (size_t k = 0; k < nvr; k++) {
        inst->values.integer[vr[k]] = value[k];
        fmu_touch(inst, fmu_variable(inst, FMU_INTEGER, vr[k]));
    }
    if ((inst->state & (FMU_EVENT_MODE | FMU_STEP_COMPLETE)) && inst->parameters_dirty)
        if (!fmu_update(inst)) return model_failed(inst);
    return fmi2OK;
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    BEGIN(fmi2SetBoolean, 0)
    if (!check_references(inst, FMU_BOOLEAN, vr, nvr, value, true)) return fmi2Error;
    for (size_t k = 0; k < nvr; k++) {
        inst->values.boolean[vr[k]] = value[k] != fmi2False;
        fmu_touch(inst, fmu_variable(inst, FMU_BOOLEAN, vr[k]));
    }
    if ((inst->state & (FMU_EVENT_MODE | FMU_STEP_COMPLETE)) && inst->parameters_dirty)
        if (!fmu_update(inst)) return model_failed(inst);
    return fmi2OK;
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    BEGIN(fmi2SetString, 0)
    if (nvr == 0) return fmi2OK;
    return no_strings(inst, vr, value);
}

/* ---- FMU state (fmu_state.h: an fmi2FMUstate is an FmuSnapshot) ---- */

static bool state_supported(FmuInstance *inst) {
    if (inst->info->can_get_and_set_state) return true;
    fmu_log(inst, FMU_LOG_ERROR, "not supported: canGetAndSetFMUstate is false");
    return false;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    BEGIN(fmi2GetFMUstate, 0)
    if (!state_supported(inst) || !not_null(inst, FMUstate, "FMUstate")) return fmi2Error;
    /* the snapshot holds current values, not those of before the last set */
    if (inst->state != FMU_INSTANTIATED && inst->state != FMU_ERROR && !fmu_update(inst)) return model_failed(inst);
    FmuSnapshot *snapshot = *FMUstate;
    if (!fmu_snapshot_take(inst, &snapshot)) return fmi2Error;
    *FMUstate = snapshot;
    return fmi2OK;
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    BEGIN(fmi2SetFMUstate, 0)
    if (!state_supported(inst) || !not_null(inst, FMUstate, "FMUstate")) return fmi2Error;
    return fmu_snapshot_restore(inst, FMUstate) ? fmi2OK : fmi2Error;
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    BEGIN(fmi2FreeFMUstate, 0)
    if (!state_supported(inst) || !not_null(inst, FMUstate, "FMUstate")) return fmi2Error;
    FmuSnapshot *snapshot = *FMUstate;
    fmu_snapshot_free(inst, &snapshot);
    *FMUstate = NULL;
    return fmi2OK;
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    BEGIN(fmi2SerializedFMUstateSize, 0)
    if (!state_supported(inst) || !not_null(inst, FMUstate, "FMUstate") || !not_null(inst, size, "size"))
        return fmi2Error;
    *size = ((const FmuSnapshot *)FMUstate)->size;
    return fmi2OK;
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    BEGIN(fmi2SerializeFMUstate, 0)
    if (!state_supported(inst) || !not_null(inst, FMUstate, "FMUstate") ||
        !not_null(inst, serializedState, "serializedState"))
        return fmi2Error;
    return fmu_snapshot_serialize(inst, FMUstate, (unsigned char *)serializedState, size) ? fmi2OK : fmi2Error;
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    BEGIN(fmi2DeSerializeFMUstate, 0)
    if (!state_supported(inst) || !not_null(inst, FMUstate, "FMUstate")) return fmi2Error;
    FmuSnapshot *snapshot = *FMUstate;
    if (!fmu_snapshot_deserialize(inst, (const unsigned char *)serializedState, size, &snapshot)) return fmi2Error;
    *FMUstate = snapshot;
    return fmi2OK;
}

/* ---- directional derivatives ---- */

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    BEGIN(fmi2GetDirectionalDerivative, 0)
    const FmuModelInfo *info = inst->info;
    if (!info->provides_directional_derivative) return unsupported(inst, "providesDirectionalDerivative is false");
    if ((nKnown > 0 && (!vKnown_ref || !dvKnown)) || (nUnknown > 0 && (!vUnknown_ref || !dvUnknown))) {
        fmu_log(inst, FMU_LOG_ERROR, "NULL array with nKnown = %zu, nUnknown = %zu", nKnown, nUnknown);
        return fmi2Error;
    }
    memset(inst->seed, 0, info->n_real * sizeof *inst->seed);
    for (size_t k = 0; k < nKnown; k++) {
        const FmuVariable *v = fmu_variable(inst, FMU_REAL, vKnown_ref[k]);
        bool state = false;
        for (size_t i = 0; v && i < info->n_states; i++) state = state || info->state_vr[i] == v->vr;
        if (!v || !(state || v->causality == FMU_INPUT)) {
            fmu_log(inst, FMU_LOG_ERROR, "known vr %u is not a continuous state or input", vKnown_ref[k]);
            return fmi2Error;
        }
        if (!isfinite(dvKnown[k])) {
            fmu_log(inst, FMU_LOG_ERROR, "seed dvKnown[%zu] = %g for %s is not finite", k, dvKnown[k], v->name);
            return fmi2Error;
        }
        inst->seed[v->vr] += dvKnown[k];
    }
    for (size_t k = 0; k < nUnknown; k++) {
        if (!fmu_variable(inst, FMU_REAL, vUnknown_ref[k])) {
            fmu_log(inst, FMU_LOG_ERROR, "unknown Real value reference %u", vUnknown_ref[k]);
            return fmi2Error;
        }
    }
    if (!fmu_directional_derivative(inst, inst->seed, inst->tangent, true)) return model_failed(inst);
    for (size_t k = 0; k < nUnknown; k++) dvUnknown[k] = inst->tangent[vUnknown_ref[k]];
    return fmi2OK;
}

/* ---- Model Exchange ---- */

fmi2Status fmi2EnterEventMode(fmi2Component c) {
    BEGIN(fmi2EnterEventMode, ME_ONLY)
    inst->state = FMU_EVENT_MODE;
    return fmi2OK;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *eventInfo) {
    BEGIN(fmi2NewDiscreteStates, ME_ONLY)
    if (!not_null(inst, eventInfo, "eventInfo")) return fmi2Error;
    /* no discrete states, no time or state events */
    eventInfo->newDiscreteStatesNeeded = fmi2False;
    eventInfo->terminateSimulation = fmi2False;
    eventInfo->nominalsOfContinuousStatesChanged = fmi2False;
    eventInfo->valuesOfContinuousStatesChanged = fmi2False;
    eventInfo->nextEventTimeDefined = fmi2False;
    eventInfo->nextEventTime = 0.0;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    BEGIN(fmi2EnterContinuousTimeMode, ME_ONLY)
    inst->state = FMU_CONTINUOUS_TIME_MODE;
    return fmi2OK;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation) {
    BEGIN(fmi2CompletedIntegratorStep, ME_ONLY)
    (void)noSetFMUStatePriorToCurrentPoint;
    if (!enterEventMode || !terminateSimulation) {
        fmu_log(inst, FMU_LOG_ERROR, "%s is NULL", !enterEventMode ? "enterEventMode" : "terminateSimulation");
        return fmi2Error;
    }
    *enterEventMode = fmi2False;
    *terminateSimulation = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) {
    BEGIN(fmi2SetTime, ME_ONLY)
    return fmu_set_time(inst, time) ? fmi2OK : fmi2Error;
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    BEGIN(fmi2SetContinuousStates, ME_ONLY)
    return fmu_set_continuous_states(inst, x, nx, "x") ? fmi2OK : fmi2Error;
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx) {
    BEGIN(fmi2GetDerivatives, ME_ONLY)
    if (!fmu_state_array_valid(inst, derivatives, nx, "derivatives")) return fmi2Error;
    return fmu_get_derivatives(inst, derivatives) ? fmi2OK : model_failed(inst);
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni) {
    BEGIN(fmi2GetEventIndicators, ME_ONLY)
    (void)eventIndicators;
    if (ni != 0) {
        fmu_log(inst, FMU_LOG_ERROR, "ni = %zu, but this model has no event indicators", ni);
        return fmi2Error;
    }
    return fmi2OK;
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    BEGIN(fmi2GetContinuousStates, ME_ONLY)
    return fmu_get_continuous_states(inst, x, nx, "x") ? fmi2OK : fmi2Error;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) {
    BEGIN(fmi2GetNominalsOfContinuousStates, ME_ONLY)
    return fmu_get_state_nominals(inst, x_nominal, nx, "x_nominal") ? fmi2OK : fmi2Error;
}

/* ---- Co-Simulation ---- */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    BEGIN(fmi2SetRealInputDerivatives, CS_ONLY)
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return unsupported(inst, "canInterpolateInputs is false");
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    BEGIN(fmi2GetRealOutputDerivatives, CS_ONLY)
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return unsupported(inst, "maxOutputDerivativeOrder is 0");
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentCommunicationPoint) {
    BEGIN(fmi2DoStep, CS_ONLY)
    (void)noSetFMUStatePriorToCurrentCommunicationPoint;
    const double t = currentCommunicationPoint, h = communicationStepSize;
    if (!fmu_step_arguments_valid(inst, t, h)) return fmi2Error;
    inst->time = t;
    switch (fmu_advance(inst, h)) {
    case FMU_ADVANCED: return fmi2OK;
    case FMU_ADVANCED_WITH_WARNING: return fmi2Warning;
    default: return model_failed(inst);
    }
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    BEGIN(fmi2CancelStep, CS_ONLY)
    return unsupported(inst, "canRunAsynchronuously is false: there is no step to cancel");
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    BEGIN(fmi2GetStatus, CS_ONLY)
    (void)s;
    (void)value;
    return unsupported(inst, "fmi2GetStatus: steps never run asynchronously");
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    BEGIN(fmi2GetRealStatus, CS_ONLY)
    if (!not_null(inst, value, "value")) return fmi2Error;
    if (s != fmi2LastSuccessfulTime) return unsupported(inst, "only fmi2LastSuccessfulTime is a Real status");
    *value = inst->last_successful_time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    BEGIN(fmi2GetIntegerStatus, CS_ONLY)
    (void)s;
    (void)value;
    return unsupported(inst, "there is no Integer status");
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    BEGIN(fmi2GetBooleanStatus, CS_ONLY)
    if (!not_null(inst, value, "value")) return fmi2Error;
    if (s != fmi2Terminated) return unsupported(inst, "only fmi2Terminated is a Boolean status");
    /* this FMU never asks to end the simulation: a failed step is an error, not a discard */
    *value = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    BEGIN(fmi2GetStringStatus, CS_ONLY)
    (void)s;
    (void)value;
    return unsupported(inst, "there is no String status");
}
