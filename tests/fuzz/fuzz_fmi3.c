/* libFuzzer harness of the FMI 3.0 layer: the input bytes become a sequence of FMI 3.0
 * calls on up to two instances of CartPole (Model Exchange, Co-Simulation, Co-Simulation
 * with event mode), linked in directly and driven through fmi3Functions.h only: getters
 * and setters of every type (Float64, the Int64 of the Enumeration, and the types the
 * model has no variables of) with any value reference, value, nValues and NULL pointer;
 * calls in every state; event mode and step mode; FMU states got, set, serialized,
 * mutated and deserialized; directional and adjoint derivatives; failing allocations.
 *
 * The harness knows the model only from its FMI 3.0 model description, which the build
 * passes in (tools/hardening.py): FUZZ_TOKEN, the instantiation token; FUZZ_IDENTIFIER,
 * the model identifier; FUZZ_STATES, the number of continuous states; FUZZ_VARIABLES, one
 * letter per value reference:
 *   p Float64 parameter (may hold a non-finite value until initialization refuses it),
 *   u Float64 input, f any other Float64, t the independent variable time,
 *   e Int64 (an Enumeration), i Int32, b Boolean.
 *
 * FMI 3.0 has no memory callbacks: the FMU allocates with the C library. The build links
 * with -Wl,--wrap=calloc, so every calloc of the FMU passes through __wrap_calloc below,
 * which fails on request (op 21) like the FMI 2.0 harness's allocator.
 *
 * Besides the sanitizers, the harness checks the FMU's promises and aborts when one is
 * broken: every call returns a defined status; a call on an instance with a logger that
 * returns fmi3Error has logged an error naming the call; fmi3OK never hands out a
 * non-finite Float64 (but a parameter's), derivative, state, nominal, sensitivity or
 * last successful time; a state the FMU serialized deserializes again in an instance that
 * must take it (the same kind; Co-Simulation with event mode also takes those of
 * Co-Simulation without).
 *
 *   python build.py fuzz --harness fmi3 --seconds N
 *   build/fuzz/fuzz_fmi3_replay FILE|DIR ...   (without libFuzzer; FUZZ_TRACE=1 prints the calls)
 *
 * Work per input is bounded as in fuzz_fmi2.c: at most MAX_OPS calls, a budget of
 * simulated time for the Co-Simulation steps, the integrators' step limit lowered. */
#include <math.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3Functions.h"

typedef enum { MODEL_EXCHANGE, CO_SIMULATION, CO_SIMULATION_EVENTS } Kind;

typedef struct {
    fmi3Instance c;
    bool logs;  /* a logger was given */
    Kind kind;
} Slot;

/* for fuzz_common.h; Run.made_by: the Kind of the instance that made (or took) each state */
#define FUZZ_FMI "fmi3"
#define FUZZ_OK fmi3OK
#define FUZZ_ERROR fmi3Error
#define FUZZ_FATAL fmi3Fatal
#define FUZZ_LAST_STATUS fmi3Fatal
#define FUZZ_FMU_STATE fmi3FMUState
#include "fuzz_common.h"

#ifndef FUZZ_TOKEN
#error "FUZZ_TOKEN, FUZZ_IDENTIFIER and FUZZ_VARIABLES come from the build (tools/hardening.py)"
#endif

#define STATES FUZZ_STATES  /* the continuous states of the model description */

static const char VARIABLES[] = FUZZ_VARIABLES;
#define N_VR ((uint32_t)(sizeof VARIABLES - 1))

static fmi3ValueReference vr(Input *in) { return value_reference(in, N_VR); }

/* the Float64 values fmi3OK may never return non-finite: all but parameters' */
static bool must_be_finite(uint32_t r) { return r < N_VR && VARIABLES[r] != 'p'; }

/* the number of Float64 variables of the table (time is not one), as in a serialized state */
static size_t n_float64(void) {
    size_t n = 0;
    for (uint32_t k = 0; k < N_VR; k++) n += VARIABLES[k] == 'p' || VARIABLES[k] == 'u' || VARIABLES[k] == 'f';
    return n;
}

