/* libFuzzer harness of the FMI 2.0 layer: the input bytes become a sequence of FMI
 * calls on up to two instances of the model it is linked with (no dlopen): any model of
 * the build (tools/hardening.py's HARNESSES: CartPole, the controllers), which it knows
 * from the model's generated variable table only (value references, causalities,
 * inputs, the number of states), with arbitrary value references, values (NaN, +-inf, huge, denormal,
 * negative), array sizes, NULL pointers, step sizes and communication points, call
 * orders, FMU states (got, set, serialized, mutated and deserialized, with or without a
 * repaired length and checksum), directional derivatives and failing memory allocators.
 *
 * Besides the sanitizers, the harness checks the FMU's promises and aborts when one
 * is broken: every call returns a defined status; a call on an instance that returns
 * fmi2Error has logged an error naming the call; fmi2OK never hands out a non-finite
 * state, input, derivative or output, nor a non-finite directional derivative; a
 * state serialized by the FMU deserializes again.
 *
 *   clang -fsanitize=fuzzer,address,undefined ... (python build.py fuzz --harness NAME --seconds N)
 *   build/fuzz/fuzz_NAME_replay FILE|DIR ...   (the same without libFuzzer, replay_main.c)
 *
 * Work per input is bounded: at most MAX_OPS calls; Co-Simulation steps share a budget
 * of simulated time, which one step per input may exceed; and the integrators' limit of
 * internal steps per doStep is lowered from the FMU's to 10^4 (the build defines
 * ODE_MAX_STEPS_PER_CALL, tools/hardening.py): the same failure path, reached in
 * milliseconds instead of seconds. The input may choose either integrator of a plant
 * (Integer vr 0, `integrator`); where CVODE is not linked in (--integrator portable), choosing it is
 * refused like any invalid parameter. */
#include <math.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmu_model.h"

typedef struct {
    fmi2Component c;
    bool logs;       /* a logger was given */
    bool co_simulation;
} Slot;

/* for fuzz_common.h; Run.made_by: the interface of the instance that made each state (0 ME, 1 CS) */
#define FUZZ_FMI "fmi2"
#define FUZZ_OK fmi2OK
#define FUZZ_ERROR fmi2Error
#define FUZZ_FATAL fmi2Fatal
#define FUZZ_LAST_STATUS fmi2Pending
#define FUZZ_FMU_STATE fmi2FMUstate
#include "fuzz_common.h"

/* the model's continuous states */
#define STATES (fmu_model_info.n_states)

static fmi2ValueReference vr(Input *in) { return value_reference(in, (uint32_t)fmu_model_info.n_real); }

/* ---- callbacks: logging that records, allocation that can fail ---- */

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    (void)env;
    /* reading every string argument checks that each is a terminated string */
    if (instance) (void)strlen(instance);
    if (category) (void)strlen(category);
    va_list args;
    va_start(args, message);
    vsnprintf(last_message, sizeof last_message, message, args);
    va_end(args);
    logged((int)status);
}

static void *fuzz_calloc(size_t n, size_t size) {
    return allocation_fails() ? NULL : calloc(n, size);
}

static void fuzz_free(void *p) { free(p); }

static const fmi2CallbackFunctions CALLBACKS = {logger, fuzz_calloc, fuzz_free, NULL, NULL};
static const fmi2CallbackFunctions QUIET = {NULL, fuzz_calloc, fuzz_free, NULL, NULL};
static const fmi2CallbackFunctions NO_ALLOCATOR = {logger, NULL, fuzz_free, NULL, NULL};

/* ---- the ops ---- */

/* Reals that fmi2OK may never return non-finite: everything but parameters */
static bool must_be_finite(uint32_t r) {
    if (r >= fmu_model_info.n_real) return false;
    return fmu_model_info.variables[r].causality != FMU_PARAMETER;
}

