#include "fmu_state.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <string.h>

#include "fmu_update.h"

static const char MAGIC[8] = {'F', 'M', 'U', 'S', 'T', 'A', 'T', 'E'};

/* ---- little-endian encoding, independent of the host's byte order ---- */

typedef struct {
    unsigned char *p;
} Writer;

static void put_u32(Writer *w, uint32_t v) {
    for (int k = 0; k < 4; k++) *w->p++ = (unsigned char)(v >> (8 * k));
}

static void put_u16(Writer *w, uint16_t v) {
    *w->p++ = (unsigned char)v;
    *w->p++ = (unsigned char)(v >> 8);
}

static void put_f64(Writer *w, double x) {
    uint64_t v;
    memcpy(&v, &x, sizeof v);
    for (int k = 0; k < 8; k++) *w->p++ = (unsigned char)(v >> (8 * k));
}

static void put_string(Writer *w, const char *s) {
    size_t n = strlen(s);
    put_u16(w, (uint16_t)n);
    memcpy(w->p, s, n);
    w->p += n;
}

/* A reader that never goes past its end: once short, every get fails and returns 0. */
typedef struct {
    const unsigned char *p, *end;
    bool short_read;
} Reader;

static bool take(Reader *r, size_t n) {
    if (r->short_read || (size_t)(r->end - r->p) < n) {
        r->short_read = true;
        return false;
    }
    return true;
}

static uint32_t get_u32(Reader *r) {
    if (!take(r, 4)) return 0;
    uint32_t v = 0;
    for (int k = 0; k < 4; k++) v |= (uint32_t)r->p[k] << (8 * k);
    r->p += 4;
    return v;
}

static uint16_t get_u16(Reader *r) {
    if (!take(r, 2)) return 0;
    uint16_t v = (uint16_t)(r->p[0] | (r->p[1] << 8));
    r->p += 2;
    return v;
}

static double get_f64(Reader *r) {
    if (!take(r, 8)) return 0.0;
    uint64_t v = 0;
    for (int k = 0; k < 8; k++) v |= (uint64_t)r->p[k] << (8 * k);
    r->p += 8;
    double x;
    memcpy(&x, &v, sizeof x);
    return x;
}

/* true when the next string equals s */
static bool get_string_equals(Reader *r, const char *s) {
    size_t n = get_u16(r);
    if (!take(r, n)) return false;
    bool equal = n == strlen(s) && memcmp(r->p, s, n) == 0;
    r->p += n;
    return equal;
}

static uint32_t crc32(const unsigned char *bytes, size_t n) {
    uint32_t crc = 0xFFFFFFFFu;
    for (size_t i = 0; i < n; i++) {
        crc ^= bytes[i];
        for (int k = 0; k < 8; k++) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
    }
    return ~crc;
}

/* ---- the format ---- */

size_t fmu_state_size(const FmuInstance *inst) {
    const FmuModelInfo *info = inst->info;
    return sizeof MAGIC + 4 + 4 + 2 + strlen(info->model_identifier) + 2 + strlen(info->guid) + 4 + 4 + 4 +
           5 * 8 + 4 + 8 * info->n_real + 4 + 4 * info->n_integer + 4 + info->n_boolean + 4 +
           8 * model_state_count + 2 * 8 + 2 * 4 + 4;
}

