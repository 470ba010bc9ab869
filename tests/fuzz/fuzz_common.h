/* What the fuzz harnesses share (fuzz_fmi2.c, fuzz_fmi3.c): reading the input bytes as
 * numbers, lengths and special values; the bookkeeping of the logger, the failing
 * allocations and the work budget; the promise checks (a defined status, a logged error
 * naming the refused call, finite values from an OK call) and the CALL macro that makes
 * them; and the mutation of a serialized FMU state in the byte layout of
 * fmu_src/framework/fmu_state.h (a header, the life-cycle state, flags, five times, the
 * Reals), with or without a repaired length and checksum.
 *
 * Each harness includes its FMI header first and defines, before including this one, its
 * type Slot (an instance: with the fields `c`, the instance, and `logs`, a logger was
 * given) and:
 *   FUZZ_FMI          "fmi2" or "fmi3": the prefix of the messages
 *   FUZZ_OK, FUZZ_ERROR, FUZZ_FATAL, FUZZ_LAST_STATUS   its status values OK, Error,
 *                     Fatal and the largest defined one
 *   FUZZ_FMU_STATE    its type of FMU state
 *
 * Everything here is static (inline): each harness is one translation unit. */
#ifndef FUZZ_COMMON_H
#define FUZZ_COMMON_H

#include <float.h>
#include <math.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#if !defined(FUZZ_FMI) || !defined(FUZZ_OK) || !defined(FUZZ_ERROR) || !defined(FUZZ_FATAL) || !defined(FUZZ_LAST_STATUS) || \
    !defined(FUZZ_FMU_STATE)
#error "the harness defines Slot and the FUZZ_ macros above before including fuzz_common.h"
#endif

#define MAX_ARRAY 24
#define MAX_OPS 64
#define SLOTS 2
#define FMU_STATES 4
#define SIM_BUDGET 20.0     /* seconds of simulated time per input, all steps together */

typedef struct {
    const uint8_t *p;
    size_t n;
} Input;

static inline uint8_t u8(Input *in) {
    if (in->n == 0) return 0;
    in->n--;
    return *in->p++;
}

static inline uint32_t u32(Input *in) {
    uint32_t v = 0;
    for (int k = 0; k < 4; k++) v |= (uint32_t)u8(in) << (8 * k);
    return v;
}

static inline double raw_double(Input *in) {
    uint64_t v = 0;
    for (int k = 0; k < 8; k++) v |= (uint64_t)u8(in) << (8 * k);
    double x;
    memcpy(&x, &v, sizeof x);
    return x;
}

/* make_corpus.py names these by position */
static const double SPECIAL[] = {
    0.0, -0.0, 1.0, -1.0, 0.5, 0.1, 1e-3, 1e-9, 1e-300, 4.9406564584124654e-324, DBL_MIN, 1e300, DBL_MAX,
    -DBL_MAX, INFINITY, -INFINITY, NAN, -NAN, 3.0, 3.14159265358979, -3.0, 10.0, 100.0, 1e6, -1e6, 1e154,
    2.0, 9.81, 1e-12, 1e-6, 0.01, 1e15,
};
#define N_SPECIAL (sizeof SPECIAL / sizeof SPECIAL[0])

/* mostly special values and small numbers, sometimes any bit pattern */
static inline double real(Input *in) {
    const uint8_t sel = u8(in);
    if (sel < 128) return SPECIAL[sel % N_SPECIAL];
    if (sel < 224) return (double)(int8_t)u8(in) / 16.0;
    return raw_double(in);
}

/* a value reference: mostly one of the model's n (or just past them), sometimes far out */
static inline uint32_t value_reference(Input *in, uint32_t n) {
    const uint8_t sel = u8(in);
    if (sel < 240) return sel % (n + 3);
    return sel < 248 ? UINT32_MAX - (sel - 240) : u32(in);
}

