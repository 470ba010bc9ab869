/* The life cycle: the experiment, and the transitions between the states. */
#include <math.h>

#include "fmu_core.h"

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