/* a value reference of the given kind, chosen by the input (UINT32_MAX when there is none) */
static fmi3ValueReference vr_of_kind(Input *in, const char *kinds) {
    fmi3ValueReference found[64];
    size_t n = 0;
    for (uint32_t k = 0; k < N_VR && n < 64; k++)
        if (strchr(kinds, VARIABLES[k])) found[n++] = k;
    const uint8_t sel = u8(in);
    return n ? found[sel % n] : UINT32_MAX;
}

/* ---- callbacks: logging that records; calloc that can fail ---- */

void *__real_calloc(size_t n, size_t size);
void *__wrap_calloc(size_t n, size_t size);

void *__wrap_calloc(size_t n, size_t size) {
    return allocation_fails() ? NULL : __real_calloc(n, size);
}

static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message) {
    (void)env;
    if (category) (void)strlen(category);  /* a terminated string */
    snprintf(last_message, sizeof last_message, "%s", message ? message : "(NULL)");
    logged((int)status);
}

/* the harness's own zeroed memory: malloc, so that a calloc meant to fail is the FMU's */
static void *zeroed(size_t n, size_t size) {
    void *p = malloc(n * size);
    if (!p) abort();
    return memset(p, 0, n * size);
}

/* a value of any of the types without variables */
typedef union {
    fmi3Float64 f64;
    fmi3UInt64 u64;
    fmi3String s;
    fmi3Binary bin;
    fmi3Clock clock;
    fmi3IntervalQualifier q;
} Any;

/* ---- the ops ---- */

static bool co_simulation(const Slot *slot) { return slot->kind != MODEL_EXCHANGE; }

/* Must an instance of this kind take a state made by an instance of kind made_by? Those of
 * its own kind, and Co-Simulation with event mode also the states of Co-Simulation without
 * (a state saved in event mode is no Co-Simulation state without it: fmu_state_check). */
static bool takes_states_of(Kind kind, int made_by) {
    return (int)kind == made_by || (kind == CO_SIMULATION_EVENTS && made_by == CO_SIMULATION);
}

/* nValues as the input says: usually right, sometimes off by one or zero */
static size_t n_values(size_t n, uint8_t flags) {
    if (!(flags & 4)) return n;
    return flags & 8 ? n + 1 : n > 0 ? n - 1 : 0;
}

static fmi3Instance instantiate(Slot *slot, Kind kind, const char *name, const char *token, bool logs,
                                fmi3Boolean logging_on, size_t n_required) {
    const fmi3ValueReference required[2] = {0, 1};
    slot->kind = kind;
    slot->logs = logs;
    const fmi3LogMessageCallback log = logs ? logger : NULL;
    if (kind == MODEL_EXCHANGE)
        return fmi3InstantiateModelExchange(name, token, NULL, fmi3False, logging_on, NULL, log);
    return fmi3InstantiateCoSimulation(name, token, NULL, fmi3False, logging_on, kind == CO_SIMULATION_EVENTS,
                                       fmi3False, n_required ? required : NULL, n_required, NULL, log, NULL);
}

static void op_instantiate(Input *in, Slot *slot) {
    const uint8_t flags = u8(in), more = u8(in);
    if (slot->c) fmi3FreeInstance(slot->c);
    const Kind kind = (Kind)((flags & 3) % 3);
    const char *name = (flags & 0x18) == 0x18 ? NULL : (flags & 0x18) == 0x10 ? "" : "fuzz";
    const char *token = flags & 0x20 ? "{not-the-token}" : more & 0x10 ? NULL : FUZZ_TOKEN;
    const bool logs = !(flags & 0x40);
    alloc_countdown = flags & 0x80 ? more % 4 : -1;
    const int errors = log_errors;
    if ((more & 0x60) == 0x60) {
        /* not provided: always NULL, with a message */
        slot->c = fmi3InstantiateScheduledExecution("fuzz", FUZZ_TOKEN, NULL, fmi3False, fmi3False, NULL,
                                                    logs ? logger : NULL, NULL, NULL, NULL);
        slot->logs = logs;
    } else {
        slot->c = instantiate(slot, kind, name, token, logs, more & 1, (more >> 1) % 3);
    }
    alloc_countdown = -1;
    expect_instantiate_message(logs, slot->c != NULL, errors, "an fmi3Instantiate function");
}