/* an array length: usually small, at most MAX_ARRAY (the harnesses allocate exactly that) */
static inline size_t length(Input *in) {
    const uint8_t sel = u8(in);
    return sel < 192 ? sel % 6 : sel % (MAX_ARRAY + 1);
}

static inline uint32_t crc32(const unsigned char *bytes, size_t n) {
    uint32_t crc = 0xFFFFFFFFu;
    for (size_t i = 0; i < n; i++) {
        crc ^= bytes[i];
        for (int k = 0; k < 8; k++) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
    }
    return ~crc;
}

static inline void put_u32(unsigned char *p, uint32_t v) {
    for (int k = 0; k < 4; k++) p[k] = (unsigned char)(v >> (8 * k));
}

/* The length of the header of a serialized state, up to the interface field (fmu_state.h). */
static inline size_t state_header_length(const char *model_identifier, const char *guid) {
    return 8 + 4 + 4 + 2 + strlen(model_identifier) + 2 + strlen(guid);
}

/* Serialized-state bytes to deserialize: the last serialized ones (when `last` is given and
 * the input agrees) or raw bytes of the input, shortened or lengthened, with up to 7 edits
 * (bytes, doubles, words, or a field of the layout: life-cycle state, flags, a time, a Real
 * value), then maybe with the length field and the checksum repaired. Returns a buffer of
 * *n_out bytes (+1) the caller frees; *null_state is set when the input asks for a NULL
 * FMUState argument. */
