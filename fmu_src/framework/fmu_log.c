/* Logging: messages formatted inside the FMU, prefixed with the call, filtered by the
 * debug-logging switch and the model's log categories, delivered through the layer's sink;
 * and the refusals every call may end in, each a message: a call not allowed now, a missing
 * argument, a capability the FMU does not have, a failure of the model. Everything else in
 * the framework calls these, and they call nothing of it. */
#include <stdarg.h>
#include <stdio.h>
#include <string.h>

#include "fmu_core.h"

static const char *level_category(FmuLogLevel level) {
    switch (level) {
    case FMU_LOG_ERROR: return "logStatusError";
    case FMU_LOG_WARNING: return "logStatusWarning";
    case FMU_LOG_EVENT: return "logEvents";
    case FMU_LOG_INTEGRATOR: return "logIntegrator";
    default: return "logCalls";
    }
}

static int category_index(const FmuModelInfo *info, const char *category) {
    for (size_t k = 0; k < info->n_log_categories; k++)
        if (strcmp(info->log_categories[k], category) == 0) return (int)k;
    return -1;
}

static void vlog(FmuInstance *inst, FmuLogLevel level, const char *format, va_list args) {
    if (!inst->log_sink) return;
    const char *category = level_category(level);
    if (level > FMU_LOG_WARNING) {
        int k = category_index(inst->info, category);
        if (!inst->logging_on || k < 0 || !(inst->log_categories & (1u << k))) return;
    }
    char message[1024];
    int used = snprintf(message, sizeof message, "%s: ", inst->call ? inst->call : "FMU");
    if (used < 0 || (size_t)used >= sizeof message) used = 0;
    vsnprintf(message + used, sizeof message - (size_t)used, format, args);
    inst->log_sink(inst->log_env, inst->name, level, category, message);
}

void fmu_log(FmuInstance *inst, FmuLogLevel level, const char *format, ...) {
    va_list args;
    va_start(args, format);
    vlog(inst, level, format, args);
    va_end(args);
}

void fmu_log_error(FmuInstance *inst, const char *format, ...) {
    va_list args;
    va_start(args, format);
    vlog(inst, FMU_LOG_ERROR, format, args);
    va_end(args);
}

bool fmu_enable_log_category(FmuInstance *inst, const char *category, bool on) {
    int k = category_index(inst->info, category);
    if (k < 0) return false;
    if (on) inst->log_categories |= 1u << k;
    else inst->log_categories &= ~(1u << k);
    return true;
}

static bool listed(const char *category, size_t n, const char *const categories[]) {
    for (size_t j = 0; j < n; j++)
        if (categories[j] && strcmp(categories[j], category) == 0) return true;
    return false;
}

FmuStatus fmu_set_debug_logging(FmuInstance *inst, bool logging_on, size_t n, const char *const categories[]) {
    const FmuModelInfo *info = inst->info;
    if (n > 0 && !categories) {
        fmu_log(inst, FMU_LOG_ERROR, "categories is NULL but nCategories = %zu", n);
        return FMU_FAILED;
    }
    /* check every category before changing anything */
    for (size_t k = 0; k < n; k++) {
        if (!categories[k] || category_index(info, categories[k]) < 0) {
            fmu_log(inst, FMU_LOG_ERROR, "unknown log category \"%s\"", categories[k] ? categories[k] : "(NULL)");
            return FMU_FAILED;
        }
    }
    inst->logging_on = logging_on;
    /* no categories: all of them; else only the listed ones */
    for (size_t k = 0; k < info->n_log_categories; k++) {
        const char *category = info->log_categories[k];
        fmu_enable_log_category(inst, category, n == 0 || listed(category, n, categories));
    }
    return FMU_OK;
}

/* ---- refusals ---- */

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