/* Float64: room for one value more, which a wrong nValues may take */
static void op_get_float64(Input *in, Slot *slot) {
    Reals r = reals_of(in, sizeof(double));
    for (size_t k = 0; k < r.n; k++) r.refs[k] = r.flags & 0x10 ? vr_of_kind(in, "fut") : vr(in);
    CALL(slot, fmi3GetFloat64, slot->c, r.flags & 1 ? NULL : r.refs, r.n, r.flags & 2 ? NULL : r.values,
         n_values(r.n, r.flags));
    if (last_status == fmi3OK) finite_where(r.values, r.refs, r.n, must_be_finite, "fmi3GetFloat64");
    free_reals(&r);
}

static void op_set_float64(Input *in, Slot *slot) {
    Reals r = reals_of(in, sizeof(double));
    for (size_t k = 0; k < r.n; k++) {
        r.refs[k] = r.flags & 0x10 ? vr_of_kind(in, "pu") : vr(in);
        r.values[k] = real(in);
    }
    r.values[r.n] = 0.0;
    CALL(slot, fmi3SetFloat64, slot->c, r.flags & 1 ? NULL : r.refs, r.n, r.flags & 2 ? NULL : r.values,
         n_values(r.n, r.flags));
    free_reals(&r);
}

/* Int64 (the Enumeration `integrator`), Int32 and Boolean: the types with a getter that
 * may find variables */
static void op_integers(Input *in, Slot *slot) {
    static const fmi3Int64 INT64[] = {1, 2, 0, 3, -1, INT64_MAX, INT64_MIN, 2147483648LL, -2147483649LL};
    const uint8_t which = u8(in);
    const size_t n = length(in);
    fmi3ValueReference *refs = malloc(n * sizeof *refs + 1);
    fmi3Int64 *i64 = zeroed(n + 1, sizeof *i64);
    fmi3Int32 *i32 = zeroed(n + 1, sizeof *i32);
    fmi3Boolean *b = zeroed(n + 1, sizeof *b);
    for (size_t k = 0; k < n; k++) {
        refs[k] = which & 0x10 ? vr_of_kind(in, "eib") : vr(in);
        i64[k] = INT64[u8(in) % (sizeof INT64 / sizeof INT64[0])];
        i32[k] = (fmi3Int32)i64[k];
        b[k] = i64[k] & 1;
    }
    const fmi3ValueReference *r = which & 0x20 ? NULL : refs;
    const size_t nv = n_values(n, which);
    switch ((which & 0xC0) >> 5 | (which & 1)) {
    case 0: CALL(slot, fmi3GetInt64, slot->c, r, n, which & 2 ? NULL : i64, nv); break;
    case 1: CALL(slot, fmi3SetInt64, slot->c, r, n, which & 2 ? NULL : i64, nv); break;
    case 2: CALL(slot, fmi3GetInt32, slot->c, r, n, i32, nv); break;
    case 3: CALL(slot, fmi3SetInt32, slot->c, r, n, i32, nv); break;
    case 4: CALL(slot, fmi3GetBoolean, slot->c, r, n, b, nv); break;
    case 5: CALL(slot, fmi3SetBoolean, slot->c, r, n, b, nv); break;
    case 6: CALL(slot, fmi3GetInt64, slot->c, r, n, i64, n); break;
    default: CALL(slot, fmi3SetInt64, slot->c, r, n, i64, n); break;
    }
    free(refs);
    free(i64);
    free(i32);
    free(b);
}

