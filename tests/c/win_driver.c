/* A small FMI importer for the platform tests: loads an FMU's shared library (LoadLibrary on
 * Windows, dlopen elsewhere), runs Model Exchange (fixed-step RK4 over the FMU's derivatives) and
 * Co-Simulation (doStep), an FMU state round trip and directional derivatives, and prints every
 * result with 17 significant digits. tests/test_windows.py runs it cross-compiled under wine
 * against the .dll and natively against the .so, and compares the two outputs.
 *
 *   win_driver fmi2|fmi3 LIBRARY TOKEN cartpole VR_q1 VR_q2 VR_qd1 VR_qd2 VR_tau1 VR_E VR_der_qd1 [SAVE [LOAD]]
 *   win_driver fmi2|fmi3 LIBRARY TOKEN cartdoublepole VR_q1 VR_q2 VR_q3 VR_qd1 VR_qd2 VR_qd3 VR_tau1 VR_E VR_der_qd1
 *              [SAVE [LOAD]]
 *
 * The plants run from q2 = 0.5 (cartpole) or pi - 0.5 (cartdoublepole), at rest, with tau1 = 0.3.
 *   win_driver fmi2|fmi3 LIBRARY TOKEN controller VR_q1 VR_q2 VR_qd1 VR_qd2 VR_tau1 VR_mode
 *
 * Value references come from the model description, read by the test. The Co-Simulation FMU
 * state serialized at 5 s is printed in hex (state_hex) and, with SAVE (a path, or - for none),
 * written to that file; with LOAD, the serialized state in that file (saved by another binary,
 * e.g. the other platform's) is deserialized and restored, and the run continued from it to 10 s
 * (restored_final). Exit code 0 when every call succeeded. */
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

/* a plant: its continuous states (q, then qd) and the variables the runs read; the value
 * references are the states' in order, then tau1, E, der(qd1) */
enum { MAX_STATES = 6 };
typedef struct {
    int n;           /* number of continuous states */
    double start_q2; /* where the runs start from, at rest */
    unsigned q2, qd2, tau1, E, der_qd1, states[MAX_STATES];
} Plant;