static void op_instantiate(Run *run, Input *in, Slot *slot) {
    const uint8_t flags = u8(in);
    if (slot->c) fmi2FreeInstance(slot->c);
    const fmi2Type type = flags & 1 ? fmi2CoSimulation : fmi2ModelExchange;
    const char *name = (flags & 6) == 6 ? NULL : (flags & 6) == 4 ? "" : "fuzz";
    const char *guid = flags & 8 ? "{not-the-guid}" : fmu_model_info.guid;
    const fmi2CallbackFunctions *callbacks = (flags & 0x30) == 0x30 ? NULL
                                             : (flags & 0x30) == 0x20 ? &NO_ALLOCATOR
                                             : (flags & 0x30) == 0x10 ? &QUIET
                                                                      : &CALLBACKS;
    alloc_countdown = flags & 0x40 ? u8(in) % 16 : -1;
    const int errors = log_errors;
    slot->c = fmi2Instantiate(name, flags & 0x80 ? (fmi2Type)7 : type, guid, NULL, callbacks, fmi2False,
                              u8(in) & 1);
    alloc_countdown = -1;
    slot->logs = callbacks && callbacks->logger;
    slot->co_simulation = type == fmi2CoSimulation;
    expect_instantiate_message(callbacks && callbacks->logger && callbacks->allocateMemory, slot->c != NULL, errors,
                               "fmi2Instantiate");
    (void)run;
}

static void op_get_real(Input *in, Slot *slot) {
    Reals r = reals_of(in, 1);
    for (size_t k = 0; k < r.n; k++) r.refs[k] = vr(in);
    CALL(slot, fmi2GetReal, slot->c, r.flags & 1 ? NULL : r.refs, r.n, r.flags & 2 ? NULL : r.values);
    if (last_status == fmi2OK) finite_where(r.values, r.refs, r.n, must_be_finite, "fmi2GetReal");
    free_reals(&r);
}

static void op_set_real(Input *in, Slot *slot) {
    Reals r = reals_of(in, 1);
    for (size_t k = 0; k < r.n; k++) {
        r.refs[k] = vr(in);
        r.values[k] = real(in);
    }
    CALL(slot, fmi2SetReal, slot->c, r.flags & 1 ? NULL : r.refs, r.n, r.flags & 2 ? NULL : r.values);
    free_reals(&r);
}

static void op_other_types(Input *in, Slot *slot) {
    const uint8_t which = u8(in);
    const size_t n = length(in);
    fmi2ValueReference *refs = malloc(n * sizeof *refs + 1);
    fmi2Integer *ints = calloc(n + 1, sizeof *ints);
    fmi2String *strings = calloc(n + 1, sizeof *strings);
    for (size_t k = 0; k < n; k++) {
        refs[k] = vr(in);
        strings[k] = "s";
    }
    const fmi2ValueReference *r = which & 8 ? NULL : refs;
    switch (which % 6) {
    case 0: CALL(slot, fmi2GetInteger, slot->c, r, n, ints); break;
    case 1: CALL(slot, fmi2SetInteger, slot->c, r, n, ints); break;
    case 2: CALL(slot, fmi2GetBoolean, slot->c, r, n, ints); break;
    case 3: CALL(slot, fmi2SetBoolean, slot->c, r, n, ints); break;
    case 4: CALL(slot, fmi2GetString, slot->c, r, n, strings); break;
    default: CALL(slot, fmi2SetString, slot->c, r, n, strings); break;
    }
    free(refs);
    free(ints);
    free(strings);
}

static void op_debug_logging(Input *in, Slot *slot) {
    const Categories l = log_categories(in);
    CALL(slot, fmi2SetDebugLogging, slot->c, l.flags & 1, l.n, l.flags & 2 ? NULL : l.names);
}

static void op_directional(Input *in, Slot *slot) {
    const size_t nu = length(in), nk = length(in);
    const uint8_t flags = u8(in);
    fmi2ValueReference *unknown = malloc(nu * sizeof *unknown + 1), *known = malloc(nk * sizeof *known + 1);
    double *seed = malloc(nk * sizeof *seed + 1), *out = malloc(nu * sizeof *out + 1);
    for (size_t k = 0; k < nu; k++) unknown[k] = vr(in);
    for (size_t k = 0; k < nk; k++) {
        known[k] = vr(in);
        seed[k] = real(in);
    }
    CALL_FINITE(out, nu, slot, fmi2GetDirectionalDerivative, slot->c, flags & 1 ? NULL : unknown, nu,
                flags & 2 ? NULL : known, nk, flags & 4 ? NULL : seed, flags & 8 ? NULL : out);
    free(unknown);
    free(known);
    free(seed);
    free(out);
}