/* the types the model has no variables of, and clocks: nothing to read, any vr refused */
static void op_other_types(Input *in, Slot *slot) {
    const uint8_t which = u8(in);
    const size_t n = length(in);
    fmi3ValueReference *refs = malloc(n * sizeof *refs + 1);
    Any *values = zeroed(n + 1, sizeof *values), *more = zeroed(n + 1, sizeof *more),
        *qualifiers = zeroed(n + 1, sizeof *qualifiers);
    size_t *sizes = zeroed(n + 1, sizeof *sizes);
    for (size_t k = 0; k < n; k++) {
        refs[k] = vr(in);
        values[k].s = "s";
    }
    const fmi3ValueReference *r = which & 0x80 ? NULL : refs;
    switch ((which & 0x7F) % 28) {
    case 0: CALL(slot, fmi3GetFloat32, slot->c, r, n, (fmi3Float32 *)values, n); break;
    case 1: CALL(slot, fmi3SetFloat32, slot->c, r, n, (const fmi3Float32 *)values, n); break;
    case 2: CALL(slot, fmi3GetInt8, slot->c, r, n, (fmi3Int8 *)values, n); break;
    case 3: CALL(slot, fmi3SetInt8, slot->c, r, n, (const fmi3Int8 *)values, n); break;
    case 4: CALL(slot, fmi3GetUInt8, slot->c, r, n, (fmi3UInt8 *)values, n); break;
    case 5: CALL(slot, fmi3SetUInt8, slot->c, r, n, (const fmi3UInt8 *)values, n); break;
    case 6: CALL(slot, fmi3GetInt16, slot->c, r, n, (fmi3Int16 *)values, n); break;
    case 7: CALL(slot, fmi3SetInt16, slot->c, r, n, (const fmi3Int16 *)values, n); break;
    case 8: CALL(slot, fmi3GetUInt16, slot->c, r, n, (fmi3UInt16 *)values, n); break;
    case 9: CALL(slot, fmi3SetUInt16, slot->c, r, n, (const fmi3UInt16 *)values, n); break;
    case 10: CALL(slot, fmi3GetUInt32, slot->c, r, n, (fmi3UInt32 *)values, n); break;
    case 11: CALL(slot, fmi3SetUInt32, slot->c, r, n, (const fmi3UInt32 *)values, n); break;
    case 12: CALL(slot, fmi3GetUInt64, slot->c, r, n, &values->u64, n); break;
    case 13: CALL(slot, fmi3SetUInt64, slot->c, r, n, &values->u64, n); break;
    case 14: CALL(slot, fmi3GetString, slot->c, r, n, &values->s, n); break;
    case 15: CALL(slot, fmi3SetString, slot->c, r, n, &values->s, n); break;
    case 16: CALL(slot, fmi3GetBinary, slot->c, r, n, sizes, &values->bin, n); break;
    case 17: CALL(slot, fmi3SetBinary, slot->c, r, n, sizes, &values->bin, n); break;
    case 18: CALL(slot, fmi3GetClock, slot->c, r, n, &values->clock); break;
    case 19: CALL(slot, fmi3SetClock, slot->c, r, n, &values->clock); break;
    case 20: CALL(slot, fmi3GetIntervalDecimal, slot->c, r, n, &values->f64, &qualifiers->q); break;
    case 21: CALL(slot, fmi3GetIntervalFraction, slot->c, r, n, &values->u64, &more->u64, &qualifiers->q); break;
    case 22: CALL(slot, fmi3GetShiftDecimal, slot->c, r, n, &values->f64); break;
    case 23: CALL(slot, fmi3GetShiftFraction, slot->c, r, n, &values->u64, &more->u64); break;
    case 24: CALL(slot, fmi3SetIntervalDecimal, slot->c, r, n, &values->f64); break;
    case 25: CALL(slot, fmi3SetIntervalFraction, slot->c, r, n, &values->u64, &more->u64); break;
    case 26: CALL(slot, fmi3SetShiftDecimal, slot->c, r, n, &values->f64); break;
    default: CALL(slot, fmi3SetShiftFraction, slot->c, r, n, &values->u64, &more->u64); break;
    }
    free(refs);
    free(values);
    free(more);
    free(qualifiers);
    free(sizes);
}

