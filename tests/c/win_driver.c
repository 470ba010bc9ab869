/* A small FMI importer for the platform tests: loads an FMU's shared library (LoadLibrary on
 * Windows, dlopen elsewhere), runs it and prints every result with 17 significant digits.
 * tests/test_windows.py runs it cross-compiled under wine against the .dll and natively against
 * the .so, and compares the two outputs.
 *
 *   win_driver fmi2|fmi3 LIBRARY TOKEN KEY=LIST...
 *
 * It knows no model: what it sets and reads comes as value references on the command line, read
 * by the test from the model description. A LIST is comma-separated; an entry vr:x sets a value,
 * vr:a:b an input a + b t.
 *
 *   states=VR,...       the continuous states, in the FMU's order (none: a model without states)
 *   derivatives=VR,...  their derivatives
 *   set=VR:X,...        Reals set in initialization mode (where a plant starts from, its inputs)
 *   outputs=VR,...      Reals read and printed (a plant's: at the end of Model Exchange)
 *   integers=VR,...     Integers read and printed (a model without states)
 *   knowns=VR,...       the knowns of the directional (and FMI 3.0 adjoint) derivatives of the
 *                       derivatives
 *   inputs=VR:A:B,...   a model without states: inputs set to A + B t before each step
 *   save=PATH, load=PATH
 *
 * A model with continuous states runs Model Exchange (fixed-step RK4, 1 ms, over 2 s) and
 * Co-Simulation (10 s in steps of 10 ms). The Co-Simulation FMU state serialized at 5 s is
 * printed in hex (state_hex) and, with save, written to that file; with load, the serialized
 * state in that file (saved by another binary, e.g. the other platform's) is deserialized and
 * restored, and the run continued from it to 10 s (restored_final). A model without states runs
 * Co-Simulation over 5 s in steps of 50 ms along the inputs' trajectory. Exit code 0 when every
 * call succeeded. */
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef _WIN32
#include <windows.h>
#else
#include <dlfcn.h>
#endif

#include "fmi2FunctionTypes.h"
#include "fmi3FunctionTypes.h"

static void *library;

/* one KEY=LIST argument: value references, each with up to two numbers */
typedef struct {
    size_t n;
    unsigned *vr;
    double *a, *b;
} List;

/* what the command line says of the model */
typedef struct {
    List states, derivatives, set, outputs, integers, knowns, inputs;
    const char *save, *load;
} Run;

static void *allocate(size_t count, size_t size) {
    void *p = calloc(count ? count : 1, size);
    if (!p) { fprintf(stderr, "out of memory\n"); exit(2); }
    return p;
}

static List parse_list(const char *text) {
    List list = {0, NULL, NULL, NULL};
    if (!*text) return list;
    list.n = 1;
    for (const char *c = text; *c; c++) list.n += *c == ',';
    list.vr = allocate(list.n, sizeof *list.vr);
    list.a = allocate(list.n, sizeof *list.a);
    list.b = allocate(list.n, sizeof *list.b);
    char *end = (char *)text;
    for (size_t i = 0; i < list.n; i++) {
        list.vr[i] = (unsigned)strtoul(end, &end, 10);
        if (*end == ':') list.a[i] = strtod(end + 1, &end);
        if (*end == ':') list.b[i] = strtod(end + 1, &end);
        if (*end != (i + 1 < list.n ? ',' : '\0')) {
            fprintf(stderr, "cannot read the list %s\n", text);
            exit(2);
        }
        end++;
    }
    return list;
}

static Run parse_run(int argc, char **argv) {
    Run run = {0};
    struct { const char *key; List *list; } lists[] = {
        {"states=", &run.states}, {"derivatives=", &run.derivatives}, {"set=", &run.set},
        {"outputs=", &run.outputs}, {"integers=", &run.integers}, {"knowns=", &run.knowns}, {"inputs=", &run.inputs}};
    for (int i = 0; i < argc; i++) {
        size_t k = 0;
        while (k < sizeof lists / sizeof lists[0] && strncmp(argv[i], lists[k].key, strlen(lists[k].key)) != 0) k++;
        if (k < sizeof lists / sizeof lists[0]) *lists[k].list = parse_list(argv[i] + strlen(lists[k].key));
        else if (strncmp(argv[i], "save=", 5) == 0) run.save = argv[i] + 5;
        else if (strncmp(argv[i], "load=", 5) == 0) run.load = argv[i] + 5;
        else { fprintf(stderr, "unknown argument %s\n", argv[i]); exit(2); }
    }
    if (run.derivatives.n != run.states.n) {
        fprintf(stderr, "%zu states but %zu derivatives\n", run.states.n, run.derivatives.n);
        exit(2);
    }
    return run;
}

