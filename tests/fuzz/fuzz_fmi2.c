/* libFuzzer harness of the FMI 2.0 layer: the input bytes become a sequence of FMI
 * calls on up to two instances of CartPole, linked in directly (no dlopen), with
 * arbitrary value references, values (NaN, +-inf, huge, denormal, negative), array
 * sizes, NULL pointers, step sizes and communication points, call orders, FMU states
 * (got, set, serialized, mutated and deserialized, with or without a repaired length
 * and checksum), directional derivatives and failing memory allocators.
 *
 * Besides the sanitizers, the harness checks the FMU's promises and aborts when one
 * is broken: every call returns a defined status; a call on an instance that returns
 * fmi2Error has logged an error naming the call; fmi2OK never hands out a non-finite
 * state, input, derivative or output, nor a non-finite directional derivative; a
 * state serialized by the FMU deserializes again.
 *
 *   clang -fsanitize=fuzzer,address,undefined ... (python build.py fuzz --seconds N)
 *   build/fuzz/fuzz_fmi2_replay FILE|DIR ...   (the same without libFuzzer, replay_main.c)
 *
 * Work per input is bounded: at most MAX_OPS calls; Co-Simulation steps share a budget
 * of simulated time, which one step per input may exceed; and the integrators' limit of
 * internal steps per doStep is lowered from the FMU's to 10^4 (the build defines
 * ODE_MAX_STEPS_PER_CALL, tools/hardening.py): the same failure path, reached in
 * milliseconds instead of seconds. The input may choose either integrator (Integer vr 0,
 * `integrator`); where CVODE is not linked in (--integrator portable), choosing it is
 * refused like any invalid parameter. */
#include <float.h>
#include <math.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi2Functions.h"
#include "fmu_model.h"

#define MAX_OPS 64
#define SLOTS 2
#define STATES 4
#define MAX_ARRAY 24
#define SIM_BUDGET 20.0     /* seconds of simulated time per input, all steps together */

/* ---- reading the input ---- */

typedef struct {
    const uint8_t *p;
    size_t n;
} Input;

static uint8_t u8(Input *in) {
    if (in->n == 0) return 0;
    in->n--;
    return *in->p++;
}

static uint32_t u32(Input *in) {
    uint32_t v = 0;
    for (int k = 0; k < 4; k++) v |= (uint32_t)u8(in) << (8 * k);
    return v;
}

static double raw_double(Input *in) {
    uint64_t v = 0;
    for (int k = 0; k < 8; k++) v |= (uint64_t)u8(in) << (8 * k);
    double x;
    memcpy(&x, &v, sizeof x);
    return x;
}

static const double SPECIAL[] = {
    0.0, -0.0, 1.0, -1.0, 0.5, 0.1, 1e-3, 1e-9, 1e-300, 4.9406564584124654e-324, DBL_MIN, 1e300, DBL_MAX,
    -DBL_MAX, INFINITY, -INFINITY, NAN, -NAN, 3.0, 3.14159265358979, -3.0, 10.0, 100.0, 1e6, -1e6, 1e154,
    2.0, 9.81, 1e-12, 1e-6, 0.01, 1e15,
};
#define N_SPECIAL (sizeof SPECIAL / sizeof SPECIAL[0])

/* mostly special values and small numbers, sometimes any bit pattern */
static double real(Input *in) {
    const uint8_t sel = u8(in);
    if (sel < 128) return SPECIAL[sel % N_SPECIAL];
    if (sel < 224) return (double)(int8_t)u8(in) / 16.0;
    return raw_double(in);
}

static fmi2ValueReference vr(Input *in) {
    const uint8_t sel = u8(in);
    if (sel < 240) return sel % (fmu_model_info.n_real + 3);
    return sel < 248 ? UINT32_MAX - (sel - 240) : u32(in);
}

/* an array length: usually small, at most MAX_ARRAY (the harness allocates exactly that) */
static size_t length(Input *in) {
    const uint8_t sel = u8(in);
    return sel < 192 ? sel % 6 : sel % (MAX_ARRAY + 1);
}