static void op_debug_logging(Input *in, Slot *slot) {
    const Categories l = log_categories(in);
    CALL(slot, fmi3SetDebugLogging, slot->c, l.flags & 1, l.n, l.flags & 2 ? NULL : l.names);
}

/* directional (J seed) or adjoint (seed^T J) derivative, sizes right or as the input says */
static void op_derivative(Input *in, Slot *slot, bool adjoint) {
    const size_t nu = length(in), nk = length(in);
    const uint8_t flags = u8(in);
    fmi3ValueReference *unknown = malloc(nu * sizeof *unknown + 1), *known = malloc(nk * sizeof *known + 1);
    const size_t n_seed = adjoint ? nu : nk, n_out = adjoint ? nk : nu;
    double *seed = malloc((n_seed + 1) * sizeof *seed), *out = malloc((n_out + 1) * sizeof *out);
    for (size_t k = 0; k < nu; k++) unknown[k] = flags & 0x10 ? vr_of_kind(in, "fu") : vr(in);
    for (size_t k = 0; k < nk; k++) known[k] = flags & 0x20 ? vr_of_kind(in, "fu") : vr(in);
    for (size_t k = 0; k < n_seed; k++) seed[k] = real(in);
    const size_t wrong = flags & 0x40 ? 1 : 0;
    const fmi3ValueReference *u = flags & 1 ? NULL : unknown, *k = flags & 2 ? NULL : known;
    const double *s = flags & 4 ? NULL : seed;
    double *o = flags & 8 ? NULL : out;
    if (adjoint)
        CALL_FINITE(out, n_out, slot, fmi3GetAdjointDerivative, slot->c, u, nu, k, nk, s, n_seed + wrong, o, n_out);
    else
        CALL_FINITE(out, n_out, slot, fmi3GetDirectionalDerivative, slot->c, u, nu, k, nk, s, n_seed, o, n_out + wrong);
    free(unknown);
    free(known);
    free(seed);
    free(out);
}

/* the instance's current time, as a master would know it (0 when it cannot be read) */
static double current_time(Slot *slot) {
    const fmi3ValueReference time_vr = (fmi3ValueReference)(strchr(VARIABLES, 't') - VARIABLES);
    double t = 0.0;
    if (!slot->c || fmi3GetFloat64(slot->c, &time_vr, 1, &t, 1) != fmi3OK) return 0.0;
    return t;
}

static void do_step(Slot *slot, double t, double h, uint8_t flags) {
    fmi3Boolean event = fmi3False, terminate = fmi3False, early = fmi3False;
    double last = 0.0;
    const bool null = (flags & 0x18) != 0;
    const int which = (flags >> 3) & 3;
    CALL(slot, fmi3DoStep, slot->c, t, h, flags & 4 ? fmi3True : fmi3False,
         null && which == 1 ? NULL : &event, null && which == 2 ? NULL : &terminate,
         null && which == 3 ? NULL : &early, flags & 0x20 ? NULL : &last);
    if (last_status == fmi3OK) finite_or_abort(&last, 1, "fmi3DoStep (lastSuccessfulTime)");
}

static void op_do_step(Run *run, Input *in, Slot *slot) {
    const uint8_t mode = u8(in);
    double t, h;
    if (!step_of(in, mode, current_time(slot), &run->budget, &run->huge_step_used, &t, &h)) return;
    if (trace) fprintf(stderr, "fmi3DoStep(t = %.17g, h = %.17g)\n", t, h);
    do_step(slot, t, h, mode);
}