typedef void (*Function)(void);

/* an exported function; C allows casting it to its real function pointer type */
static Function symbol(const char *name) {
    Function f = NULL;
#ifdef _WIN32
    FARPROC p = GetProcAddress((HMODULE)library, name);
#else
    void *p = dlsym(library, name);
#endif
    if (p) memcpy(&f, &p, sizeof f);
    if (!f) {
        fprintf(stderr, "symbol %s not found\n", name);
        exit(2);
    }
    return f;
}

#define LOAD(type, name) type *name = (type *)symbol(#name)

static int failures;

static void check(int status, const char *what) {
    if (status != 0) {
        fprintf(stderr, "%s returned status %d\n", what, status);
        failures++;
    }
}

static void print_values(const char *label, double t, const double *v, size_t n) {
    printf("%s %.17g", label, t);
    for (size_t i = 0; i < n; i++) printf(" %.17g", v[i]);
    printf("\n");
}

static void print_bytes(const char *label, const unsigned char *bytes, size_t n) {
    printf("%s ", label);
    for (size_t i = 0; i < n; i++) printf("%02x", bytes[i]);
    printf("\n");
}

static void save_state(const char *save_path, const unsigned char *bytes, size_t n) {
    if (!save_path) return;
    FILE *f = fopen(save_path, "wb");
    if (!f || fwrite(bytes, 1, n, f) != n || fclose(f) != 0) {
        fprintf(stderr, "cannot write %s\n", save_path);
        exit(2);
    }
}

/* the serialized state in load_path (NULL without it) */
static unsigned char *load_state(const char *load_path, size_t *n) {
    if (!load_path) return NULL;
    FILE *f = fopen(load_path, "rb");
    if (!f) { fprintf(stderr, "cannot read %s\n", load_path); exit(2); }
    unsigned char *bytes = NULL;
    size_t used = 0, got;
    unsigned char chunk[4096];
    while ((got = fread(chunk, 1, sizeof chunk, f)) > 0) {
        unsigned char *grown = realloc(bytes, used + got);
        if (!grown) { fprintf(stderr, "out of memory\n"); exit(2); }
        bytes = grown;
        memcpy(bytes + used, chunk, got);
        used += got;
    }
    fclose(f);
    *n = used;
    return bytes;
}

/* ---- what both FMI versions share: the RK4 step, the printing of derivatives ---- */

/* classical RK4: the caller evaluates the derivatives k[s] at the stage y of each s in turn,
 * then combines them into the step */
static const double RK4_C[4] = {0.0, 0.5, 0.5, 1.0};

static void rk4_stage(int s, double h, size_t n, const double *x, double *const k[4], double *y) {
    for (size_t i = 0; i < n; i++) y[i] = x[i] + (s ? RK4_C[s] * h * k[s - 1][i] : 0.0);
}

static void rk4_combine(double h, size_t n, double *x, double *const k[4]) {
    for (size_t i = 0; i < n; i++) x[i] += h / 6.0 * (k[0][i] + 2.0 * k[1][i] + 2.0 * k[2][i] + k[3][i]);
}

/* Model Exchange: 2000 steps of 1 ms; Co-Simulation: 1000 of 10 ms, the state saved after 500 */
enum { ME_STEPS = 2000, ME_PRINT_EVERY = 250, CS_STEPS = 1000, CS_SAVE_AFTER = 500, CS_PRINT_EVERY = 100 };
static const double ME_STEP = 1e-3, CS_STEP = 0.01;
/* a model without states: 100 steps of 50 ms */
enum { INPUT_STEPS = 100 };
static const double INPUT_STEP = 0.05;

/* ---- FMI 2.0 ---- */