static Plant plant_of(int n, double start_q2, const unsigned *vr) {
    Plant p = {.n = n, .start_q2 = start_q2, .q2 = vr[1], .qd2 = vr[n / 2 + 1], .tau1 = vr[n], .E = vr[n + 1],
               .der_qd1 = vr[n + 2]};
    for (int i = 0; i < n; i++) p.states[i] = vr[i];
    return p;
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
static const char *save_path, *load_path;   /* the optional SAVE and LOAD arguments */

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

static void save_state(const unsigned char *bytes, size_t n) {
    if (!save_path || strcmp(save_path, "-") == 0) return;
    FILE *f = fopen(save_path, "wb");
    if (!f || fwrite(bytes, 1, n, f) != n || fclose(f) != 0) {
        fprintf(stderr, "cannot write %s\n", save_path);
        exit(2);
    }
}

/* the serialized state in LOAD (NULL without it) */
static unsigned char *load_state(size_t *n) {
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

static void fmi2_plant(const char *guid, const Plant *plant) {
    LOAD(fmi2InstantiateTYPE, fmi2Instantiate);
    LOAD(fmi2FreeInstanceTYPE, fmi2FreeInstance);
    LOAD(fmi2SetupExperimentTYPE, fmi2SetupExperiment);
    LOAD(fmi2EnterInitializationModeTYPE, fmi2EnterInitializationMode);
    LOAD(fmi2ExitInitializationModeTYPE, fmi2ExitInitializationMode);
    LOAD(fmi2NewDiscreteStatesTYPE, fmi2NewDiscreteStates);
    LOAD(fmi2EnterContinuousTimeModeTYPE, fmi2EnterContinuousTimeMode);
    LOAD(fmi2SetTimeTYPE, fmi2SetTime);
    LOAD(fmi2SetContinuousStatesTYPE, fmi2SetContinuousStates);
    LOAD(fmi2GetContinuousStatesTYPE, fmi2GetContinuousStates);
    LOAD(fmi2GetDerivativesTYPE, fmi2GetDerivatives);
    LOAD(fmi2SetRealTYPE, fmi2SetReal);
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
    const fmi2ValueReference q2 = plant->q2, tau1 = plant->tau1, E = plant->E, der_qd1 = plant->der_qd1;
    const fmi2ValueReference *states = plant->states;
    const int n_x = plant->n;

    /* Model Exchange: RK4 with h = 1 ms over 2 s from q2 = 0.5, tau1 = 0.3 */
    fmi2Component me = fmi2Instantiate("me", fmi2ModelExchange, guid, "", &callbacks, fmi2False, fmi2False);
    if (!me) { fprintf(stderr, "fmi2Instantiate (ME) failed\n"); exit(3); }
    const double start_q2 = plant->start_q2, force = 0.3;
    check(fmi2SetupExperiment(me, fmi2False, 0.0, 0.0, fmi2False, 0.0), "fmi2SetupExperiment");
    check(fmi2EnterInitializationMode(me), "fmi2EnterInitializationMode");
    check(fmi2SetReal(me, &q2, 1, &start_q2), "fmi2SetReal");
    check(fmi2SetReal(me, &tau1, 1, &force), "fmi2SetReal");
    check(fmi2ExitInitializationMode(me), "fmi2ExitInitializationMode");
    fmi2EventInfo info;
    check(fmi2NewDiscreteStates(me, &info), "fmi2NewDiscreteStates");
    check(fmi2EnterContinuousTimeMode(me), "fmi2EnterContinuousTimeMode");
    double x[MAX_STATES], k[4][MAX_STATES], y[MAX_STATES], t = 0.0;
    const double h = 1e-3;
    check(fmi2GetContinuousStates(me, x, n_x), "fmi2GetContinuousStates");
    const fmi2ValueReference knowns[3] = {plant->q2, plant->qd2, plant->tau1};
    for (int j = 0; j < 3; j++) {
        const double seed = 1.0;
        double d = 0.0;
        check(fmi2GetDirectionalDerivative(me, &der_qd1, 1, &knowns[j], 1, &seed, &d), "fmi2GetDirectionalDerivative");
        printf("jacobian %d %.17g\n", j, d);
    }
    for (int n = 0; n < 2000; n++) {
        static const double c[4] = {0.0, 0.5, 0.5, 1.0};
        for (int s = 0; s < 4; s++) {
            for (int i = 0; i < n_x; i++) y[i] = x[i] + (s ? c[s] * h * k[s - 1][i] : 0.0);
            check(fmi2SetTime(me, t + c[s] * h), "fmi2SetTime");
            check(fmi2SetContinuousStates(me, y, n_x), "fmi2SetContinuousStates");
            check(fmi2GetDerivatives(me, k[s], n_x), "fmi2GetDerivatives");
        }
        for (int i = 0; i < n_x; i++) x[i] += h / 6.0 * (k[0][i] + 2.0 * k[1][i] + 2.0 * k[2][i] + k[3][i]);
        t = (n + 1) * h;
        if ((n + 1) % 250 == 0) print_values("me", t, x, (size_t)n_x);
    }
    check(fmi2SetContinuousStates(me, x, n_x), "fmi2SetContinuousStates");
    double energy;
    check(fmi2GetReal(me, &E, 1, &energy), "fmi2GetReal");
    print_values("me_energy", t, &energy, 1);
    check(fmi2Terminate(me), "fmi2Terminate");
    fmi2FreeInstance(me);

    /* Co-Simulation: 10 s in steps of 10 ms, CVODE inside; state saved at 5 s and restored */
    fmi2Component cs = fmi2Instantiate("cs", fmi2CoSimulation, guid, "", &callbacks, fmi2False, fmi2False);
    if (!cs) { fprintf(stderr, "fmi2Instantiate (CS) failed\n"); exit(3); }
    check(fmi2SetupExperiment(cs, fmi2False, 0.0, 0.0, fmi2False, 0.0), "fmi2SetupExperiment");
    check(fmi2EnterInitializationMode(cs), "fmi2EnterInitializationMode");
    check(fmi2SetReal(cs, &q2, 1, &start_q2), "fmi2SetReal");
    check(fmi2SetReal(cs, &tau1, 1, &force), "fmi2SetReal");
    check(fmi2ExitInitializationMode(cs), "fmi2ExitInitializationMode");
    unsigned char *bytes = NULL;
    size_t size = 0;
    double first[MAX_STATES];
    for (int pass = 0; pass < 2; pass++) {
        for (int n = pass ? 500 : 0; n < 1000; n++) {
            check(fmi2DoStep(cs, n * 0.01, 0.01, fmi2True), "fmi2DoStep");
            if (n == 499 && !pass) {
                fmi2FMUstate state = NULL;
                check(fmi2GetFMUstate(cs, &state), "fmi2GetFMUstate");
                check(fmi2SerializedFMUstateSize(cs, state, &size), "fmi2SerializedFMUstateSize");
                bytes = malloc(size);
                check(fmi2SerializeFMUstate(cs, state, (fmi2Byte *)bytes, size), "fmi2SerializeFMUstate");
                check(fmi2FreeFMUstate(cs, &state), "fmi2FreeFMUstate");
            }
            if ((n + 1) % 100 == 0 && !pass) {
                check(fmi2GetReal(cs, states, (size_t)n_x, x), "fmi2GetReal");
                print_values("cs", (n + 1) * 0.01, x, (size_t)n_x);
            }
        }
        if (!pass) {
            check(fmi2GetReal(cs, states, (size_t)n_x, first), "fmi2GetReal");
            fmi2FMUstate state = NULL;
            check(fmi2DeSerializeFMUstate(cs, (const fmi2Byte *)bytes, size, &state), "fmi2DeSerializeFMUstate");
            check(fmi2SetFMUstate(cs, state), "fmi2SetFMUstate");
            check(fmi2FreeFMUstate(cs, &state), "fmi2FreeFMUstate");
        }
    }
    check(fmi2GetReal(cs, states, (size_t)n_x, x), "fmi2GetReal");
    printf("state_round_trip %s\n", memcmp(x, first, (size_t)n_x * sizeof *x) == 0 ? "identical" : "differs");
    printf("state_bytes %zu\n", size);
    print_bytes("state_hex", bytes, size);
    save_state(bytes, size);
    free(bytes);
    size_t foreign_size = 0;
    unsigned char *foreign = load_state(&foreign_size);
    if (foreign) {   /* a state another binary saved at 5 s: restore it here and go on to 10 s */
        fmi2FMUstate state = NULL;
        check(fmi2DeSerializeFMUstate(cs, (const fmi2Byte *)foreign, foreign_size, &state), "fmi2DeSerializeFMUstate");
        check(fmi2SetFMUstate(cs, state), "fmi2SetFMUstate");
        check(fmi2FreeFMUstate(cs, &state), "fmi2FreeFMUstate");
        for (int n = 500; n < 1000; n++) check(fmi2DoStep(cs, n * 0.01, 0.01, fmi2True), "fmi2DoStep");
        check(fmi2GetReal(cs, states, (size_t)n_x, x), "fmi2GetReal");
        print_values("restored_final", 10.0, x, (size_t)n_x);
        free(foreign);
    }
    check(fmi2Terminate(cs), "fmi2Terminate");
    fmi2FreeInstance(cs);
}

static void fmi2_controller(const char *guid, const unsigned *vr) {
    LOAD(fmi2InstantiateTYPE, fmi2Instantiate);
    LOAD(fmi2FreeInstanceTYPE, fmi2FreeInstance);
    LOAD(fmi2SetupExperimentTYPE, fmi2SetupExperiment);
    LOAD(fmi2EnterInitializationModeTYPE, fmi2EnterInitializationMode);
    LOAD(fmi2ExitInitializationModeTYPE, fmi2ExitInitializationMode);
    LOAD(fmi2SetRealTYPE, fmi2SetReal);
    LOAD(fmi2GetRealTYPE, fmi2GetReal);
    LOAD(fmi2GetIntegerTYPE, fmi2GetInteger);
    LOAD(fmi2DoStepTYPE, fmi2DoStep);
    LOAD(fmi2TerminateTYPE, fmi2Terminate);
    const fmi2CallbackFunctions callbacks = {fmi2_logger, calloc, free, NULL, NULL};
    const fmi2ValueReference inputs[4] = {vr[0], vr[1], vr[2], vr[3]}, tau1 = vr[4], mode = vr[5];
    fmi2Component c = fmi2Instantiate("controller", fmi2CoSimulation, guid, "", &callbacks, fmi2False, fmi2False);
    if (!c) { fprintf(stderr, "fmi2Instantiate failed\n"); exit(3); }
    check(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0), "fmi2SetupExperiment");
    check(fmi2EnterInitializationMode(c), "fmi2EnterInitializationMode");
    check(fmi2ExitInitializationMode(c), "fmi2ExitInitializationMode");
    for (int n = 0; n < 100; n++) {
        const double t = n * 0.05;
        /* a measured trajectory that crosses both modes */
        double x[4] = {0.2 * (t - 2.5), 3.2 - 0.7 * t, 0.2, -0.7};
        fmi2Integer m = 0;
        double u = 0.0;
        check(fmi2SetReal(c, inputs, 4, x), "fmi2SetReal");
        check(fmi2GetReal(c, &tau1, 1, &u), "fmi2GetReal");
        check(fmi2GetInteger(c, &mode, 1, &m), "fmi2GetInteger");
        printf("controller %.17g %.17g %d\n", t, u, (int)m);
        check(fmi2DoStep(c, t, 0.05, fmi2True), "fmi2DoStep");
    }
    check(fmi2Terminate(c), "fmi2Terminate");
    fmi2FreeInstance(c);
}

/* ---- FMI 3.0 ---- */

static void fmi3_logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message) {
    (void)env;
    fprintf(stderr, "[%d %s] %s\n", (int)status, category, message);
}