void fmu_state_write(const FmuInstance *inst, unsigned char *out) {
    const FmuModelInfo *info = inst->info;
    const size_t size = fmu_state_size(inst);
    Writer w = {out};
    memcpy(w.p, MAGIC, sizeof MAGIC);
    w.p += sizeof MAGIC;
    put_u32(&w, FMU_STATE_FORMAT_VERSION);
    put_u32(&w, (uint32_t)size);
    put_string(&w, info->model_identifier);
    put_string(&w, info->guid);
    put_u32(&w, inst->co_simulation ? 1u : 0u);
    put_u32(&w, (uint32_t)inst->state);
    put_u32(&w, (inst->stop_time_defined ? 1u : 0u) | (inst->tolerance_defined ? 2u : 0u) |
                    (inst->stiffness_warned ? 4u : 0u));
    put_f64(&w, inst->time);
    put_f64(&w, inst->start_time);
    put_f64(&w, inst->stop_time);
    put_f64(&w, inst->tolerance);
    put_f64(&w, inst->last_successful_time);
    put_u32(&w, (uint32_t)info->n_real);
    for (size_t k = 0; k < info->n_real; k++) put_f64(&w, inst->values.real[k]);
    put_u32(&w, (uint32_t)info->n_integer);
    for (size_t k = 0; k < info->n_integer; k++) put_u32(&w, (uint32_t)inst->values.integer[k]);
    put_u32(&w, (uint32_t)info->n_boolean);
    for (size_t k = 0; k < info->n_boolean; k++) *w.p++ = inst->values.boolean[k] ? 1 : 0;
    put_u32(&w, (uint32_t)model_state_count);
    double model_state[FMU_MAX_MODEL_STATE] = {0};
    model_get_state(inst->workspace, model_state);
    for (size_t k = 0; k < model_state_count; k++) put_f64(&w, model_state[k]);
    put_f64(&w, inst->ode_carry.step);
    put_f64(&w, inst->ode_carry.previous_error);
    put_u32(&w, inst->ode_carry.stiff_hits);
    put_u32(&w, inst->ode_carry.nonstiff_hits);
    put_u32(&w, crc32(out, size - 4));
}

/* a life-cycle state of this instance's state machine */
static bool known_state(uint32_t s, const FmuInstance *inst) {
    const uint32_t common = FMU_INSTANTIATED | FMU_INITIALIZATION_MODE | FMU_TERMINATED | FMU_ERROR;
    const uint32_t own = !inst->co_simulation ? (FMU_EVENT_MODE | FMU_CONTINUOUS_TIME_MODE)
                         : (FMU_STEP_COMPLETE | FMU_STEP_FAILED | FMU_STEP_CANCELED |
                            (inst->co_simulation_event_mode ? FMU_EVENT_MODE : 0u));
    /* exactly one bit, and one of ours in this FMI version */
    return s != 0 && (s & (s - 1)) == 0 && (s & (common | own) & inst->api->life_cycle_states) != 0;
}

#define REFUSE(...)                                \
    do {                                           \
        snprintf(why, why_size, __VA_ARGS__);      \
        return false;                              \
    } while (0)

bool fmu_state_check(const FmuInstance *inst, const unsigned char *bytes, size_t size, char *why,
                     size_t why_size) {
    const FmuModelInfo *info = inst->info;
    if (!bytes) REFUSE("the byte string is NULL");
    if (size < sizeof MAGIC + 12 || memcmp(bytes, MAGIC, sizeof MAGIC) != 0)
        REFUSE("not an FMU state: the magic \"FMUSTATE\" is missing");
    Reader r = {bytes + sizeof MAGIC, bytes + size, false};
    const uint32_t version = get_u32(&r);
    if (version == 1u)
        REFUSE("format version 1 was written by an earlier release, without the integrator's memory; this FMU "
               "reads version %u", FMU_STATE_FORMAT_VERSION);
    if (version != FMU_STATE_FORMAT_VERSION)
        REFUSE("format version %u, this FMU reads version %u", (unsigned)version, FMU_STATE_FORMAT_VERSION);
    const uint32_t length = get_u32(&r);
    if (length != size) REFUSE("the state says it has %u bytes, %zu were given", (unsigned)length, size);
    if (crc32(bytes, size - 4) != (uint32_t)(bytes[size - 4] | bytes[size - 3] << 8 | bytes[size - 2] << 16 |
                                             (uint32_t)bytes[size - 1] << 24))
        REFUSE("checksum mismatch: the state is corrupted");
    if (!get_string_equals(&r, info->model_identifier)) REFUSE("the state belongs to another model");
    if (!get_string_equals(&r, info->guid)) REFUSE("the state belongs to another version of %s (GUID differs)",
                                                   info->model_identifier);
    if (get_u32(&r) != (inst->co_simulation ? 1u : 0u))
        REFUSE("the state was saved by a %s instance", inst->co_simulation ? "Model Exchange" : "Co-Simulation");
    if (!known_state(get_u32(&r), inst))
        REFUSE("the life-cycle state is not one of %s", inst->co_simulation ? "Co-Simulation" : "Model Exchange");
    const uint32_t flags = get_u32(&r);
    double times[5];  /* time, startTime, stopTime, tolerance, last successful time */
    for (int k = 0; k < 5; k++) times[k] = get_f64(&r);
    if (get_u32(&r) != info->n_real || !take(&r, 8 * info->n_real)) REFUSE("wrong number of Real values");
    /* values no instance can hold, because the API refuses them, are refused here too
     * (a checksum proves integrity, not that the bytes came from this FMU) */
    if (!isfinite(times[0]) || !isfinite(times[1]) || !isfinite(times[4]) ||
        ((flags & 1u) && !(isfinite(times[2]) && times[2] >= times[1])) ||
        ((flags & 2u) && !(times[3] > 0.0 && times[3] < 1.0)))
        REFUSE("invalid times or tolerance (time %g, start %g, stop %g, tolerance %g, last successful %g)",
               times[0], times[1], times[2], times[3], times[4]);
    for (size_t k = 0; k < info->n_real; k++) {
        const double x = get_f64(&r);
        if (!isfinite(x) && info->variables[k].causality != FMU_PARAMETER)
            REFUSE("%s = %g is not finite: only a parameter may be", info->variables[k].name, x);
    }
    if (get_u32(&r) != info->n_integer || !take(&r, 4 * info->n_integer)) REFUSE("wrong number of Integer values");
    r.p += 4 * info->n_integer;
    if (get_u32(&r) != info->n_boolean || !take(&r, info->n_boolean)) REFUSE("wrong number of Boolean values");
    r.p += info->n_boolean;
    if (get_u32(&r) != model_state_count || !take(&r, 8 * model_state_count)) REFUSE("wrong size of the model state");
    r.p += 8 * model_state_count;
    const double step = get_f64(&r), previous_error = get_f64(&r);
    if (!(isfinite(step) && step >= 0.0 && isfinite(previous_error) && previous_error >= 0.0))
        REFUSE("invalid integrator memory (step %g, error %g)", step, previous_error);
    r.p += 2 * 4;
    if (r.short_read || (size_t)(r.end - r.p) != 4) REFUSE("the byte string has the wrong length");
    return true;
}