/* a few valid steps (CS) or Euler steps through the ME functions with the inputs changing */
static void op_simulate(Run *run, Input *in, Slot *slot) {
    const int n = 1 + u8(in) % 8;
    fmi3ValueReference inputs[N_VR];
    size_t n_inputs = 0;
    for (uint32_t k = 0; k < N_VR; k++)
        if (VARIABLES[k] == 'u') inputs[n_inputs++] = k;
    for (int k = 0; k < n; k++) {
        double values[N_VR];
        for (size_t i = 0; i < n_inputs; i++) values[i] = real(in);
        CALL(slot, fmi3SetFloat64, slot->c, inputs, n_inputs, values, n_inputs);
        if (co_simulation(slot)) {
            const double h = simulation_step(in, &run->budget);
            if (h == 0.0) return;
            do_step(slot, current_time(slot), h, 0);
        } else {
            double x[STATES + 1], dx[STATES + 1];   /* + 1: a model without states */
            CALL(slot, fmi3GetContinuousStates, slot->c, x, STATES);
            CALL(slot, fmi3GetContinuousStateDerivatives, slot->c, dx, STATES);
            if (last_status == fmi3OK) {
                finite_or_abort(dx, STATES, "fmi3GetContinuousStateDerivatives");
                for (int i = 0; i < STATES; i++) x[i] += 0.01 * dx[i];
                CALL(slot, fmi3SetTime, slot->c, current_time(slot) + 0.01);
                CALL(slot, fmi3SetContinuousStates, slot->c, x, STATES);
            }
        }
    }
}

/* event mode and discrete states (ME and CS with event mode) */
static void op_events(Input *in, Slot *slot) {
    const uint8_t which = u8(in);
    fmi3Boolean flags[5] = {0};
    double next = 0.0;
    const int null = (which >> 4) & 7;  /* which output pointer is NULL, 0: none */
    switch (which % 4) {
    case 0: CALL(slot, fmi3EnterEventMode, slot->c); break;
    case 1:
        CALL(slot, fmi3UpdateDiscreteStates, slot->c, null == 1 ? NULL : &flags[0], null == 2 ? NULL : &flags[1],
             null == 3 ? NULL : &flags[2], null == 4 ? NULL : &flags[3], null == 5 ? NULL : &flags[4],
             null == 6 ? NULL : &next);
        break;
    case 2: CALL(slot, fmi3EnterContinuousTimeMode, slot->c); break;
    default: CALL(slot, fmi3EnterStepMode, slot->c); break;
    }
}

static void op_model_exchange(Input *in, Slot *slot) {
    const uint8_t which = u8(in);
    const size_t n = which & 0x80 ? length(in) : STATES;
    const bool null = (which & 0x40) != 0;
    double *x = malloc((n + 1) * sizeof *x);
    for (size_t k = 0; k < n; k++) x[k] = real(in);
    fmi3Boolean enter = fmi3False, terminate = fmi3False;
    size_t count = 0;
    switch (which % 10) {
    case 0: CALL(slot, fmi3GetNumberOfContinuousStates, slot->c, null ? NULL : &count); break;
    case 1: CALL(slot, fmi3GetNumberOfEventIndicators, slot->c, null ? NULL : &count); break;
    case 2:
        CALL(slot, fmi3CompletedIntegratorStep, slot->c, fmi3True, null ? NULL : &enter, null ? NULL : &terminate);
        break;
    case 3: CALL(slot, fmi3SetTime, slot->c, real(in)); break;
    case 4: CALL(slot, fmi3SetContinuousStates, slot->c, null ? NULL : x, n); break;
    case 5: CALL_FINITE(x, n, slot, fmi3GetContinuousStateDerivatives, slot->c, null ? NULL : x, n); break;
    case 6: CALL(slot, fmi3GetEventIndicators, slot->c, null ? NULL : x, n); break;
    case 7: CALL_FINITE(x, n, slot, fmi3GetContinuousStates, slot->c, null ? NULL : x, n); break;
    case 8: CALL_FINITE(x, n, slot, fmi3GetNominalsOfContinuousStates, slot->c, null ? NULL : x, n); break;
    default: {
        const fmi3ValueReference refs[2] = {vr(in), vr(in)};
        const fmi3Int32 orders[2] = {1, 2};
        double values[2];
        CALL(slot, fmi3GetOutputDerivatives, slot->c, refs, which & 0x80 ? 0 : 2, orders, values,
             which & 0x80 ? 0 : 2);
        break;
    }
    }
    if (last_status == fmi3OK && (which % 10) == 0 && count != STATES) {
        fprintf(stderr, "fmi3GetNumberOfContinuousStates: %zu, the model description says %d\n", count,
                (int)STATES);
        abort();
    }
    free(x);
}