static void fmi3_plant(const char *token, const Plant *plant) {
    LOAD(fmi3InstantiateModelExchangeTYPE, fmi3InstantiateModelExchange);
    LOAD(fmi3InstantiateCoSimulationTYPE, fmi3InstantiateCoSimulation);
    LOAD(fmi3FreeInstanceTYPE, fmi3FreeInstance);
    LOAD(fmi3EnterInitializationModeTYPE, fmi3EnterInitializationMode);
    LOAD(fmi3ExitInitializationModeTYPE, fmi3ExitInitializationMode);
    LOAD(fmi3UpdateDiscreteStatesTYPE, fmi3UpdateDiscreteStates);
    LOAD(fmi3EnterContinuousTimeModeTYPE, fmi3EnterContinuousTimeMode);
    LOAD(fmi3SetTimeTYPE, fmi3SetTime);
    LOAD(fmi3SetContinuousStatesTYPE, fmi3SetContinuousStates);
    LOAD(fmi3GetContinuousStatesTYPE, fmi3GetContinuousStates);
    LOAD(fmi3GetContinuousStateDerivativesTYPE, fmi3GetContinuousStateDerivatives);
    LOAD(fmi3SetFloat64TYPE, fmi3SetFloat64);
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
    const fmi3ValueReference q2 = plant->q2, tau1 = plant->tau1, E = plant->E, der_qd1 = plant->der_qd1;
    const fmi3ValueReference *states = plant->states;
    const int n_x = plant->n;
    const double start_q2 = plant->start_q2, force = 0.3;
    fmi3Boolean b[5];
    double next_event;

    fmi3Instance me = fmi3InstantiateModelExchange("me", token, "", fmi3False, fmi3False, NULL, fmi3_logger);
    if (!me) { fprintf(stderr, "fmi3InstantiateModelExchange failed\n"); exit(3); }
    check(fmi3SetFloat64(me, &q2, 1, &start_q2, 1), "fmi3SetFloat64");
    check(fmi3EnterInitializationMode(me, fmi3False, 0.0, 0.0, fmi3False, 0.0), "fmi3EnterInitializationMode");
    check(fmi3SetFloat64(me, &tau1, 1, &force, 1), "fmi3SetFloat64");
    check(fmi3ExitInitializationMode(me), "fmi3ExitInitializationMode");
    check(fmi3UpdateDiscreteStates(me, &b[0], &b[1], &b[2], &b[3], &b[4], &next_event), "fmi3UpdateDiscreteStates");
    check(fmi3EnterContinuousTimeMode(me), "fmi3EnterContinuousTimeMode");
    double x[MAX_STATES], k[4][MAX_STATES], y[MAX_STATES], t = 0.0;
    const double h = 1e-3;
    check(fmi3GetContinuousStates(me, x, n_x), "fmi3GetContinuousStates");
    const fmi3ValueReference knowns[3] = {plant->q2, plant->qd2, plant->tau1};
    for (int j = 0; j < 3; j++) {
        const double seed = 1.0;
        double d = 0.0, a = 0.0;
        check(fmi3GetDirectionalDerivative(me, &der_qd1, 1, &knowns[j], 1, &seed, 1, &d, 1),
              "fmi3GetDirectionalDerivative");
        check(fmi3GetAdjointDerivative(me, &der_qd1, 1, &knowns[j], 1, &seed, 1, &a, 1), "fmi3GetAdjointDerivative");
        printf("jacobian %d %.17g\n", j, d);
        printf("adjoint %d %.17g\n", j, a);
    }
    for (int n = 0; n < 2000; n++) {
        static const double c[4] = {0.0, 0.5, 0.5, 1.0};
        for (int s = 0; s < 4; s++) {
            for (int i = 0; i < n_x; i++) y[i] = x[i] + (s ? c[s] * h * k[s - 1][i] : 0.0);
            check(fmi3SetTime(me, t + c[s] * h), "fmi3SetTime");
            check(fmi3SetContinuousStates(me, y, n_x), "fmi3SetContinuousStates");
            check(fmi3GetContinuousStateDerivatives(me, k[s], n_x), "fmi3GetContinuousStateDerivatives");
        }
        for (int i = 0; i < n_x; i++) x[i] += h / 6.0 * (k[0][i] + 2.0 * k[1][i] + 2.0 * k[2][i] + k[3][i]);
        t = (n + 1) * h;
        if ((n + 1) % 250 == 0) print_values("me", t, x, (size_t)n_x);
    }
    check(fmi3SetContinuousStates(me, x, n_x), "fmi3SetContinuousStates");
    double energy;
    check(fmi3GetFloat64(me, &E, 1, &energy, 1), "fmi3GetFloat64");
    print_values("me_energy", t, &energy, 1);
    check(fmi3Terminate(me), "fmi3Terminate");
    fmi3FreeInstance(me);

    fmi3Instance cs = fmi3InstantiateCoSimulation("cs", token, "", fmi3False, fmi3False, fmi3False, fmi3False, NULL, 0,
                                                  NULL, fmi3_logger, NULL);
    if (!cs) { fprintf(stderr, "fmi3InstantiateCoSimulation failed\n"); exit(3); }
    check(fmi3SetFloat64(cs, &q2, 1, &start_q2, 1), "fmi3SetFloat64");
    check(fmi3EnterInitializationMode(cs, fmi3False, 0.0, 0.0, fmi3False, 0.0), "fmi3EnterInitializationMode");
    check(fmi3SetFloat64(cs, &tau1, 1, &force, 1), "fmi3SetFloat64");
    check(fmi3ExitInitializationMode(cs), "fmi3ExitInitializationMode");
    unsigned char *bytes = NULL;
    size_t size = 0;
    double first[MAX_STATES], last_time = 0.0;
    for (int pass = 0; pass < 2; pass++) {
        for (int n = pass ? 500 : 0; n < 1000; n++) {
            check(fmi3DoStep(cs, n * 0.01, 0.01, fmi3True, &b[0], &b[1], &b[2], &last_time), "fmi3DoStep");
            if (b[0] || b[1] || b[2]) fprintf(stderr, "unexpected fmi3DoStep flags\n"), failures++;
            if (n == 499 && !pass) {
                fmi3FMUState state = NULL;
                check(fmi3GetFMUState(cs, &state), "fmi3GetFMUState");
                check(fmi3SerializedFMUStateSize(cs, state, &size), "fmi3SerializedFMUStateSize");
                bytes = malloc(size);
                check(fmi3SerializeFMUState(cs, state, bytes, size), "fmi3SerializeFMUState");
                check(fmi3FreeFMUState(cs, &state), "fmi3FreeFMUState");
            }
            if ((n + 1) % 100 == 0 && !pass) {
                check(fmi3GetFloat64(cs, states, (size_t)n_x, x, (size_t)n_x), "fmi3GetFloat64");
                print_values("cs", last_time, x, (size_t)n_x);
            }
        }
        if (!pass) {
            check(fmi3GetFloat64(cs, states, (size_t)n_x, first, (size_t)n_x), "fmi3GetFloat64");
            fmi3FMUState state = NULL;
            check(fmi3DeserializeFMUState(cs, bytes, size, &state), "fmi3DeserializeFMUState");
            check(fmi3SetFMUState(cs, state), "fmi3SetFMUState");
            check(fmi3FreeFMUState(cs, &state), "fmi3FreeFMUState");
        }
    }
    check(fmi3GetFloat64(cs, states, (size_t)n_x, x, (size_t)n_x), "fmi3GetFloat64");
    printf("state_round_trip %s\n", memcmp(x, first, (size_t)n_x * sizeof *x) == 0 ? "identical" : "differs");
    printf("state_bytes %zu\n", size);
    print_bytes("state_hex", bytes, size);
    save_state(bytes, size);
    free(bytes);
    size_t foreign_size = 0;
    unsigned char *foreign = load_state(&foreign_size);
    if (foreign) {   /* a state another binary saved at 5 s: restore it here and go on to 10 s */
        fmi3FMUState state = NULL;
        check(fmi3DeserializeFMUState(cs, foreign, foreign_size, &state), "fmi3DeserializeFMUState");
        check(fmi3SetFMUState(cs, state), "fmi3SetFMUState");
        check(fmi3FreeFMUState(cs, &state), "fmi3FreeFMUState");
        for (int n = 500; n < 1000; n++)
            check(fmi3DoStep(cs, n * 0.01, 0.01, fmi3True, &b[0], &b[1], &b[2], &last_time), "fmi3DoStep");
        check(fmi3GetFloat64(cs, states, (size_t)n_x, x, (size_t)n_x), "fmi3GetFloat64");
        print_values("restored_final", 10.0, x, (size_t)n_x);
        free(foreign);
    }
    check(fmi3Terminate(cs), "fmi3Terminate");
    fmi3FreeInstance(cs);
}