static void fmi2_logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                        fmi2String message, ...) {
    (void)env;
    va_list args;
    va_start(args, message);
    fprintf(stderr, "[%s %d %s] ", name, (int)status, category);
    vfprintf(stderr, message, args);
    fprintf(stderr, "\n");
    va_end(args);
}

static void fmi2_initialize(fmi2Component c, const Run *run) {
    LOAD(fmi2SetupExperimentTYPE, fmi2SetupExperiment);
    LOAD(fmi2EnterInitializationModeTYPE, fmi2EnterInitializationMode);
    LOAD(fmi2ExitInitializationModeTYPE, fmi2ExitInitializationMode);
    LOAD(fmi2SetRealTYPE, fmi2SetReal);
    check(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0), "fmi2SetupExperiment");
    check(fmi2EnterInitializationMode(c), "fmi2EnterInitializationMode");
    for (size_t i = 0; i < run->set.n; i++) check(fmi2SetReal(c, &run->set.vr[i], 1, &run->set.a[i]), "fmi2SetReal");
    check(fmi2ExitInitializationMode(c), "fmi2ExitInitializationMode");
}

static void fmi2_plant(const char *guid, const Run *run) {
    LOAD(fmi2InstantiateTYPE, fmi2Instantiate);
    LOAD(fmi2FreeInstanceTYPE, fmi2FreeInstance);
    LOAD(fmi2NewDiscreteStatesTYPE, fmi2NewDiscreteStates);
    LOAD(fmi2EnterContinuousTimeModeTYPE, fmi2EnterContinuousTimeMode);
    LOAD(fmi2SetTimeTYPE, fmi2SetTime);
    LOAD(fmi2SetContinuousStatesTYPE, fmi2SetContinuousStates);
    LOAD(fmi2GetContinuousStatesTYPE, fmi2GetContinuousStates);
    LOAD(fmi2GetDerivativesTYPE, fmi2GetDerivatives);
    LOAD(fmi2GetRealTYPE, fmi2GetReal);
    LOAD(fmi2GetDirectionalDerivativeTYPE, fmi2GetDirectionalDerivative);
    LOAD(fmi2DoStepTYPE, fmi2DoStep);
    LOAD(fmi2GetFMUstateTYPE, fmi2GetFMUstate);
    LOAD(fmi2SetFMUstateTYPE, fmi2SetFMUstate);
    LOAD(fmi2FreeFMUstateTYPE, fmi2FreeFMUstate);
    LOAD(fmi2SerializedFMUstateSizeTYPE, fmi2SerializedFMUstateSize);
    LOAD(fmi2SerializeFMUstateTYPE, fmi2SerializeFMUstate);
    LOAD(fmi2DeSerializeFMUstateTYPE, fmi2DeSerializeFMUstate);
    LOAD(fmi2TerminateTYPE, fmi2Terminate);
    const fmi2CallbackFunctions callbacks = {fmi2_logger, calloc, free, NULL, NULL};
    const size_t n_x = run->states.n, n_out = run->outputs.n;
    double *x = allocate(n_x, sizeof *x), *y = allocate(n_x, sizeof *y), *first = allocate(n_x, sizeof *first);
    double *k[4], *out = allocate(n_out > n_x ? n_out : n_x, sizeof *out);
    for (int s = 0; s < 4; s++) k[s] = allocate(n_x, sizeof *k[s]);

    /* Model Exchange: the directional derivatives at the start, then RK4 */
    fmi2Component me = fmi2Instantiate("me", fmi2ModelExchange, guid, "", &callbacks, fmi2False, fmi2False);
    if (!me) { fprintf(stderr, "fmi2Instantiate (ME) failed\n"); exit(3); }
    fmi2_initialize(me, run);
    fmi2EventInfo info;
    check(fmi2NewDiscreteStates(me, &info), "fmi2NewDiscreteStates");
    check(fmi2EnterContinuousTimeMode(me), "fmi2EnterContinuousTimeMode");
    double t = 0.0;
    check(fmi2GetContinuousStates(me, x, n_x), "fmi2GetContinuousStates");
    for (size_t j = 0; j < run->knowns.n; j++) {   /* column j of the Jacobian of the derivatives */
        const double seed = 1.0;
        check(fmi2GetDirectionalDerivative(me, run->derivatives.vr, n_x, &run->knowns.vr[j], 1, &seed, out),
              "fmi2GetDirectionalDerivative");
        print_values("jacobian", (double)j, out, n_x);
    }
    for (int n = 0; n < ME_STEPS; n++) {
        for (int s = 0; s < 4; s++) {
            rk4_stage(s, ME_STEP, n_x, x, k, y);
            check(fmi2SetTime(me, t + RK4_C[s] * ME_STEP), "fmi2SetTime");
            check(fmi2SetContinuousStates(me, y, n_x), "fmi2SetContinuousStates");
            check(fmi2GetDerivatives(me, k[s], n_x), "fmi2GetDerivatives");
        }
        rk4_combine(ME_STEP, n_x, x, k);
        t = (n + 1) * ME_STEP;
        if ((n + 1) % ME_PRINT_EVERY == 0) print_values("me", t, x, n_x);
    }
    check(fmi2SetContinuousStates(me, x, n_x), "fmi2SetContinuousStates");
    check(fmi2GetReal(me, run->outputs.vr, n_out, out), "fmi2GetReal");
    print_values("me_outputs", t, out, n_out);
    check(fmi2Terminate(me), "fmi2Terminate");
    fmi2FreeInstance(me);

    /* Co-Simulation (CVODE inside where the binary has it); the state saved at 5 s and restored */
    fmi2Component cs = fmi2Instantiate("cs", fmi2CoSimulation, guid, "", &callbacks, fmi2False, fmi2False);
    if (!cs) { fprintf(stderr, "fmi2Instantiate (CS) failed\n"); exit(3); }
    fmi2_initialize(cs, run);
    unsigned char *bytes = NULL;
    size_t size = 0;
    for (int pass = 0; pass < 2; pass++) {
        for (int n = pass ? CS_SAVE_AFTER : 0; n < CS_STEPS; n++) {
            check(fmi2DoStep(cs, n * CS_STEP, CS_STEP, fmi2True), "fmi2DoStep");
            if (n == CS_SAVE_AFTER - 1 && !pass) {
                fmi2FMUstate state = NULL;
                check(fmi2GetFMUstate(cs, &state), "fmi2GetFMUstate");
                check(fmi2SerializedFMUstateSize(cs, state, &size), "fmi2SerializedFMUstateSize");
                bytes = allocate(size, 1);
                check(fmi2SerializeFMUstate(cs, state, (fmi2Byte *)bytes, size), "fmi2SerializeFMUstate");
                check(fmi2FreeFMUstate(cs, &state), "fmi2FreeFMUstate");
            }
            if ((n + 1) % CS_PRINT_EVERY == 0 && !pass) {
                check(fmi2GetReal(cs, run->states.vr, n_x, x), "fmi2GetReal");
                print_values("cs", (n + 1) * CS_STEP, x, n_x);
            }
        }
        if (!pass) {
            check(fmi2GetReal(cs, run->states.vr, n_x, first), "fmi2GetReal");
            fmi2FMUstate state = NULL;
            check(fmi2DeSerializeFMUstate(cs, (const fmi2Byte *)bytes, size, &state), "fmi2DeSerializeFMUstate");
            check(fmi2SetFMUstate(cs, state), "fmi2SetFMUstate");
            check(fmi2FreeFMUstate(cs, &state), "fmi2FreeFMUstate");
        }
    }
    check(fmi2GetReal(cs, run->states.vr, n_x, x), "fmi2GetReal");
    printf("state_round_trip %s\n", memcmp(x, first, n_x * sizeof *x) == 0 ? "identical" : "differs");
    printf("state_bytes %zu\n", size);
    print_bytes("state_hex", bytes, size);
    save_state(run->save, bytes, size);
    free(bytes);
    size_t foreign_size = 0;
    unsigned char *foreign = load_state(run->load, &foreign_size);
    if (foreign) {   /* a state another binary saved at 5 s: restore it here and go on to 10 s */
        fmi2FMUstate state = NULL;
        check(fmi2DeSerializeFMUstate(cs, (const fmi2Byte *)foreign, foreign_size, &state), "fmi2DeSerializeFMUstate");
        check(fmi2SetFMUstate(cs, state), "fmi2SetFMUstate");
        check(fmi2FreeFMUstate(cs, &state), "fmi2FreeFMUstate");
        for (int n = CS_SAVE_AFTER; n < CS_STEPS; n++) check(fmi2DoStep(cs, n * CS_STEP, CS_STEP, fmi2True), "fmi2DoStep");
        check(fmi2GetReal(cs, run->states.vr, n_x, x), "fmi2GetReal");
        print_values("restored_final", CS_STEPS * CS_STEP, x, n_x);
        free(foreign);
    }
    check(fmi2Terminate(cs), "fmi2Terminate");
    fmi2FreeInstance(cs);
    for (int s = 0; s < 4; s++) free(k[s]);
    free(x), free(y), free(first), free(out);
}

