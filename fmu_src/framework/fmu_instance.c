/* The instance: its memory, its start values, its creation and destruction. */
#include <stdio.h>
#include <string.h>

#include "fmu_core.h"

static void set_start_values(FmuInstance *inst) {
    const FmuModelInfo *info = inst->info;
    for (size_t k = 0; k < info->n_variables; k++) {
        const FmuVariable *v = &info->variables[k];
        switch (v->type) {
        case FMU_REAL: inst->values.real[v->vr] = v->start; break;
        case FMU_INTEGER: inst->values.integer[v->vr] = (int)v->start; break;
        case FMU_BOOLEAN: inst->values.boolean[v->vr] = v->start != 0.0; break;
        }
    }
}

void fmu_instance_reset(FmuInstance *inst) {
    set_start_values(inst);
    memset(inst->workspace, 0, model_workspace_size);
    inst->state = FMU_INSTANTIATED;
    inst->time = inst->start_time = inst->stop_time = 0.0;
    inst->stop_time_defined = inst->tolerance_defined = false;
    inst->tolerance = 0.0;
    fmu_values_changed(inst, FMU_CHANGED_PARAMETERS);
    inst->last_successful_time = 0.0;
    fmu_forget_integration(inst);
}

static void *allocate(FmuInstance *inst, size_t count, size_t size) {
    /* the FMI allocators may refuse a zero-sized request */
    return inst->allocator.allocate(count ? count : 1, size);
}

/* the Reals at value references vr[0 .. n_states), if they follow each other, else NULL */
static double *consecutive_block(FmuInstance *inst, const unsigned *vr) {
    const size_t n = inst->info->n_states;
    bool consecutive = n > 0;
    for (size_t i = 1; i < n; i++) consecutive &= vr[i] == vr[0] + i;
    return consecutive ? inst->values.real + vr[0] : NULL;
}

FmuInstance *fmu_instance_new(const char *name, bool co_simulation, const FmuApi *api, FmuAllocator allocator,
                              FmuLogSink sink, const void *env, size_t env_size, bool logging_on) {
    const FmuModelInfo *info = &fmu_model_info;
    if (model_state_count > FMU_MAX_MODEL_STATE) return NULL;
    FmuInstance *inst = allocator.allocate(1, sizeof *inst);
    if (!inst) return NULL;
    inst->info = info;
    inst->api = api;
    inst->allocator = allocator;
    inst->co_simulation = co_simulation;
    inst->log_sink = sink;
    inst->logging_on = logging_on;
    /* every declared category is on until the importer chooses (FMI 2.0, 2.1.5) */
    inst->log_categories = info->n_log_categories >= 32 ? ~0u : (1u << info->n_log_categories) - 1u;

    size_t name_length = strlen(name);
    inst->log_env = allocate(inst, env_size, 1);
    inst->name = allocate(inst, name_length + 1, 1);
    inst->values.real = allocate(inst, info->n_real, sizeof(double));
    inst->values.integer = allocate(inst, info->n_integer, sizeof(int));
    inst->values.boolean = allocate(inst, info->n_boolean, sizeof(int));
    inst->workspace = allocate(inst, model_workspace_size, 1);
    inst->ode_x = allocate(inst, info->n_states, sizeof(double));
    inst->ode_atol = allocate(inst, info->n_states, sizeof(double));
    inst->seed = allocate(inst, info->n_real, sizeof(double));
    inst->tangent = allocate(inst, info->n_real, sizeof(double));
    bool ok = inst->log_env && inst->name && inst->values.real && inst->values.integer && inst->values.boolean &&
              inst->workspace && inst->ode_x && inst->ode_atol && inst->seed && inst->tangent;
    if (ok && co_simulation && info->n_states > 0) ok = fmu_integrators_new(inst);
    if (!ok) {
        fmu_instance_free(inst);
        return NULL;
    }
    if (env_size > 0) memcpy(inst->log_env, env, env_size);
    memcpy(inst->name, name, name_length + 1);
    inst->state_block = consecutive_block(inst, info->state_vr);
    fmu_instance_reset(inst);
    return inst;
}

void fmu_instance_free(FmuInstance *inst) {
    if (!inst) return;
    void (*release)(void *) = inst->allocator.release;
    fmu_integrators_free(inst);
    release(inst->tangent);
    release(inst->seed);
    release(inst->ode_atol);
    release(inst->ode_x);
    release(inst->workspace);
    release(inst->values.boolean);
    release(inst->values.integer);
    release(inst->values.real);
    release(inst->name);
    release(inst->log_env);
    release(inst);
}

const char *fmu_instantiation_refused(const char *name, const char *token, const char *token_word, char *why,
                                      size_t why_size) {
    const FmuModelInfo *info = &fmu_model_info;
    if (!name || !name[0]) return "instanceName must be a non-empty string";
    if (token && strcmp(token, info->guid) == 0) return NULL;
    snprintf(why, why_size, "%s \"%s\" does not match this FMU's \"%s\"", token_word, token ? token : "(NULL)",
             info->guid);
    return why;
}

FmuInstance *fmu_instantiate(const char *call, const char *name, bool co_simulation, bool event_mode_used,
                             const FmuApi *api, FmuAllocator allocator, FmuLogSink sink, const void *env,
                             size_t env_size, bool logging_on) {
    FmuInstance *inst = fmu_instance_new(name, co_simulation, api, allocator, sink, env, env_size, logging_on);
    if (!inst) return NULL;
    inst->co_simulation_event_mode = co_simulation && event_mode_used;
    inst->call = call;
    fmu_log(inst, FMU_LOG_CALL, "instance of %s created for %s", inst->info->model_identifier,
            co_simulation ? (event_mode_used ? "Co-Simulation with event mode" : "Co-Simulation")
                          : "Model Exchange");
    return inst;
}

void fmu_free_instance(FmuInstance *inst, const char *call, unsigned mask) {
    if (!inst) return;
    inst->call = call;
    if (fmu_call_allowed(inst, mask, FMU_ANY_INTERFACE)) fmu_instance_free(inst);
}