/* ---- callbacks: logging that records, allocation that can fail ---- */

static int log_errors;
static char last_message[2048];
static long alloc_countdown = -1;  /* the allocation that many calls ahead fails, -1: none */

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
    if (status == fmi2Error || status == fmi2Fatal) log_errors++;
    if ((unsigned)status > fmi2Pending) abort();
}

static void *fuzz_calloc(size_t n, size_t size) {
    if (alloc_countdown >= 0 && alloc_countdown-- == 0) return NULL;
    return calloc(n, size);
}

static void fuzz_free(void *p) { free(p); }

static const fmi2CallbackFunctions CALLBACKS = {logger, fuzz_calloc, fuzz_free, NULL, NULL};
static const fmi2CallbackFunctions QUIET = {NULL, fuzz_calloc, fuzz_free, NULL, NULL};
static const fmi2CallbackFunctions NO_ALLOCATOR = {logger, NULL, fuzz_free, NULL, NULL};

/* ---- the run ---- */

typedef struct {
    fmi2Component c;
    bool logs;       /* a logger was given */
    bool co_simulation;
} Slot;

#define FMU_STATES 4

typedef struct {
    Slot slots[SLOTS];
    fmi2FMUstate states[FMU_STATES];
    int interface[FMU_STATES];   /* of the instance that made each state: 0 ME, 1 CS, -1 unknown */
    unsigned char *bytes;   /* the last serialized state */
    size_t n_bytes;
    double budget;
    bool huge_step_used;
} Run;

static void check_status(fmi2Status s) {
    if ((unsigned)s > fmi2Pending) abort();
}

/* a refused call on an instance with a logger must have said why, naming the call */
static void expect_logged(const Slot *slot, fmi2Status s, int errors_before, const char *function) {
    check_status(s);
    if (s != fmi2Error || !slot->c || !slot->logs) return;
    if (log_errors == errors_before || !strstr(last_message, function)) {
        fprintf(stderr, "%s returned fmi2Error without a message naming it (last: \"%s\")\n", function,
                last_message);
        abort();
    }
}

static fmi2Status last_status;
static int trace = -1;  /* FUZZ_TRACE=1 in the environment: print every call (to debug an input) */

