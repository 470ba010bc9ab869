/* The FMI 2.0 API (Model Exchange and Co-Simulation) over the FMI core (fmu_core.h).
 *
 * What is FMI 2.0's own stays here: the signatures, the mask of states in which FMI 2.0
 * allows each call (one table below, checked before anything else: a refused call returns
 * fmi2Error with a message naming the function and leaves the instance unchanged), the
 * value references numbered per type, and FMI 2.0's words for the core's messages. A
 * failure of the model itself (invalid parameters, a failed integration step) moves the
 * instance to the error state, from which only getters, fmi2Reset and fmi2FreeInstance
 * are accepted. */
#include <math.h>

#include "fmi2Functions.h"
#include "fmu_core.h"
#include "fmu_model_exchange.h"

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

/* Enter an API function (FMU_ENTER); returns fmi2Error from the caller when the call is
 * not allowed. */
#define BEGIN(function, only) FMU_ENTER(c, #function, MASK_##function, only, fmi2Error)

/* The body of an API function that is one expression of the core (FMU_CALL). */
#define CALL(function, only, expression) FMU_CALL(c, #function, MASK_##function, only, fmi2Status, expression)

/* the core's status is an fmi2Status */
FMU_STATUS_MATCHES(fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal);
#define STATUS(core_call) ((fmi2Status)(core_call))

/* FMI 2.0's words (FmuApi): the step-complete state, the error state, the FMU-state argument and
 * its capability flag, whether a refused set names the state */
static const FmuApi FMI2 = {"the step-complete state", "the error state (call fmi2Reset or fmi2FreeInstance)",
                            "FMUstate", "canGetAndSetFMUstate", false, ANY_LIVE_STATE};

/* ---- logging ---- */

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
    CALL(fmi2SetDebugLogging, 0, fmu_set_debug_logging(inst, loggingOn != fmi2False, nCategories, categories))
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
    char why[256];
    const char *refused = fmu_instantiation_refused(instanceName, fmuGUID, "GUID", why, sizeof why);
    (void)fmuResourceLocation;
    (void)visible;
    if (!functions || !functions->allocateMemory || !functions->freeMemory)
        refused = "the callback functions or their memory allocators are NULL";
    else if (!refused && ((fmuType == fmi2ModelExchange && !info->model_exchange) ||
                          (fmuType == fmi2CoSimulation && !info->co_simulation) ||
                          (fmuType != fmi2ModelExchange && fmuType != fmi2CoSimulation)))
        refused = "this FMU does not provide the requested interface type";
    if (refused) {
        log_without_instance(functions, instanceName, refused);
        return NULL;
    }
    /* the instance keeps its own copy of the callbacks: the importer's struct may be temporary */
    const FmuAllocator allocator = {functions->allocateMemory, functions->freeMemory};
    FmuInstance *inst = fmu_instantiate("fmi2Instantiate", instanceName, fmuType == fmi2CoSimulation, false, &FMI2,
                                        allocator, fmi2_log_sink, functions, sizeof *functions, loggingOn != fmi2False);
    if (!inst) log_without_instance(functions, instanceName, "out of memory");
    return inst;
}

void fmi2FreeInstance(fmi2Component c) { fmu_free_instance(c, "fmi2FreeInstance", ANY_LIVE_STATE); }

/* ---- initialization, termination, reset ---- */

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean toleranceDefined, fmi2Real tolerance,
                               fmi2Real startTime, fmi2Boolean stopTimeDefined, fmi2Real stopTime) {
    CALL(fmi2SetupExperiment, 0,
         fmu_setup_experiment(inst, toleranceDefined != fmi2False, tolerance, startTime, stopTimeDefined != fmi2False,
                              stopTime))
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c) {
    CALL(fmi2EnterInitializationMode, 0, fmu_enter_initialization_mode(inst))
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c) {
    CALL(fmi2ExitInitializationMode, 0, fmu_exit_initialization_mode(inst))
}

fmi2Status fmi2Terminate(fmi2Component c) { CALL(fmi2Terminate, 0, fmu_terminate(inst)) }

fmi2Status fmi2Reset(fmi2Component c) { CALL(fmi2Reset, 0, fmu_reset(inst)) }

