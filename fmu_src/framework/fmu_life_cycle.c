/* The life cycle: the call check against the layer's masks, the refusals every call may
 * end in, the experiment, and the transitions between the states. */
#include <math.h>

#include "fmu_core.h"

const char *fmu_state_name(const FmuInstance *inst, FmuState state) {
    switch (state) {
    case FMU_INSTANTIATED: return "the instantiated state";
    case FMU_INITIALIZATION_MODE: return "initialization mode";
    case FMU_EVENT_MODE: return "event mode";
    case FMU_CONTINUOUS_TIME_MODE: return "continuous-time mode";
    case FMU_STEP_COMPLETE: return inst->api->step_state;
    case FMU_TERMINATED: return "the terminated state";
    case FMU_ERROR: return inst->api->error_state;
    default: return "this state";
    }
}

bool fmu_call_refused(FmuInstance *inst, unsigned mask, FmuInterfaceOnly only) {
    if (only == FMU_ME_ONLY && inst->co_simulation)
        fmu_log(inst, FMU_LOG_ERROR, "not available: the instance was created for Co-Simulation");
    else if (only == FMU_CS_ONLY && !inst->co_simulation)
        fmu_log(inst, FMU_LOG_ERROR, "not available: the instance was created for Model Exchange");
    else if (!(inst->state & mask))
        fmu_log(inst, FMU_LOG_ERROR, "illegal call sequence: not allowed in %s", fmu_state_name(inst, inst->state));
    return false;
}

FmuStatus fmu_model_failed(FmuInstance *inst) {
    inst->state = FMU_ERROR;
    return FMU_FAILED;
}

FmuStatus fmu_unsupported(FmuInstance *inst, const char *what) {
    fmu_log(inst, FMU_LOG_ERROR, "not supported: %s", what);
    return FMU_FAILED;
}

bool fmu_given(FmuInstance *inst, const void *argument, const char *name) {
    if (argument) return true;
    fmu_log(inst, FMU_LOG_ERROR, "%s is NULL", name);
    return false;
}

FmuStatus fmu_setup_experiment(FmuInstance *inst, bool tolerance_defined, double tolerance, double start_time,
                               bool stop_time_defined, double stop_time) {
    if (!isfinite(start_time)) {
        fmu_log(inst, FMU_LOG_ERROR, "startTime = %g is not finite", start_time);
        return FMU_FAILED;
    }
    if (stop_time_defined && (!isfinite(stop_time) || stop_time < start_time)) {
        fmu_log(inst, FMU_LOG_ERROR, "stopTime = %g must be finite and >= startTime = %g", stop_time, start_time);
        return FMU_FAILED;
    }
    if (tolerance_defined && !(tolerance > 0.0 && tolerance < 1.0)) {
        fmu_log(inst, FMU_LOG_ERROR, "tolerance = %g must lie in (0, 1)", tolerance);
        return FMU_FAILED;
    }
    inst->tolerance_defined = tolerance_defined;
    inst->tolerance = tolerance;
    inst->start_time = inst->time = start_time;
    inst->stop_time_defined = stop_time_defined;
    inst->stop_time = stop_time;
    return FMU_OK;
}

static FmuStatus enter(FmuInstance *inst, FmuState state) {
    inst->state = state;
    return FMU_OK;
}

FmuStatus fmu_enter_initialization_mode(FmuInstance *inst) { return enter(inst, FMU_INITIALIZATION_MODE); }

FmuStatus fmu_exit_initialization_mode(FmuInstance *inst) {
    if (!fmu_update(inst)) return fmu_model_failed(inst);
    inst->last_successful_time = inst->time;
    /* Model Exchange and Co-Simulation with eventModeUsed (FMI 3.0) continue in event mode */
    return enter(inst, inst->co_simulation && !inst->co_simulation_event_mode ? FMU_STEP_COMPLETE : FMU_EVENT_MODE);
}

FmuStatus fmu_enter_event_mode(FmuInstance *inst) {
    if (inst->co_simulation && !inst->co_simulation_event_mode) {
        fmu_log(inst, FMU_LOG_ERROR, "not available: the instance was created with eventModeUsed = false");
        return FMU_FAILED;
    }
    return enter(inst, FMU_EVENT_MODE);
}

FmuStatus fmu_enter_continuous_time_mode(FmuInstance *inst) { return enter(inst, FMU_CONTINUOUS_TIME_MODE); }

FmuStatus fmu_enter_step_mode(FmuInstance *inst) { return enter(inst, FMU_STEP_COMPLETE); }

FmuStatus fmu_terminate(FmuInstance *inst) { return enter(inst, FMU_TERMINATED); }

FmuStatus fmu_reset(FmuInstance *inst) {
    fmu_instance_reset(inst);
    return FMU_OK;
}