static void fmi3_controller(const char *token, const unsigned *vr) {
    LOAD(fmi3InstantiateCoSimulationTYPE, fmi3InstantiateCoSimulation);
    LOAD(fmi3FreeInstanceTYPE, fmi3FreeInstance);
    LOAD(fmi3EnterInitializationModeTYPE, fmi3EnterInitializationMode);
    LOAD(fmi3ExitInitializationModeTYPE, fmi3ExitInitializationMode);
    LOAD(fmi3SetFloat64TYPE, fmi3SetFloat64);
    LOAD(fmi3GetFloat64TYPE, fmi3GetFloat64);
    LOAD(fmi3GetInt32TYPE, fmi3GetInt32);
    LOAD(fmi3DoStepTYPE, fmi3DoStep);
    LOAD(fmi3TerminateTYPE, fmi3Terminate);
    const fmi3ValueReference inputs[4] = {vr[0], vr[1], vr[2], vr[3]}, tau1 = vr[4], mode = vr[5];
    fmi3Instance c = fmi3InstantiateCoSimulation("controller", token, "", fmi3False, fmi3False, fmi3False, fmi3False,
                                                 NULL, 0, NULL, fmi3_logger, NULL);
    if (!c) { fprintf(stderr, "fmi3InstantiateCoSimulation failed\n"); exit(3); }
    check(fmi3EnterInitializationMode(c, fmi3False, 0.0, 0.0, fmi3False, 0.0), "fmi3EnterInitializationMode");
    check(fmi3ExitInitializationMode(c), "fmi3ExitInitializationMode");
    fmi3Boolean b[3];
    double last_time;
    for (int n = 0; n < 100; n++) {
        const double t = n * 0.05;
        double x[4] = {0.2 * (t - 2.5), 3.2 - 0.7 * t, 0.2, -0.7};
        fmi3Int32 m = 0;
        double u = 0.0;
        check(fmi3SetFloat64(c, inputs, 4, x, 4), "fmi3SetFloat64");
        check(fmi3GetFloat64(c, &tau1, 1, &u, 1), "fmi3GetFloat64");
        check(fmi3GetInt32(c, &mode, 1, &m, 1), "fmi3GetInt32");
        printf("controller %.17g %.17g %d\n", t, u, (int)m);
        check(fmi3DoStep(c, t, 0.05, fmi3True, &b[0], &b[1], &b[2], &last_time), "fmi3DoStep");
    }
    check(fmi3Terminate(c), "fmi3Terminate");
    fmi3FreeInstance(c);
}