/* a model without states: Co-Simulation along the inputs' trajectory */
static void fmi2_along_inputs(const char *guid, const Run *run) {
    LOAD(fmi2InstantiateTYPE, fmi2Instantiate);
    LOAD(fmi2FreeInstanceTYPE, fmi2FreeInstance);
    LOAD(fmi2SetRealTYPE, fmi2SetReal);
    LOAD(fmi2GetRealTYPE, fmi2GetReal);
    LOAD(fmi2GetIntegerTYPE, fmi2GetInteger);
    LOAD(fmi2DoStepTYPE, fmi2DoStep);
    LOAD(fmi2TerminateTYPE, fmi2Terminate);
    const fmi2CallbackFunctions callbacks = {fmi2_logger, calloc, free, NULL, NULL};
    const size_t n_in = run->inputs.n, n_out = run->outputs.n, n_int = run->integers.n;
    double *u = allocate(n_in, sizeof *u), *out = allocate(n_out, sizeof *out), *ints = allocate(n_int, sizeof *ints);
    fmi2Integer *m = allocate(n_int, sizeof *m);
    fmi2Component c = fmi2Instantiate("along_inputs", fmi2CoSimulation, guid, "", &callbacks, fmi2False, fmi2False);
    if (!c) { fprintf(stderr, "fmi2Instantiate failed\n"); exit(3); }
    fmi2_initialize(c, run);
    for (int n = 0; n < INPUT_STEPS; n++) {
        const double t = n * INPUT_STEP;
        for (size_t i = 0; i < n_in; i++) u[i] = run->inputs.a[i] + run->inputs.b[i] * t;
        check(fmi2SetReal(c, run->inputs.vr, n_in, u), "fmi2SetReal");
        check(fmi2GetReal(c, run->outputs.vr, n_out, out), "fmi2GetReal");
        check(fmi2GetInteger(c, run->integers.vr, n_int, m), "fmi2GetInteger");
        for (size_t i = 0; i < n_int; i++) ints[i] = m[i];
        print_values("outputs", t, out, n_out);
        print_values("integers", t, ints, n_int);
        check(fmi2DoStep(c, t, INPUT_STEP, fmi2True), "fmi2DoStep");
    }
    check(fmi2Terminate(c), "fmi2Terminate");
    fmi2FreeInstance(c);
    free(u), free(out), free(ints), free(m);
}