/* ---- getting and setting values: FMI 2.0 numbers each type on its own ---- */

static const char *type_name(FmuType type) {
    return type == FMU_REAL ? "Real" : type == FMU_INTEGER ? "Integer" : "Boolean";
}

/* Resolve and check all value references before anything is read or written, so a
 * refused call changes nothing. For a read, bring the values up to date. */
static bool check_references(FmuInstance *inst, FmuType type, const fmi2ValueReference vr[],
                             size_t nvr, const void *values, bool for_setting) {
    bool calculated = false;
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
        if (for_setting && !fmu_settable(inst, v, vr[k])) return false;
        calculated = calculated || fmu_is_calculated(v);
    }
    return for_setting || fmu_ready_to_read(inst, calculated) == FMU_OK;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Real value[]) {
    BEGIN(fmi2GetReal, 0)
    if (!check_references(inst, FMU_REAL, vr, nvr, value, false)) return fmi2Error;
    for (size_t k = 0; k < nvr; k++) value[k] = inst->values.real[vr[k]];
    return fmi2OK;
}

fmi2Status fmi2GetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Integer value[]) {
    BEGIN(fmi2GetInteger, 0)
    if (!check_references(inst, FMU_INTEGER, vr, nvr, value, false)) return fmi2Error;
    for (size_t k = 0; k < nvr; k++) value[k] = inst->values.integer[vr[k]];
    return fmi2OK;
}

fmi2Status fmi2GetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2Boolean value[]) {
    BEGIN(fmi2GetBoolean, 0)
    if (!check_references(inst, FMU_BOOLEAN, vr, nvr, value, false)) return fmi2Error;
    for (size_t k = 0; k < nvr; k++) value[k] = inst->values.boolean[vr[k]];
    return fmi2OK;
}

/* the models here have no String variables: every String access with nvr > 0 is refused */
static fmi2Status no_strings(FmuInstance *inst, const fmi2ValueReference vr[], size_t nvr, const void *value) {
    if (nvr == 0) return fmi2OK;
    if (!vr || !value)
        fmu_log(inst, FMU_LOG_ERROR, "%s is NULL", !vr ? "vr" : "value");
    else
        fmu_log(inst, FMU_LOG_ERROR, "unknown String value reference %u: this FMU has no String variables", vr[0]);
    return fmi2Error;
}

fmi2Status fmi2GetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, fmi2String value[]) {
    BEGIN(fmi2GetString, 0)
    return no_strings(inst, vr, nvr, value);
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Real value[]) {
    BEGIN(fmi2SetReal, 0)
    if (!check_references(inst, FMU_REAL, vr, nvr, value, true)) return fmi2Error;
    for (size_t k = 0; k < nvr; k++)
        if (!fmu_real_acceptable(inst, fmu_variable(inst, FMU_REAL, vr[k]), value[k])) return fmi2Error;
    for (size_t k = 0; k < nvr; k++) fmu_write_real(inst, fmu_variable(inst, FMU_REAL, vr[k]), value[k]);
    return STATUS(fmu_values_written(inst));
}

fmi2Status fmi2SetInteger(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Integer value[]) {
    BEGIN(fmi2SetInteger, 0)
    if (!check_references(inst, FMU_INTEGER, vr, nvr, value, true)) return fmi2Error;
    for (size_t k = 0; k < nvr; k++) fmu_write_integer(inst, fmu_variable(inst, FMU_INTEGER, vr[k]), value[k]);
    return STATUS(fmu_values_written(inst));
}

fmi2Status fmi2SetBoolean(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2Boolean value[]) {
    BEGIN(fmi2SetBoolean, 0)
    if (!check_references(inst, FMU_BOOLEAN, vr, nvr, value, true)) return fmi2Error;
    for (size_t k = 0; k < nvr; k++)
        fmu_write_boolean(inst, fmu_variable(inst, FMU_BOOLEAN, vr[k]), value[k] != fmi2False);
    return STATUS(fmu_values_written(inst));
}