bool fmu_state_restore(FmuInstance *inst, const unsigned char *bytes, size_t size) {
    const FmuModelInfo *info = inst->info;
    Reader r = {bytes + sizeof MAGIC + 8, bytes + size, false};
    get_string_equals(&r, info->model_identifier);
    get_string_equals(&r, info->guid);
    get_u32(&r);
    const uint32_t state = get_u32(&r);
    const uint32_t flags = get_u32(&r);
    const double time = get_f64(&r), start = get_f64(&r), stop = get_f64(&r), tolerance = get_f64(&r),
                 last = get_f64(&r);
    const Reader values = r;

    /* the model's own part first: it may refuse, and then nothing has changed */
    r.p += 4 + 8 * info->n_real + 4 + 4 * info->n_integer + 4 + info->n_boolean;
    get_u32(&r);
    double model_state[FMU_MAX_MODEL_STATE] = {0};
    for (size_t k = 0; k < model_state_count; k++) model_state[k] = get_f64(&r);
    if (!model_set_state(inst->workspace, model_state, inst)) return false;
    OdeCarry carry;
    carry.step = get_f64(&r);
    carry.previous_error = get_f64(&r);
    carry.stiff_hits = get_u32(&r);
    carry.nonstiff_hits = get_u32(&r);

    r = values;
    get_u32(&r);
    for (size_t k = 0; k < info->n_real; k++) inst->values.real[k] = get_f64(&r);
    get_u32(&r);
    for (size_t k = 0; k < info->n_integer; k++) inst->values.integer[k] = (int)(int32_t)get_u32(&r);
    get_u32(&r);
    for (size_t k = 0; k < info->n_boolean; k++) inst->values.boolean[k] = *r.p++ != 0;

    inst->state = (FmuState)state;
    inst->stop_time_defined = flags & 1u;
    inst->tolerance_defined = (flags & 2u) != 0;
    inst->time = time;
    inst->start_time = start;
    inst->stop_time = stop;
    inst->tolerance = tolerance;
    inst->last_successful_time = last;
    fmu_forget_integration(inst);
    inst->ode_carry = carry;
    inst->stiffness_warned = (flags & 4u) != 0;
    /* everything derived is recomputed from what was restored */
    fmu_values_changed(inst, FMU_CHANGED_PARAMETERS);
    return true;
}