/* what the model does not provide: each refused with a message */
static void op_unsupported(Input *in, Slot *slot) {
    const uint8_t which = u8(in);
    size_t n = 0, indices[2];
    fmi3ValueReference independents[2];
    fmi3DependencyKind kinds[2];
    switch (which % 6) {
    case 0: CALL(slot, fmi3EnterConfigurationMode, slot->c); break;
    case 1: CALL(slot, fmi3ExitConfigurationMode, slot->c); break;
    case 2: CALL(slot, fmi3EvaluateDiscreteStates, slot->c); break;
    case 3: CALL(slot, fmi3GetNumberOfVariableDependencies, slot->c, vr(in), &n); break;
    case 4: CALL(slot, fmi3GetVariableDependencies, slot->c, vr(in), indices, independents, indices, kinds, 2); break;
    default: CALL(slot, fmi3ActivateModelPartition, slot->c, vr(in), real(in)); break;
    }
    if (strcmp(fmi3GetVersion(), fmi3Version) != 0) abort();
}

static void op_enter_initialization(Input *in, Slot *slot) {
    const Experiment e = experiment(in);
    CALL(slot, fmi3EnterInitializationMode, slot->c, e.flags & 1, e.tolerance, e.start, (e.flags & 2) != 0, e.stop);
}

static void forget_state(Run *run, int index) {
    run->states[index] = NULL;
    run->made_by[index] = -1;
}

/* FMU states: get, set, free, serialize, and deserialize mutated bytes */
static void op_fmu_state(Run *run, Input *in, Slot *slot) {
    const uint8_t which = u8(in);
    const int index = u8(in) % FMU_STATES;
    fmi3FMUState *state = &run->states[index];
    const bool null = (which & 0x80) != 0;
    switch (which % 6) {
    case 0:
        CALL(slot, fmi3GetFMUState, slot->c, null ? NULL : state);
        if (last_status == fmi3OK) run->made_by[index] = (int)slot->kind;
        break;
    case 1: CALL(slot, fmi3SetFMUState, slot->c, null ? NULL : *state); break;
    case 2:
        CALL(slot, fmi3FreeFMUState, slot->c, null ? NULL : state);
        if (last_status == fmi3OK && !null) forget_state(run, index);
        break;
    case 3: {
        size_t size = 0;
        CALL(slot, fmi3SerializedFMUStateSize, slot->c, *state, null ? NULL : &size);
        if (last_status != fmi3OK) break;
        const size_t room = serialize_room(in, which, size);
        unsigned char *bytes = malloc(room + 1);
        CALL(slot, fmi3SerializeFMUState, slot->c, *state, which & 0x20 ? NULL : (fmi3Byte *)bytes, room);
        if (last_status != fmi3OK) {
            free(bytes);
            break;
        }
        keep_serialized(run, bytes, size);
        /* what the FMU serialized, an instance that takes such states deserializes (given memory) */
        fmi3FMUState copy = NULL;
        const int errors = log_errors;
        const long countdown = memory_given();
        if (takes_states_of(slot->kind, run->made_by[index])) {
            if (fmi3DeserializeFMUState(slot->c, bytes, size, &copy) != fmi3OK) not_deserialized(errors);
            fmi3FreeFMUState(slot->c, &copy);
        }
        alloc_countdown = countdown;
        break;
    }
    case 4: {
        size_t n;
        bool null_state;
        unsigned char *bytes = mutated_state(in, which, run->bytes, run->n_bytes,
                                             state_header_length(FUZZ_IDENTIFIER, FUZZ_TOKEN), n_float64(), &n,
                                             &null_state);
        CALL(slot, fmi3DeserializeFMUState, slot->c, null ? NULL : bytes, n, null_state ? NULL : state);
        if (last_status == fmi3OK) run->made_by[index] = (int)slot->kind;
        free(bytes);
        break;
    }
    default: {
        /* deserialize straight into a fresh state, then set it */
        fmi3FMUState fresh = NULL;
        if (!run->bytes) break;
        CALL(slot, fmi3DeserializeFMUState, slot->c, run->bytes, run->n_bytes, &fresh);
        if (last_status == fmi3OK) CALL(slot, fmi3SetFMUState, slot->c, fresh);
        if (fresh) fmi3FreeFMUState(slot->c, &fresh);
        break;
    }
    }
}