fmi2Status fmi2SetString(fmi2Component c, const fmi2ValueReference vr[], size_t nvr, const fmi2String value[]) {
    BEGIN(fmi2SetString, 0)
    return no_strings(inst, vr, nvr, value);
}

/* ---- FMU state (fmu_snapshot.c) ---- */

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    CALL(fmi2GetFMUstate, 0, fmu_get_fmu_state(inst, FMUstate))
}

fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate FMUstate) {
    CALL(fmi2SetFMUstate, 0, fmu_set_fmu_state(inst, FMUstate))
}

fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *FMUstate) {
    CALL(fmi2FreeFMUstate, 0, fmu_free_fmu_state(inst, FMUstate))
}

fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate FMUstate, size_t *size) {
    CALL(fmi2SerializedFMUstateSize, 0, fmu_serialized_fmu_state_size(inst, FMUstate, size))
}

fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate FMUstate, fmi2Byte serializedState[], size_t size) {
    CALL(fmi2SerializeFMUstate, 0, fmu_serialize_fmu_state(inst, FMUstate, (unsigned char *)serializedState, size))
}

fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte serializedState[], size_t size,
                                   fmi2FMUstate *FMUstate) {
    CALL(fmi2DeSerializeFMUstate, 0,
         fmu_deserialize_fmu_state(inst, (const unsigned char *)serializedState, size, FMUstate))
}

/* ---- directional derivatives ---- */

fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference vUnknown_ref[], size_t nUnknown,
                                        const fmi2ValueReference vKnown_ref[], size_t nKnown,
                                        const fmi2Real dvKnown[], fmi2Real dvUnknown[]) {
    BEGIN(fmi2GetDirectionalDerivative, 0)
    if (!inst->info->provides_directional_derivative)
        return STATUS(fmu_unsupported(inst, "providesDirectionalDerivative is false"));
    if ((nKnown > 0 && (!vKnown_ref || !dvKnown)) || (nUnknown > 0 && (!vUnknown_ref || !dvUnknown))) {
        fmu_log(inst, FMU_LOG_ERROR, "NULL array with nKnown = %zu, nUnknown = %zu", nKnown, nUnknown);
        return fmi2Error;
    }
    for (size_t k = 0; k < nKnown; k++) {
        const FmuVariable *v = fmu_variable(inst, FMU_REAL, vKnown_ref[k]);
        if (!v || !fmu_is_known(inst, v)) {
            fmu_log(inst, FMU_LOG_ERROR, "known vr %u is not a continuous state or input", vKnown_ref[k]);
            return fmi2Error;
        }
        if (!isfinite(dvKnown[k])) {
            fmu_log(inst, FMU_LOG_ERROR, "seed dvKnown[%zu] = %g for %s is not finite", k, dvKnown[k], v->name);
            return fmi2Error;
        }
    }
    for (size_t k = 0; k < nUnknown; k++) {
        if (!fmu_variable(inst, FMU_REAL, vUnknown_ref[k])) {
            fmu_log(inst, FMU_LOG_ERROR, "unknown Real value reference %u", vUnknown_ref[k]);
            return fmi2Error;
        }
    }
    return STATUS(fmu_directional(inst, vUnknown_ref, nUnknown, vKnown_ref, nKnown, dvKnown, dvUnknown));
}

/* ---- Model Exchange ---- */