/* ---- FMI 3.0 ---- */

static void fmi3_logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message) {
    (void)env;
    fprintf(stderr, "[%d %s] %s\n", (int)status, category, message);
}

static void fmi3_initialize(fmi3Instance c, const Run *run) {
    LOAD(fmi3EnterInitializationModeTYPE, fmi3EnterInitializationMode);
    LOAD(fmi3ExitInitializationModeTYPE, fmi3ExitInitializationMode);
    LOAD(fmi3SetFloat64TYPE, fmi3SetFloat64);
    check(fmi3EnterInitializationMode(c, fmi3False, 0.0, 0.0, fmi3False, 0.0), "fmi3EnterInitializationMode");
    for (size_t i = 0; i < run->set.n; i++)
        check(fmi3SetFloat64(c, &run->set.vr[i], 1, &run->set.a[i], 1), "fmi3SetFloat64");
    check(fmi3ExitInitializationMode(c), "fmi3ExitInitializationMode");
}

static void fmi3_plant(const char *token, const Run *run) {
    LOAD(fmi3InstantiateModelExchangeTYPE, fmi3InstantiateModelExchange);
    LOAD(fmi3InstantiateCoSimulationTYPE, fmi3InstantiateCoSimulation);
    LOAD(fmi3FreeInstanceTYPE, fmi3FreeInstance);
    LOAD(fmi3UpdateDiscreteStatesTYPE, fmi3UpdateDiscreteStates);
    LOAD(fmi3EnterContinuousTimeModeTYPE, fmi3EnterContinuousTimeMode);
    LOAD(fmi3SetTimeTYPE, fmi3SetTime);
    LOAD(fmi3SetContinuousStatesTYPE, fmi3SetContinuousStates);
    LOAD(fmi3GetContinuousStatesTYPE, fmi3GetContinuousStates);
    LOAD(fmi3GetContinuousStateDerivativesTYPE, fmi3GetContinuousStateDerivatives);
    LOAD(fmi3GetFloat64TYPE, fmi3GetFloat64);
    LOAD(fmi3GetDirectionalDerivativeTYPE, fmi3GetDirectionalDerivative);
    LOAD(fmi3GetAdjointDerivativeTYPE, fmi3GetAdjointDerivative);
    LOAD(fmi3DoStepTYPE, fmi3DoStep);
    LOAD(fmi3GetFMUStateTYPE, fmi3GetFMUState);
    LOAD(fmi3SetFMUStateTYPE, fmi3SetFMUState);
    LOAD(fmi3FreeFMUStateTYPE, fmi3FreeFMUState);
    LOAD(fmi3SerializedFMUStateSizeTYPE, fmi3SerializedFMUStateSize);
    LOAD(fmi3SerializeFMUStateTYPE, fmi3SerializeFMUState);
    LOAD(fmi3DeserializeFMUStateTYPE, fmi3DeserializeFMUState);
    LOAD(fmi3TerminateTYPE, fmi3Terminate);
    const size_t n_x = run->states.n, n_out = run->outputs.n, n_k = run->knowns.n;
    double *x = allocate(n_x, sizeof *x), *y = allocate(n_x, sizeof *y), *first = allocate(n_x, sizeof *first);
    const size_t n_work = n_out > n_x ? (n_out > n_k ? n_out : n_k) : (n_x > n_k ? n_x : n_k);
    double *k[4], *out = allocate(n_work, sizeof *out), *seeds = allocate(n_x, sizeof *seeds);
    for (int s = 0; s < 4; s++) k[s] = allocate(n_x, sizeof *k[s]);
    fmi3Boolean b[5];
    double next_event;

    /* Model Exchange: the directional and adjoint derivatives at the start, then RK4 */
    fmi3Instance me = fmi3InstantiateModelExchange("me", token, "", fmi3False, fmi3False, NULL, fmi3_logger);
    if (!me) { fprintf(stderr, "fmi3InstantiateModelExchange failed\n"); exit(3); }
    fmi3_initialize(me, run);
    check(fmi3UpdateDiscreteStates(me, &b[0], &b[1], &b[2], &b[3], &b[4], &next_event), "fmi3UpdateDiscreteStates");
    check(fmi3EnterContinuousTimeMode(me), "fmi3EnterContinuousTimeMode");
    double t = 0.0;
    check(fmi3GetContinuousStates(me, x, n_x), "fmi3GetContinuousStates");
    for (size_t j = 0; j < n_k; j++) {   /* column j of the Jacobian of the derivatives */
        const double seed = 1.0;
        check(fmi3GetDirectionalDerivative(me, run->derivatives.vr, n_x, &run->knowns.vr[j], 1, &seed, 1, out, n_x),
              "fmi3GetDirectionalDerivative");
        print_values("jacobian", (double)j, out, n_x);
    }
    for (size_t i = 0; i < n_x; i++) {   /* row i, from the adjoint of the i-th derivative */
        for (size_t j = 0; j < n_x; j++) seeds[j] = i == j;
        check(fmi3GetAdjointDerivative(me, run->derivatives.vr, n_x, run->knowns.vr, n_k, seeds, n_x, out, n_k),
              "fmi3GetAdjointDerivative");
        print_values("adjoint", (double)i, out, n_k);
    }
    for (int n = 0; n < ME_STEPS; n++) {
        for (int s = 0; s < 4; s++) {
            rk4_stage(s, ME_STEP, n_x, x, k, y);
            check(fmi3SetTime(me, t + RK4_C[s] * ME_STEP), "fmi3SetTime");
            check(fmi3SetContinuousStates(me, y, n_x), "fmi3SetContinuousStates");
            check(fmi3GetContinuousStateDerivatives(me, k[s], n_x), "fmi3GetContinuousStateDerivatives");
        }
        rk4_combine(ME_STEP, n_x, x, k);
        t = (n + 1) * ME_STEP;
        if ((n + 1) % ME_PRINT_EVERY == 0) print_values("me", t, x, n_x);
    }
    check(fmi3SetContinuousStates(me, x, n_x), "fmi3SetContinuousStates");
    check(fmi3GetFloat64(me, run->outputs.vr, n_out, out, n_out), "fmi3GetFloat64");
    print_values("me_outputs", t, out, n_out);
    check(fmi3Terminate(me), "fmi3Terminate");
    fmi3FreeInstance(me);

    /* Co-Simulation (CVODE inside where the binary has it); the state saved at 5 s and restored */
    fmi3Instance cs = fmi3InstantiateCoSimulation("cs", token, "", fmi3False, fmi3False, fmi3False, fmi3False, NULL, 0,
                                                  NULL, fmi3_logger, NULL);
    if (!cs) { fprintf(stderr, "fmi3InstantiateCoSimulation failed\n"); exit(3); }
    fmi3_initialize(cs, run);
    unsigned char *bytes = NULL;
    size_t size = 0;
    double last_time = 0.0;
    for (int pass = 0; pass < 2; pass++) {
        for (int n = pass ? CS_SAVE_AFTER : 0; n < CS_STEPS; n++) {
            check(fmi3DoStep(cs, n * CS_STEP, CS_STEP, fmi3True, &b[0], &b[1], &b[2], &last_time), "fmi3DoStep");
            if (b[0] || b[1] || b[2]) fprintf(stderr, "unexpected fmi3DoStep flags\n"), failures++;
            if (n == CS_SAVE_AFTER - 1 && !pass) {
                fmi3FMUState state = NULL;
                check(fmi3GetFMUState(cs, &state), "fmi3GetFMUState");
                check(fmi3SerializedFMUStateSize(cs, state, &size), "fmi3SerializedFMUStateSize");
                bytes = allocate(size, 1);
                check(fmi3SerializeFMUState(cs, state, bytes, size), "fmi3SerializeFMUState");
                check(fmi3FreeFMUState(cs, &state), "fmi3FreeFMUState");
            }
            if ((n + 1) % CS_PRINT_EVERY == 0 && !pass) {
                check(fmi3GetFloat64(cs, run->states.vr, n_x, x, n_x), "fmi3GetFloat64");
                print_values("cs", last_time, x, n_x);
            }
        }
        if (!pass) {
            check(fmi3GetFloat64(cs, run->states.vr, n_x, first, n_x), "fmi3GetFloat64");
            fmi3FMUState state = NULL;
            check(fmi3DeserializeFMUState(cs, bytes, size, &state), "fmi3DeserializeFMUState");
            check(fmi3SetFMUState(cs, state), "fmi3SetFMUState");
            check(fmi3FreeFMUState(cs, &state), "fmi3FreeFMUState");
        }
    }
    check(fmi3GetFloat64(cs, run->states.vr, n_x, x, n_x), "fmi3GetFloat64");
    printf("state_round_trip %s\n", memcmp(x, first, n_x * sizeof *x) == 0 ? "identical" : "differs");
    printf("state_bytes %zu\n", size);
    print_bytes("state_hex", bytes, size);
    save_state(run->save, bytes, size);
    free(bytes);
    size_t foreign_size = 0;
    unsigned char *foreign = load_state(run->load, &foreign_size);
    if (foreign) {   /* a state another binary saved at 5 s: restore it here and go on to 10 s */
        fmi3FMUState state = NULL;
        check(fmi3DeserializeFMUState(cs, foreign, foreign_size, &state), "fmi3DeserializeFMUState");
        check(fmi3SetFMUState(cs, state), "fmi3SetFMUState");
        check(fmi3FreeFMUState(cs, &state), "fmi3FreeFMUState");
        for (int n = CS_SAVE_AFTER; n < CS_STEPS; n++)
            check(fmi3DoStep(cs, n * CS_STEP, CS_STEP, fmi3True, &b[0], &b[1], &b[2], &last_time), "fmi3DoStep");
        check(fmi3GetFloat64(cs, run->states.vr, n_x, x, n_x), "fmi3GetFloat64");
        print_values("restored_final", CS_STEPS * CS_STEP, x, n_x);
        free(foreign);
    }
    check(fmi3Terminate(cs), "fmi3Terminate");
    fmi3FreeInstance(cs);
    for (int s = 0; s < 4; s++) free(k[s]);
    free(x), free(y), free(first), free(out), free(seeds);
}