/* the instance's current time, as a master would know it */
static double current_time(Slot *slot) {
    double t = 0.0;
    if (!slot->c || !slot->co_simulation) return 0.0;
    if (fmi2GetRealStatus(slot->c, fmi2LastSuccessfulTime, &t) != fmi2OK) return 0.0;
    return t;
}

static void op_do_step(Run *run, Input *in, Slot *slot) {
    const uint8_t mode = u8(in);
    double t, h;
    if (!step_of(in, mode, current_time(slot), &run->budget, &run->huge_step_used, &t, &h)) return;
    if (trace) fprintf(stderr, "fmi2DoStep(t = %.17g, h = %.17g)\n", t, h);
    CALL(slot, fmi2DoStep, slot->c, t, h, mode & 4 ? fmi2True : fmi2False);
}

/* the model's Real inputs into inputs (room for every Real), in value-reference order */
static size_t real_inputs(fmi2ValueReference *inputs) {
    size_t n = 0;
    for (size_t k = 0; k < fmu_model_info.n_variables; k++) {
        const FmuVariable *v = &fmu_model_info.variables[k];
        if (v->type == FMU_REAL && v->causality == FMU_INPUT) inputs[n++] = v->vr;
    }
    return n;
}

/* a few valid steps with the inputs changing: reaches deeper states in few bytes */
static void op_simulate(Run *run, Input *in, Slot *slot) {
    const int n = 1 + u8(in) % 8;
    /* sized by the model (+ 1: malloc(0) may be NULL); the harness's own memory, which the
     * failing allocator of the FMU does not touch */
    fmi2ValueReference *inputs = malloc(fmu_model_info.n_real * sizeof *inputs + 1);
    double *values = malloc(fmu_model_info.n_real * sizeof *values + 1);
    double *x = malloc(STATES * sizeof *x + 1), *dx = malloc(STATES * sizeof *dx + 1);
    if (!inputs || !values || !x || !dx) abort();
    const size_t n_inputs = real_inputs(inputs);
    for (int k = 0; k < n; k++) {
        for (size_t i = 0; i < n_inputs; i++) values[i] = real(in);
        CALL(slot, fmi2SetReal, slot->c, inputs, n_inputs, values);
        if (slot->co_simulation) {
            const double h = simulation_step(in, &run->budget);
            if (h == 0.0) break;
            CALL(slot, fmi2DoStep, slot->c, current_time(slot), h, fmi2True);
        } else {
            CALL(slot, fmi2GetContinuousStates, slot->c, x, STATES);
            CALL(slot, fmi2GetDerivatives, slot->c, dx, STATES);
            if (last_status == fmi2OK) {
                finite_or_abort(dx, STATES, "fmi2GetDerivatives");
                for (size_t i = 0; i < STATES; i++) x[i] += 0.01 * dx[i];
                CALL(slot, fmi2SetContinuousStates, slot->c, x, STATES);
            }
        }
    }
    free(inputs), free(values), free(x), free(dx);
}

static void op_model_exchange(Input *in, Slot *slot) {
    const uint8_t which = u8(in);
    const size_t n = which & 0x80 ? length(in) : STATES;
    const bool null = (which & 0x40) != 0;
    double *x = malloc(n * sizeof *x + 1);
    for (size_t k = 0; k < n; k++) x[k] = real(in);
    fmi2EventInfo info;
    fmi2Boolean enter = fmi2False, terminate = fmi2False;
    switch (which % 10) {
    case 0: CALL(slot, fmi2EnterEventMode, slot->c); break;
    case 1: CALL(slot, fmi2NewDiscreteStates, slot->c, null ? NULL : &info); break;
    case 2: CALL(slot, fmi2EnterContinuousTimeMode, slot->c); break;
    case 3:
        CALL(slot, fmi2CompletedIntegratorStep, slot->c, fmi2True, null ? NULL : &enter, null ? NULL : &terminate);
        break;
    case 4: CALL(slot, fmi2SetTime, slot->c, real(in)); break;
    case 5: CALL(slot, fmi2SetContinuousStates, slot->c, null ? NULL : x, n); break;
    case 6: CALL_FINITE(x, n, slot, fmi2GetDerivatives, slot->c, null ? NULL : x, n); break;
    case 7: CALL(slot, fmi2GetEventIndicators, slot->c, null ? NULL : x, n); break;
    case 8: CALL_FINITE(x, n, slot, fmi2GetContinuousStates, slot->c, null ? NULL : x, n); break;
    default: CALL(slot, fmi2GetNominalsOfContinuousStates, slot->c, null ? NULL : x, n); break;
    }
    free(x);
}