fmi2Status fmi2EnterEventMode(fmi2Component c) { CALL(fmi2EnterEventMode, ME_ONLY, fmu_enter_event_mode(inst)) }

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *eventInfo) {
    BEGIN(fmi2NewDiscreteStates, ME_ONLY)
    if (!fmu_given(inst, eventInfo, "eventInfo")) return fmi2Error;
    /* no discrete states, no time or state events */
    const fmi2EventInfo nothing = {fmi2False, fmi2False, fmi2False, fmi2False, fmi2False, 0.0};
    *eventInfo = nothing;
    return fmi2OK;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) {
    CALL(fmi2EnterContinuousTimeMode, ME_ONLY, fmu_enter_continuous_time_mode(inst))
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSetFMUStatePriorToCurrentPoint,
                                       fmi2Boolean *enterEventMode, fmi2Boolean *terminateSimulation) {
    CALL(fmi2CompletedIntegratorStep, ME_ONLY,
         fmu_completed_integrator_step(inst, noSetFMUStatePriorToCurrentPoint != fmi2False, enterEventMode,
                                       terminateSimulation, sizeof(fmi2Boolean)))
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real time) { CALL(fmi2SetTime, ME_ONLY, fmu_set_time(inst, time)) }

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t nx) {
    CALL(fmi2SetContinuousStates, ME_ONLY, fmu_set_continuous_states(inst, x, nx, "x"))
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real derivatives[], size_t nx) {
    CALL(fmi2GetDerivatives, ME_ONLY, fmu_get_state_derivatives(inst, derivatives, nx))
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real eventIndicators[], size_t ni) {
    CALL(fmi2GetEventIndicators, ME_ONLY, fmu_get_event_indicators(inst, eventIndicators, ni, "ni"))
}

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t nx) {
    CALL(fmi2GetContinuousStates, ME_ONLY, fmu_get_continuous_states(inst, x, nx, "x"))
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x_nominal[], size_t nx) {
    CALL(fmi2GetNominalsOfContinuousStates, ME_ONLY, fmu_get_state_nominals(inst, x_nominal, nx, "x_nominal"))
}

/* ---- Co-Simulation ---- */

fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                       const fmi2Integer order[], const fmi2Real value[]) {
    BEGIN(fmi2SetRealInputDerivatives, CS_ONLY)
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return STATUS(fmu_unsupported(inst, "canInterpolateInputs is false"));
}

fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t nvr,
                                        const fmi2Integer order[], fmi2Real value[]) {
    BEGIN(fmi2GetRealOutputDerivatives, CS_ONLY)
    (void)vr;
    (void)nvr;
    (void)order;
    (void)value;
    return STATUS(fmu_unsupported(inst, "maxOutputDerivativeOrder is 0"));
}

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real currentCommunicationPoint, fmi2Real communicationStepSize,
                      fmi2Boolean noSetFMUStatePriorToCurrentCommunicationPoint) {
    BEGIN(fmi2DoStep, CS_ONLY)
    (void)noSetFMUStatePriorToCurrentCommunicationPoint;
    return STATUS(fmu_do_step(inst, currentCommunicationPoint, communicationStepSize));
}

fmi2Status fmi2CancelStep(fmi2Component c) {
    CALL(fmi2CancelStep, CS_ONLY, fmu_unsupported(inst, "canRunAsynchronuously is false: there is no step to cancel"))
}

/* a status this FMU does not have: the kind and the value do not matter */
static FmuStatus no_status(FmuInstance *inst, fmi2StatusKind s, const void *value, const char *why) {
    (void)s;
    (void)value;
    return fmu_unsupported(inst, why);
}

fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind s, fmi2Status *value) {
    CALL(fmi2GetStatus, CS_ONLY, no_status(inst, s, value, "fmi2GetStatus: steps never run asynchronously"))
}

fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind s, fmi2Real *value) {
    BEGIN(fmi2GetRealStatus, CS_ONLY)
    if (!fmu_given(inst, value, "value")) return fmi2Error;
    if (s != fmi2LastSuccessfulTime)
        return STATUS(fmu_unsupported(inst, "only fmi2LastSuccessfulTime is a Real status"));
    *value = inst->last_successful_time;
    return fmi2OK;
}

fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind s, fmi2Integer *value) {
    CALL(fmi2GetIntegerStatus, CS_ONLY, no_status(inst, s, value, "there is no Integer status"))
}

fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind s, fmi2Boolean *value) {
    BEGIN(fmi2GetBooleanStatus, CS_ONLY)
    if (!fmu_given(inst, value, "value")) return fmi2Error;
    if (s != fmi2Terminated) return STATUS(fmu_unsupported(inst, "only fmi2Terminated is a Boolean status"));
    /* this FMU never asks to end the simulation: a failed step is an error, not a discard */
    *value = fmi2False;
    return fmi2OK;
}

fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind s, fmi2String *value) {
    CALL(fmi2GetStringStatus, CS_ONLY, no_status(inst, s, value, "there is no String status"))
}