static inline unsigned char *mutated_state(Input *in, uint8_t which, const unsigned char *last, size_t n_last,
                                           size_t header, size_t n_real, size_t *n_out, bool *null_state) {
    const bool from_last = last && !(which & 0x40);
    size_t n = from_last ? n_last : length(in) * 8;
    const uint8_t edits = u8(in) % 8, repair = u8(in);
    if (repair & 4) n = n > 0 ? n - 1 - u8(in) % (n < 8 ? n : 8) : 0;
    else if (repair & 8) n += 1 + u8(in) % 8;
    unsigned char *bytes = malloc(n + 1);  /* not calloc: fuzz_fmi3.c makes the FMU's fail */
    if (!bytes) abort();
    memset(bytes, 0, n + 1);
    if (from_last) memcpy(bytes, last, n < n_last ? n : n_last);
    else
        for (size_t k = 0; k < n; k++) bytes[k] = u8(in);
    for (uint8_t e = 0; e < edits && n > 0; e++) {
        size_t at = (size_t)u8(in) * 3 % n;
        const uint8_t how = u8(in);
        if (how >= 200) {
            /* a field: life-cycle state, flags, a time, or a Real value */
            const size_t field = u8(in) % (7 + n_real);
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
    *null_state = (repair & 0x80) != 0;
    *n_out = n;
    return bytes;
}

/* ---- the logger's record, the failing allocations ---- */

static int log_errors;               /* errors (and fatal errors) logged during this input */
static char last_message[2048];
static long alloc_countdown = -1;    /* the allocation that many calls ahead fails, -1: none */
static int trace = -1;               /* FUZZ_TRACE=1 in the environment: print every call (to debug an input) */
static int last_status;              /* of the last CALL */

/* what each input starts from */
static inline void begin_input(void) {
    if (trace < 0) trace = getenv("FUZZ_TRACE") != NULL;
    log_errors = 0;
    last_message[0] = '\0';
}

/* the logger's bookkeeping, after it has written last_message */
static inline void logged(int status) {
    if (status == FUZZ_ERROR || status == FUZZ_FATAL) log_errors++;
    if ((unsigned)status > FUZZ_LAST_STATUS) abort();
}

/* whether the allocation asked for now is the one that fails */
static inline bool allocation_fails(void) { return alloc_countdown >= 0 && alloc_countdown-- == 0; }

/* the op that arms the allocator: the allocation that many calls ahead fails, during the next op */
static inline void arm_allocator(Input *in, int *armed) {
    alloc_countdown = u8(in) % 4;
    *armed = 2;
}

/* at each op: disarm the allocator once its op is over */
static inline void allocator_tick(int *armed) {
    if (*armed > 0 && --*armed == 0) alloc_countdown = -1;
}

/* memory for a check of the harness's own: returns the countdown to put back afterwards */
static inline long memory_given(void) {
    const long countdown = alloc_countdown;
    alloc_countdown = -1;
    return countdown;
}

/* ---- the promises ---- */

static inline void check_status(int s) {
    if ((unsigned)s > FUZZ_LAST_STATUS) abort();
}

/* a refused call on an instance with a logger must have said why, naming the call */
static inline void expect_logged(bool logs, int s, int errors_before, const char *function) {
    check_status(s);
    if (s != FUZZ_ERROR || !logs) return;
    if (log_errors == errors_before || !strstr(last_message, function)) {
        fprintf(stderr, "%s returned " FUZZ_FMI "Error without a message naming it (last: \"%s\")\n", function,
                last_message);
        abort();
    }
}

/* an instantiation that returned NULL where a logger could say why must have said so */
static inline void expect_instantiate_message(bool could_log, bool made, int errors_before, const char *what) {
    if (!made && could_log && log_errors == errors_before) {
        fprintf(stderr, "%s returned NULL without a message\n", what);
        abort();
    }
}

/* CALL, and the n values at out that an OK status hands out must be finite */
#define CALL_FINITE(out, n, slot, function, ...)                                            \
    do {                                                                                    \
        CALL(slot, function, __VA_ARGS__);                                                  \
        if (last_status == FUZZ_OK) finite_or_abort((out), (n), #function);                       \
    } while (0)

#define CALL(slot, function, ...)                                                           \
    do {                                                                                    \
        const int errors_ = log_errors;                                                     \
        const int status_ = (int)function(__VA_ARGS__);                                     \
        if (trace) fprintf(stderr, "%s -> %d %s\n", #function, status_,                     \
                           status_ == FUZZ_ERROR ? last_message : "");                      \
        expect_logged((slot)->c && (slot)->logs, status_, errors_, #function);              \
        last_status = status_;                                                              \
    } while (0)

static inline void finite_or_abort(const double *values, size_t n, const char *what) {
    for (size_t k = 0; k < n; k++) {
        if (!isfinite(values[k])) {
            fprintf(stderr, "%s returned " FUZZ_FMI "OK with a non-finite value %g at %zu\n", what, values[k], k);
            abort();
        }
    }
}

/* the values got for refs that must be finite (the others: parameters) */
static inline void finite_where(const double *values, const uint32_t *refs, size_t n, bool (*must)(uint32_t),
                                const char *what) {
    for (size_t k = 0; k < n; k++)
        if (must(refs[k])) finite_or_abort(&values[k], 1, what);
}

/* a state the FMU serialized that an instance which must take it did not deserialize */
static inline void not_deserialized(int errors_before) {
    fprintf(stderr, "a serialized state does not deserialize: %s\n",
            log_errors > errors_before ? last_message : "(no message)");
    abort();
}

/* ---- the run: what an input does to up to two instances ---- */

typedef struct {
    Slot slots[SLOTS];
    FUZZ_FMU_STATE states[FMU_STATES];
    int made_by[FMU_STATES];    /* the kind of instance that made (or took) each state, -1: unknown */
    unsigned char *bytes;       /* the last serialized state */
    size_t n_bytes;
    double budget;
    bool huge_step_used;
} Run;

static inline void start_run(Run *run) {
    begin_input();
    memset(run, 0, sizeof *run);
    run->budget = SIM_BUDGET;
    for (int k = 0; k < FMU_STATES; k++) run->made_by[k] = -1;
}

/* bytes (malloc'd) the FMU serialized: the last serialized state from now on */
static inline void keep_serialized(Run *run, unsigned char *bytes, size_t size) {
    free(run->bytes);
    run->bytes = bytes;
    run->n_bytes = size;
}

/* the ops of the input, at most MAX_OPS: a byte each (bit 7: the slot, the rest modulo
 * n_ops: the op) and what the op reads; op n_ops - 1 arms the allocator, op() does the others */
static inline void run_ops(Run *run, Input *in, unsigned n_ops, void (*op)(Run *, Input *, Slot *, unsigned)) {
    int allocator_armed = 0;  /* ops left during which an allocation may fail */
    for (int k = 0; k < MAX_OPS && in->n > 0; k++) {
        const uint8_t code = u8(in);
        Slot *slot = &run->slots[(code >> 7) & 1];
        allocator_tick(&allocator_armed);
        const unsigned which = (code & 0x7Fu) % n_ops;
        if (which == n_ops - 1) arm_allocator(in, &allocator_armed);
        else op(run, in, slot, which);
    }
    alloc_countdown = -1;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* ---- what the ops read ---- */

/* a get or set of Reals (Float64): the length and the flags the input gives (1: NULL refs,
 * 2: NULL values; the others the harness's), the buffers for them (values: `room` bytes
 * past the n values), to fill and free */
typedef struct {
    size_t n;
    uint8_t flags;
    uint32_t *refs;
    double *values;
} Reals;

static inline Reals reals_of(Input *in, size_t room) {
    Reals r;
    r.n = length(in);
    r.flags = u8(in);
    r.refs = malloc(r.n * sizeof *r.refs + 1);
    r.values = malloc(r.n * sizeof *r.values + room);
    return r;
}

static inline void free_reals(Reals *r) {
    free(r->refs);
    free(r->values);
}

/* setupExperiment (FMI 2.0) or enterInitializationMode (FMI 3.0) */
typedef struct {
    uint8_t flags;  /* 1: tolerance defined, 2: stop time defined */
    double tolerance, start, stop;
} Experiment;

static inline Experiment experiment(Input *in) {
    Experiment e;
    e.flags = u8(in);
    e.tolerance = real(in);
    e.start = real(in);
    e.stop = real(in);
    return e;
}

/* setDebugLogging: up to 5 categories (some not the model's, NULL, empty), then flags
 * (1: logging on, 2: a NULL array) */
typedef struct {
    const char *names[5];
    size_t n;
    uint8_t flags;
} Categories;

static inline Categories log_categories(Input *in) {
    static const char *const names[] = {"logEvents", "logStatusWarning", "logStatusError", "logCalls",
                                        "logNothing", NULL, ""};
    Categories c;
    c.n = length(in) % 5;
    for (size_t k = 0; k < c.n; k++) c.names[k] = names[u8(in) % 7];
    c.flags = u8(in);
    return c;
}

/* a doStep as the input says (mode: its first byte; now: the instance's time): the
 * communication point and the step; false when the work bound refuses it (positive finite
 * steps spend the budget; one step per input may exceed it) */
static inline bool step_of(Input *in, uint8_t mode, double now, double *budget, bool *huge_step_used, double *t,
                           double *h) {
    *t = now;
    if ((mode & 3) == 1) *t += real(in) * 1e-12;
    else if ((mode & 3) == 2) *t = real(in);
    *h = real(in);
    if (*h > 0.0 && isfinite(*h)) {
        if (*h > *budget) {
            if (*huge_step_used) return false;
            *huge_step_used = true;
        } else {
            *budget -= *h;
        }
    }
    return true;
}

/* a valid step of a simulation, from the budget; 0 when it is spent */
static inline double simulation_step(Input *in, double *budget) {
    const double h = 0.01 * (1 + u8(in) % 50);
    if (h > *budget) return 0.0;
    *budget -= h;
    return h;
}

/* the buffer for serializing a state of `size` bytes: that size, or what the input says */
static inline size_t serialize_room(Input *in, uint8_t which, size_t size) {
    return which & 0x40 ? size - (size > 0) * (u8(in) % 2) : size;
}

#endif