int main(int argc, char **argv) {
    if (argc < 5) {
        fprintf(stderr, "usage: %s fmi2|fmi3 LIBRARY TOKEN cartpole|cartdoublepole|controller VR...\n", argv[0]);
        return 2;
    }
    const int fmi3 = strcmp(argv[1], "fmi3") == 0;
    const int controller = strcmp(argv[4], "controller") == 0;
    const int n_states = strcmp(argv[4], "cartdoublepole") == 0 ? 6 : 4;   /* a plant's */
    const int n_vr = controller ? 6 : n_states + 3;
    if (argc < 5 + n_vr || argc > 5 + n_vr + (controller ? 0 : 2)) {
        fprintf(stderr, "%s needs %d value references%s\n", argv[4], n_vr, controller ? "" : " [SAVE [LOAD]]");
        return 2;
    }
    if (argc > 5 + n_vr) save_path = argv[5 + n_vr];
    if (argc > 6 + n_vr) load_path = argv[6 + n_vr];
    unsigned vr[MAX_STATES + 3];
    for (int i = 0; i < n_vr; i++) vr[i] = (unsigned)strtoul(argv[5 + i], NULL, 10);
#ifdef _WIN32
    library = (void *)LoadLibraryA(argv[2]);
#else
    library = dlopen(argv[2], RTLD_NOW | RTLD_LOCAL);
#endif
    if (!library) {
        fprintf(stderr, "cannot load %s\n", argv[2]);
        return 2;
    }
    /* the cart-pole falls from 0.5 rad and swings; the double pendulum swings from 0.5 rad short of hanging
     * down (falling from near upright it is chaotic: the platforms' last-bit differences of libm would grow
     * to any size within 10 s) */
    const Plant plant = plant_of(n_states, n_states == 4 ? 0.5 : 3.141592653589793 - 0.5, vr);
    if (fmi3)
        controller ? fmi3_controller(argv[3], vr) : fmi3_plant(argv[3], &plant);
    else
        controller ? fmi2_controller(argv[3], vr) : fmi2_plant(argv[3], &plant);
    printf("failures %d\n", failures);
    return failures ? 1 : 0;
}