/* op 21 arms the allocator (run_ops) */
static void op(Run *run, Input *in, Slot *slot, unsigned which) {
    switch (which) {
    case 0: op_instantiate(in, slot); break;
    case 1:
        fmi3FreeInstance(slot->c);
        slot->c = NULL;
        break;
    case 2: op_enter_initialization(in, slot); break;
    case 3: CALL(slot, fmi3ExitInitializationMode, slot->c); break;
    case 4: CALL(slot, fmi3Terminate, slot->c); break;
    case 5: CALL(slot, fmi3Reset, slot->c); break;
    case 6: op_debug_logging(in, slot); break;
    case 7: op_get_float64(in, slot); break;
    case 8:
    case 9: op_set_float64(in, slot); break;
    case 10: op_integers(in, slot); break;
    case 11: op_other_types(in, slot); break;
    case 12:
    case 13: op_fmu_state(run, in, slot); break;
    case 14: op_derivative(in, slot, false); break;
    case 15: op_derivative(in, slot, true); break;
    case 16: op_model_exchange(in, slot); break;
    case 17: op_do_step(run, in, slot); break;
    case 18: op_events(in, slot); break;
    case 19: op_unsupported(in, slot); break;
    default: op_simulate(run, in, slot); break;
    }
}

/* FMU states are freed through an instance, as FMI 3.0 has it: a live one, or one made
 * for the purpose when the input freed them all */
static void free_states(Run *run) {
    fmi3Instance helper = NULL;
    for (int k = 0; k < FMU_STATES; k++) {
        if (!run->states[k]) continue;
        fmi3Instance c = NULL;
        for (int s = 0; s < SLOTS && !c; s++) c = run->slots[s].c;
        if (!c) {
            if (!helper) helper = fmi3InstantiateCoSimulation("cleanup", FUZZ_TOKEN, NULL, fmi3False, fmi3False,
                                                              fmi3False, fmi3False, NULL, 0, NULL, NULL, NULL);
            c = helper;
        }
        if (!c || fmi3FreeFMUState(c, &run->states[k]) != fmi3OK) abort();
    }
    fmi3FreeInstance(helper);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
    Input in = {data, size};
    Run run;
    start_run(&run);
    /* first byte: the interface (bits 0-1: ME, CS, CS with event mode), bit 2 initialize,
     * bit 3 then continuous-time mode (ME) or step mode (CS with event mode) */
    const uint8_t first = u8(&in);
    Slot *slot = &run.slots[0];
    slot->c = instantiate(slot, (Kind)((first & 3) % 3), "fuzz", FUZZ_TOKEN, true, fmi3False, 0);
    if (!slot->c) abort();
    if (first & 4) {
        CALL(slot, fmi3EnterInitializationMode, slot->c, fmi3False, 0.0, 0.0, fmi3False, 0.0);
        CALL(slot, fmi3ExitInitializationMode, slot->c);
        if (first & 8) {
            if (slot->kind == MODEL_EXCHANGE) CALL(slot, fmi3EnterContinuousTimeMode, slot->c);
            else if (slot->kind == CO_SIMULATION_EVENTS) CALL(slot, fmi3EnterStepMode, slot->c);
        }
    }
    run_ops(&run, &in, 22, op);
    /* everything goes back: LeakSanitizer then checks the FMU freed what it took */
    free_states(&run);
    for (int k = 0; k < SLOTS; k++) fmi3FreeInstance(run.slots[k].c);
    free(run.bytes);
    return 0;
}