#define CALL(slot, function, ...)                                                           \
    do {                                                                                    \
        const int errors_ = log_errors;                                                     \
        const fmi2Status status_ = function(__VA_ARGS__);                                   \
        if (trace) fprintf(stderr, "%s -> %d %s\n", #function, (int)status_,                \
                           status_ == fmi2Error ? last_message : "");                       \
        expect_logged((slot), status_, errors_, #function);                                 \
        last_status = status_;                                                              \
    } while (0)

/* Reals that fmi2OK may never return non-finite: everything but parameters */
static bool must_be_finite(fmi2ValueReference r) {
    if (r >= fmu_model_info.n_real) return false;
    return fmu_model_info.variables[r].causality != FMU_PARAMETER;
}

static void finite_or_abort(const double *values, size_t n, const char *what) {
    for (size_t k = 0; k < n; k++) {
        if (!isfinite(values[k])) {
            fprintf(stderr, "%s returned fmi2OK with a non-finite value %g at %zu\n", what, values[k], k);
            abort();
        }
    }
}

static uint32_t crc32(const unsigned char *bytes, size_t n) {
    uint32_t crc = 0xFFFFFFFFu;
    for (size_t i = 0; i < n; i++) {
        crc ^= bytes[i];
        for (int k = 0; k < 8; k++) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
    }
    return ~crc;
}

static void put_u32(unsigned char *p, uint32_t v) {
    for (int k = 0; k < 4; k++) p[k] = (unsigned char)(v >> (8 * k));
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
    if (!slot->c && callbacks && callbacks->logger && callbacks->allocateMemory && log_errors == errors) {
        fprintf(stderr, "fmi2Instantiate returned NULL without a message\n");
        abort();
    }
    (void)run;
}

static void op_get_real(Input *in, Slot *slot) {
    const size_t n = length(in);
    const uint8_t flags = u8(in);
    fmi2ValueReference *refs = malloc(n * sizeof *refs + 1);
    double *values = malloc(n * sizeof *values + 1);
    for (size_t k = 0; k < n; k++) refs[k] = vr(in);
    CALL(slot, fmi2GetReal, slot->c, flags & 1 ? NULL : refs, n, flags & 2 ? NULL : values);
    if (last_status == fmi2OK)
        for (size_t k = 0; k < n; k++)
            if (must_be_finite(refs[k])) finite_or_abort(&values[k], 1, "fmi2GetReal");
    free(refs);
    free(values);
}

static void op_set_real(Input *in, Slot *slot) {
    const size_t n = length(in);
    const uint8_t flags = u8(in);
    fmi2ValueReference *refs = malloc(n * sizeof *refs + 1);
    double *values = malloc(n * sizeof *values + 1);
    for (size_t k = 0; k < n; k++) {
        refs[k] = vr(in);
        values[k] = real(in);
    }
    CALL(slot, fmi2SetReal, slot->c, flags & 1 ? NULL : refs, n, flags & 2 ? NULL : values);
    free(refs);
    free(values);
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
    static const fmi2String names[] = {"logEvents", "logStatusWarning", "logStatusError", "logCalls",
                                       "logNothing", NULL, ""};
    const size_t n = length(in) % 5;
    fmi2String categories[5];
    for (size_t k = 0; k < n; k++) categories[k] = names[u8(in) % 7];
    const uint8_t flags = u8(in);
    CALL(slot, fmi2SetDebugLogging, slot->c, flags & 1, n, flags & 2 ? NULL : categories);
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
    CALL(slot, fmi2GetDirectionalDerivative, slot->c, flags & 1 ? NULL : unknown, nu, flags & 2 ? NULL : known, nk,
         flags & 4 ? NULL : seed, flags & 8 ? NULL : out);
    if (last_status == fmi2OK) finite_or_abort(out, nu, "fmi2GetDirectionalDerivative");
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
    double t = current_time(slot);
    if ((mode & 3) == 1) t += real(in) * 1e-12;
    else if ((mode & 3) == 2) t = real(in);
    const double h = real(in);
    /* the work bound: positive finite steps spend the budget; one step may exceed it */
    if (h > 0.0 && isfinite(h)) {
        if (h > run->budget) {
            if (run->huge_step_used) return;
            run->huge_step_used = true;
        } else {
            run->budget -= h;
        }
    }
    if (trace) fprintf(stderr, "fmi2DoStep(t = %.17g, h = %.17g)\n", t, h);
    CALL(slot, fmi2DoStep, slot->c, t, h, mode & 4 ? fmi2True : fmi2False);
}

/* a few valid steps with the inputs changing: reaches deeper states in few bytes */
static void op_simulate(Run *run, Input *in, Slot *slot) {
    const int n = 1 + u8(in) % 8;
    const fmi2ValueReference tau[2] = {15, 16};
    for (int k = 0; k < n; k++) {
        double values[2];
        values[0] = real(in);
        values[1] = real(in);
        CALL(slot, fmi2SetReal, slot->c, tau, 2, values);
        if (slot->co_simulation) {
            const double h = 0.01 * (1 + u8(in) % 50);
            if (h > run->budget) return;
            run->budget -= h;
            CALL(slot, fmi2DoStep, slot->c, current_time(slot), h, fmi2True);
        } else {
            double x[STATES], dx[STATES];
            CALL(slot, fmi2GetContinuousStates, slot->c, x, STATES);
            CALL(slot, fmi2GetDerivatives, slot->c, dx, STATES);
            if (last_status == fmi2OK) {
                finite_or_abort(dx, STATES, "fmi2GetDerivatives");
                for (int i = 0; i < STATES; i++) x[i] += 0.01 * dx[i];
                CALL(slot, fmi2SetContinuousStates, slot->c, x, STATES);
            }
        }
    }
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
    case 6:
        CALL(slot, fmi2GetDerivatives, slot->c, null ? NULL : x, n);
        if (last_status == fmi2OK) finite_or_abort(x, n, "fmi2GetDerivatives");
        break;
    case 7: CALL(slot, fmi2GetEventIndicators, slot->c, null ? NULL : x, n); break;
    case 8:
        CALL(slot, fmi2GetContinuousStates, slot->c, null ? NULL : x, n);
        if (last_status == fmi2OK) finite_or_abort(x, n, "fmi2GetContinuousStates");
        break;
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
    case 1:
        CALL(slot, fmi2GetRealStatus, slot->c, kind, null ? NULL : &r);
        if (last_status == fmi2OK) finite_or_abort(&r, 1, "fmi2GetRealStatus");
        break;
    case 2: CALL(slot, fmi2GetIntegerStatus, slot->c, kind, null ? NULL : &i); break;
    case 3: CALL(slot, fmi2GetBooleanStatus, slot->c, kind, null ? NULL : &b); break;
    case 4: CALL(slot, fmi2GetStringStatus, slot->c, kind, null ? NULL : &s); break;
    case 5: CALL(slot, fmi2CancelStep, slot->c); break;
    case 6: CALL(slot, fmi2SetRealInputDerivatives, slot->c, refs, 2, order, values); break;
    default: CALL(slot, fmi2GetRealOutputDerivatives, slot->c, refs, 2, order, values); break;
    }
}

