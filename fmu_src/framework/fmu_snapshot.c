/* The FMU states an importer holds (fmi2FMUstate, fmi3FMUState) and the calls on them.
 * Each is the byte string of fmu_state.h itself, so that getting, setting and
 * (de)serializing all go through the one validated format; allocated with the instance's
 * allocator. */
#include <string.h>

#include "fmu_core.h"
#include "fmu_state.h"

typedef struct {
    size_t size;
    unsigned char bytes[];
} FmuSnapshot;

static FmuSnapshot *new_snapshot(FmuInstance *inst, size_t size) {
    FmuSnapshot *snapshot = inst->allocator.allocate(1, sizeof *snapshot + size);
    if (!snapshot) {
        fmu_log(inst, FMU_LOG_ERROR, "out of memory for an FMU state of %zu bytes", size);
        return NULL;
    }
    snapshot->size = size;
    return snapshot;
}

static void free_snapshot(FmuInstance *inst, void **snapshot) {
    if (*snapshot) inst->allocator.release(*snapshot);
    *snapshot = NULL;
}

/* validate a snapshot's bytes for this instance, logging why not */
static bool valid_bytes(FmuInstance *inst, const unsigned char *bytes, size_t size) {
    char why[256];
    if (fmu_state_check(inst, bytes, size, why, sizeof why)) return true;
    fmu_log(inst, FMU_LOG_ERROR, "FMU state refused: %s", why);
    return false;
}

/* Is the model able to, and is the FMU-state argument there? Logs why not. */
static bool state_call(FmuInstance *inst, const void *state) {
    if (!inst->info->can_get_and_set_state) {
        fmu_log(inst, FMU_LOG_ERROR, "not supported: %s is false", inst->api->can_get_and_set);
        return false;
    }
    return fmu_given(inst, state, inst->api->fmu_state);
}

FmuStatus fmu_get_fmu_state(FmuInstance *inst, void **state) {
    if (!state_call(inst, state)) return FMU_FAILED;
    /* the snapshot holds current values, not those of before the last set */
    if (inst->state != FMU_INSTANTIATED && inst->state != FMU_ERROR && !fmu_update(inst))
        return fmu_model_failed(inst);
    /* overwritten in place when the size fits (FMI 2.0 2.1.8, FMI 3.0 2.2.10), else replaced */
    const size_t size = fmu_state_size(inst);
    FmuSnapshot *snapshot = *state;
    if (!snapshot || snapshot->size != size) {
        FmuSnapshot *fresh = new_snapshot(inst, size);
        if (!fresh) return FMU_FAILED;
        free_snapshot(inst, state);
        *state = snapshot = fresh;
    }
    fmu_state_write(inst, snapshot->bytes);
    return FMU_OK;
}

FmuStatus fmu_set_fmu_state(FmuInstance *inst, const void *state) {
    if (!state_call(inst, state)) return FMU_FAILED;
    const FmuSnapshot *snapshot = state;
    const bool ok = valid_bytes(inst, snapshot->bytes, snapshot->size) &&
                    fmu_state_restore(inst, snapshot->bytes, snapshot->size);
    return ok ? FMU_OK : FMU_FAILED;
}

FmuStatus fmu_free_fmu_state(FmuInstance *inst, void **state) {
    if (!state_call(inst, state)) return FMU_FAILED;
    free_snapshot(inst, state);
    return FMU_OK;
}

FmuStatus fmu_serialized_fmu_state_size(FmuInstance *inst, const void *state, size_t *size) {
    if (!state_call(inst, state) || !fmu_given(inst, size, "size")) return FMU_FAILED;
    *size = ((const FmuSnapshot *)state)->size;
    return FMU_OK;
}

FmuStatus fmu_serialize_fmu_state(FmuInstance *inst, const void *state, unsigned char *bytes, size_t size) {
    if (!state_call(inst, state) || !fmu_given(inst, bytes, "serializedState")) return FMU_FAILED;
    const FmuSnapshot *snapshot = state;
    if (size < snapshot->size) {
        fmu_log(inst, FMU_LOG_ERROR, "size = %zu is too small: the state needs %zu bytes", size, snapshot->size);
        return FMU_FAILED;
    }
    memcpy(bytes, snapshot->bytes, snapshot->size);
    return FMU_OK;
}

FmuStatus fmu_deserialize_fmu_state(FmuInstance *inst, const unsigned char *bytes, size_t size, void **state) {
    if (!state_call(inst, state) || !valid_bytes(inst, bytes, size)) return FMU_FAILED;
    FmuSnapshot *fresh = new_snapshot(inst, size);
    if (!fresh) return FMU_FAILED;
    memcpy(fresh->bytes, bytes, size);
    free_snapshot(inst, state);
    *state = fresh;
    return FMU_OK;
}