/* a model without states: Co-Simulation along the inputs' trajectory */
static void fmi3_along_inputs(const char *token, const Run *run) {
    LOAD(fmi3InstantiateCoSimulationTYPE, fmi3InstantiateCoSimulation);
    LOAD(fmi3FreeInstanceTYPE, fmi3FreeInstance);
    LOAD(fmi3SetFloat64TYPE, fmi3SetFloat64);
    LOAD(fmi3GetFloat64TYPE, fmi3GetFloat64);
    LOAD(fmi3GetInt32TYPE, fmi3GetInt32);
    LOAD(fmi3DoStepTYPE, fmi3DoStep);
    LOAD(fmi3TerminateTYPE, fmi3Terminate);
    const size_t n_in = run->inputs.n, n_out = run->outputs.n, n_int = run->integers.n;
    double *u = allocate(n_in, sizeof *u), *out = allocate(n_out, sizeof *out), *ints = allocate(n_int, sizeof *ints);
    fmi3Int32 *m = allocate(n_int, sizeof *m);
    fmi3Instance c = fmi3InstantiateCoSimulation("along_inputs", token, "", fmi3False, fmi3False, fmi3False, fmi3False,
                                                 NULL, 0, NULL, fmi3_logger, NULL);
    if (!c) { fprintf(stderr, "fmi3InstantiateCoSimulation failed\n"); exit(3); }
    fmi3_initialize(c, run);
    fmi3Boolean b[3];
    double last_time;
    for (int n = 0; n < INPUT_STEPS; n++) {
        const double t = n * INPUT_STEP;
        for (size_t i = 0; i < n_in; i++) u[i] = run->inputs.a[i] + run->inputs.b[i] * t;
        check(fmi3SetFloat64(c, run->inputs.vr, n_in, u, n_in), "fmi3SetFloat64");
        check(fmi3GetFloat64(c, run->outputs.vr, n_out, out, n_out), "fmi3GetFloat64");
        check(fmi3GetInt32(c, run->integers.vr, n_int, m, n_int), "fmi3GetInt32");
        for (size_t i = 0; i < n_int; i++) ints[i] = m[i];
        print_values("outputs", t, out, n_out);
        print_values("integers", t, ints, n_int);
        check(fmi3DoStep(c, t, INPUT_STEP, fmi3True, &b[0], &b[1], &b[2], &last_time), "fmi3DoStep");
    }
    check(fmi3Terminate(c), "fmi3Terminate");
    fmi3FreeInstance(c);
    free(u), free(out), free(ints), free(m);
}

int main(int argc, char **argv) {
    if (argc < 4) {
        fprintf(stderr, "usage: %s fmi2|fmi3 LIBRARY TOKEN KEY=LIST...\n", argv[0]);
        return 2;
    }
    const int fmi3 = strcmp(argv[1], "fmi3") == 0;
    const Run run = parse_run(argc - 4, argv + 4);
#ifdef _WIN32
    library = (void *)LoadLibraryA(argv[2]);
#else
    library = dlopen(argv[2], RTLD_NOW | RTLD_LOCAL);
#endif
    if (!library) {
        fprintf(stderr, "cannot load %s\n", argv[2]);
        return 2;
    }
    if (run.states.n > 0)
        fmi3 ? fmi3_plant(argv[3], &run) : fmi2_plant(argv[3], &run);
    else
        fmi3 ? fmi3_along_inputs(argv[3], &run) : fmi2_along_inputs(argv[3], &run);
    printf("failures %d\n", failures);
    return failures ? 1 : 0;
}