static void op_co_simulation(Input *in, Slot *slot) {
    const uint8_t which = u8(in);
    const fmi2StatusKind kind = (fmi2StatusKind)(u8(in) % 5);
    const bool null = (which & 0x40) != 0;
    fmi2Status status;
    double r;
    fmi2Integer i;
    fmi2Boolean b;
    fmi2String s;
    /* one value per statement: the order of reading is the order written */
    fmi2ValueReference refs[2];
    refs[0] = vr(in);
    refs[1] = vr(in);
    const fmi2Integer order[2] = {(fmi2Integer)(u8(in) % 3), 1};
    double values[2] = {0.0, 0.0};
    values[0] = real(in);
    switch (which % 8) {
    case 0: CALL(slot, fmi2GetStatus, slot->c, kind, null ? NULL : &status); break;
    case 1: CALL_FINITE(&r, 1, slot, fmi2GetRealStatus, slot->c, kind, null ? NULL : &r); break;
    case 2: CALL(slot, fmi2GetIntegerStatus, slot->c, kind, null ? NULL : &i); break;
    case 3: CALL(slot, fmi2GetBooleanStatus, slot->c, kind, null ? NULL : &b); break;
    case 4: CALL(slot, fmi2GetStringStatus, slot->c, kind, null ? NULL : &s); break;
    case 5: CALL(slot, fmi2CancelStep, slot->c); break;
    case 6: CALL(slot, fmi2SetRealInputDerivatives, slot->c, refs, 2, order, values); break;
    default: CALL(slot, fmi2GetRealOutputDerivatives, slot->c, refs, 2, order, values); break;
    }
}

static void op_setup(Input *in, Slot *slot) {
    const Experiment e = experiment(in);
    CALL(slot, fmi2SetupExperiment, slot->c, e.flags & 1, e.tolerance, e.start, (e.flags & 2) != 0, e.stop);
}