static void op_setup(Input *in, Slot *slot) {
    const uint8_t flags = u8(in);
    const double tolerance = real(in), start = real(in), stop = real(in);
    CALL(slot, fmi2SetupExperiment, slot->c, flags & 1, tolerance, start, (flags & 2) != 0, stop);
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
        if (last_status == fmi2OK) run->interface[index] = slot->co_simulation;
        break;
    case 1: CALL(slot, fmi2SetFMUstate, slot->c, null ? NULL : *state); break;
    case 2:
        CALL(slot, fmi2FreeFMUstate, slot->c, null ? NULL : state);
        if (last_status == fmi2OK) run->interface[index] = -1;
        break;
    case 3: {
        size_t size = 0;
        CALL(slot, fmi2SerializedFMUstateSize, slot->c, *state, null ? NULL : &size);
        if (last_status != fmi2OK) break;
        /* a buffer of the size, or of what the input says */
        const size_t room = which & 0x40 ? size - (size > 0) * (u8(in) % 2) : size;
        unsigned char *bytes = malloc(room + 1);
        CALL(slot, fmi2SerializeFMUstate, slot->c, *state, which & 0x20 ? NULL : (fmi2Byte *)bytes, room);
        if (last_status == fmi2OK) {
            free(run->bytes);
            run->bytes = bytes;
            run->n_bytes = size;
            /* what the FMU serialized, an instance of the same interface deserializes (given memory) */
            fmi2FMUstate copy = NULL;
            const int errors = log_errors;
            const long countdown = alloc_countdown;
            alloc_countdown = -1;
            if (run->interface[index] == slot->co_simulation &&
                fmi2DeSerializeFMUstate(slot->c, (fmi2Byte *)bytes, size, &copy) != fmi2OK) {
                fprintf(stderr, "a serialized state does not deserialize: %s\n",
                        log_errors > errors ? last_message : "(no message)");
                abort();
            }
            fmi2FreeFMUstate(slot->c, &copy);
            alloc_countdown = countdown;
        } else {
            free(bytes);
        }
        break;
    }
    case 4: {
        /* mutate the last serialized bytes (or take raw bytes), then maybe repair them */
        size_t n = run->bytes && !(which & 0x40) ? run->n_bytes : length(in) * 8;
        const uint8_t edits = u8(in) % 8, repair = u8(in);
        if (repair & 4) n = n > 0 ? n - 1 - u8(in) % (n < 8 ? n : 8) : 0;
        else if (repair & 8) n += 1 + u8(in) % 8;
        unsigned char *bytes = calloc(n + 1, 1);
        if (run->bytes && !(which & 0x40)) memcpy(bytes, run->bytes, n < run->n_bytes ? n : run->n_bytes);
        else
            for (size_t k = 0; k < n; k++) bytes[k] = u8(in);
        /* the layout of fmu_state.h: a header, interface, life-cycle state, flags, 5 times, the Reals */
        const size_t header = 8 + 4 + 4 + 2 + strlen(fmu_model_info.model_identifier) + 2 +
                              strlen(fmu_model_info.guid);
        for (uint8_t e = 0; e < edits && n > 0; e++) {
            size_t at = (size_t)u8(in) * 3 % n;
            const uint8_t how = u8(in);
            if (how >= 200) {
                /* a field: life-cycle state, flags, a time, or a Real value */
                const size_t field = u8(in) % (7 + fmu_model_info.n_real);
                at = field == 0 ? header + 4 : field == 1 ? header + 8 : header + 12 + 8 * (field - 2);
                if (field >= 7) at += 4;  /* past the count of Reals */
                if (field <= 1 && at + 4 <= n) put_u32(bytes + at, field == 0 ? 1u << (u8(in) % 11) : u8(in) % 4);
                else if (field > 1 && at + 8 <= n) {
                    const double x = real(in);
                    memcpy(bytes + at, &x, 8);
                }
            } else if (how < 96) {
                bytes[at] = u8(in);
            } else if (how < 160 && at + 8 <= n) {
                const double x = real(in);
                memcpy(bytes + at, &x, 8);
            } else if (at + 4 <= n) {
                put_u32(bytes + at, u32(in));
            }
        }
        if ((repair & 1) && n >= 16) put_u32(bytes + 12, (uint32_t)n);
        if ((repair & 2) && n >= 4) put_u32(bytes + n - 4, crc32(bytes, n - 4));
        CALL(slot, fmi2DeSerializeFMUstate, slot->c, null ? NULL : (fmi2Byte *)bytes, n,
             (repair & 0x80) ? NULL : state);
        if (last_status == fmi2OK) run->interface[index] = slot->co_simulation;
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

static void run_input(Run *run, Input *in) {
    int allocator_armed = 0;  /* ops left during which an allocation may fail */
    for (int op = 0; op < MAX_OPS && in->n > 0; op++) {
        const uint8_t code = u8(in);
        Slot *slot = &run->slots[(code >> 7) & 1];
        if (allocator_armed > 0 && --allocator_armed == 0) alloc_countdown = -1;
        switch ((code & 0x7F) % 21) {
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
        case 20:
            /* the allocation that many calls ahead fails, during the next op */
            alloc_countdown = u8(in) % 4;
            allocator_armed = 2;
            break;
        default: op_simulate(run, in, slot); break;
        }
    }
    alloc_countdown = -1;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    Input in = {data, size};
    if (trace < 0) trace = getenv("FUZZ_TRACE") != NULL;
    Run run;
    memset(&run, 0, sizeof run);
    run.budget = SIM_BUDGET;
    for (int k = 0; k < FMU_STATES; k++) run.interface[k] = -1;
    log_errors = 0;
    last_message[0] = '\0';
    /* start with an instance of the interface the first byte chooses, initialized or not */
    const uint8_t first = u8(&in);
    Slot *slot = &run.slots[0];
    slot->co_simulation = first & 1;
    slot->logs = true;
    slot->c = fmi2Instantiate("fuzz", slot->co_simulation ? fmi2CoSimulation : fmi2ModelExchange,
                              fmu_model_info.guid, NULL, &CALLBACKS, fmi2False, fmi2False);
    if (!slot->c) abort();
    if (first & 2) {
        CALL(slot, fmi2EnterInitializationMode, slot->c);
        CALL(slot, fmi2ExitInitializationMode, slot->c);
        if (!slot->co_simulation && (first & 4)) CALL(slot, fmi2EnterContinuousTimeMode, slot->c);
    }
    run_input(&run, &in);
    /* everything goes back: LeakSanitizer then checks the FMU freed what it took */
    for (int k = 0; k < FMU_STATES; k++) free(run.states[k]);
    for (int k = 0; k < SLOTS; k++) fmi2FreeInstance(run.slots[k].c);
    free(run.bytes);
    return 0;
}