/* FMU states: get, set, free, serialize, and deserialize mutated bytes */
static void op_fmu_state(Run *run, Input *in, Slot *slot) {
    const uint8_t which = u8(in);
    const int index = u8(in) % FMU_STATES;
    fmi2FMUstate *state = &run->states[index];
    const bool null = (which & 0x80) != 0;
    switch (which % 6) {
    case 0:
        CALL(slot, fmi2GetFMUstate, slot->c, null ? NULL : state);
        if (last_status == fmi2OK) run->made_by[index] = slot->co_simulation;
        break;
    case 1: CALL(slot, fmi2SetFMUstate, slot->c, null ? NULL : *state); break;
    case 2:
        CALL(slot, fmi2FreeFMUstate, slot->c, null ? NULL : state);
        if (last_status == fmi2OK) run->made_by[index] = -1;
        break;
    case 3: {
        size_t size = 0;
        CALL(slot, fmi2SerializedFMUstateSize, slot->c, *state, null ? NULL : &size);
        if (last_status != fmi2OK) break;
        /* a buffer of the size, or of what the input says */
        const size_t room = serialize_room(in, which, size);
        unsigned char *bytes = malloc(room + 1);
        CALL(slot, fmi2SerializeFMUstate, slot->c, *state, which & 0x20 ? NULL : (fmi2Byte *)bytes, room);
        if (last_status == fmi2OK) {
            keep_serialized(run, bytes, size);
            /* what the FMU serialized, an instance of the same interface deserializes (given memory) */
            fmi2FMUstate copy = NULL;
            const int errors = log_errors;
            const long countdown = memory_given();
            if (run->made_by[index] == slot->co_simulation &&
                fmi2DeSerializeFMUstate(slot->c, (fmi2Byte *)bytes, size, &copy) != fmi2OK)
                not_deserialized(errors);
            fmi2FreeFMUstate(slot->c, &copy);
            alloc_countdown = countdown;
        } else {
            free(bytes);
        }
        break;
    }
    case 4: {
        /* mutate the last serialized bytes (or take raw bytes), then maybe repair them */
        size_t n;
        bool null_state;
        const size_t header = state_header_length(fmu_model_info.model_identifier, fmu_model_info.guid);
        unsigned char *bytes = mutated_state(in, which, run->bytes, run->n_bytes, header, fmu_model_info.n_real,
                                             &n, &null_state);
        CALL(slot, fmi2DeSerializeFMUstate, slot->c, null ? NULL : (fmi2Byte *)bytes, n, null_state ? NULL : state);
        if (last_status == fmi2OK) run->made_by[index] = slot->co_simulation;
        free(bytes);
        break;
    }
    default: {
        /* deserialize straight into a fresh state, then set it */
        fmi2FMUstate fresh = NULL;
        if (!run->bytes) break;
        CALL(slot, fmi2DeSerializeFMUstate, slot->c, (fmi2Byte *)run->bytes, run->n_bytes, &fresh);
        if (last_status == fmi2OK) CALL(slot, fmi2SetFMUstate, slot->c, fresh);
        if (fresh) fmi2FreeFMUstate(slot->c, &fresh);
        break;
    }
    }
}

/* op 20 arms the allocator (run_ops) */
static void op(Run *run, Input *in, Slot *slot, unsigned which) {
    switch (which) {
    case 0: op_instantiate(run, in, slot); break;
    case 1:
        fmi2FreeInstance(slot->c);
        slot->c = NULL;
        break;
    case 2: op_setup(in, slot); break;
    case 3: CALL(slot, fmi2EnterInitializationMode, slot->c); break;
    case 4: CALL(slot, fmi2ExitInitializationMode, slot->c); break;
    case 5: CALL(slot, fmi2Terminate, slot->c); break;
    case 6: CALL(slot, fmi2Reset, slot->c); break;
    case 7: op_debug_logging(in, slot); break;
    case 8: op_get_real(in, slot); break;
    case 9:
    case 10: op_set_real(in, slot); break;
    case 11: op_other_types(in, slot); break;
    case 12:
    case 13: op_fmu_state(run, in, slot); break;
    case 14: op_directional(in, slot); break;
    case 15: op_model_exchange(in, slot); break;
    case 16: op_do_step(run, in, slot); break;
    case 17: op_co_simulation(in, slot); break;
    default: op_simulate(run, in, slot); break;
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    Input in = {data, size};
    Run run;
    start_run(&run);
    /* start with an instance of the interface the first byte chooses, initialized or not */
    const uint8_t first = u8(&in);
    Slot *slot = &run.slots[0];
    /* a model without Model Exchange (CartPoleController) always starts in Co-Simulation */
    slot->co_simulation = (first & 1) || !fmu_model_info.model_exchange;
    slot->logs = true;
    slot->c = fmi2Instantiate("fuzz", slot->co_simulation ? fmi2CoSimulation : fmi2ModelExchange,
                              fmu_model_info.guid, NULL, &CALLBACKS, fmi2False, fmi2False);
    if (!slot->c) abort();
    if (first & 2) {
        CALL(slot, fmi2EnterInitializationMode, slot->c);
        CALL(slot, fmi2ExitInitializationMode, slot->c);
        if (!slot->co_simulation && (first & 4)) CALL(slot, fmi2EnterContinuousTimeMode, slot->c);
    }
    run_ops(&run, &in, 21, op);
    /* everything goes back: LeakSanitizer then checks the FMU freed what it took */
    for (int k = 0; k < FMU_STATES; k++) free(run.states[k]);
    for (int k = 0; k < SLOTS; k++) fmi2FreeInstance(run.slots[k].c);
    free(run.bytes);
    return 0;
}
