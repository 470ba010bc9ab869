/* A 10 s FMI 3.0 Co-Simulation swing of a plant FMU's shared library, with the integrator chosen:
 * the plant starts where its model description says (the pendulum near upright, at rest), is left
 * to fall and swing with no force on the cart, and the continuous states are printed every second
 * with 17 significant digits. tests/test_aarch64.py runs it cross-compiled under qemu-aarch64
 * against the aarch64-linux binary and natively against the x86_64-linux one, and compares: the
 * default integrator (Dormand-Prince) and CVODE, the static SUNDIALS cross-built into each binary.
 *
 *   cs_swing LIBRARY TOKEN VR_integrator INTEGRATOR VR_state...
 *
 * INTEGRATOR is the value of the `integrator` enumeration (1 explicit, 2 cvode); the value
 * references come from the model description, read by the test. Exit code 0 when every call
 * succeeded. */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "fmi3FunctionTypes.h"

enum { MAX_STATES = 16, STEPS = 10000, STEPS_PER_PRINT = 1000 };
static const double STEP = 1e-3;   /* the communication step, s */

static void logger(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message) {
    (void)env;
    fprintf(stderr, "[%d %s] %s\n", (int)status, category, message);
}

/* an exported function; C allows casting it to its real function pointer type */
typedef void (*Function)(void);
static Function symbol(void *library, const char *name) {
    Function f = NULL;
    void *p = dlsym(library, name);
    if (p) memcpy(&f, &p, sizeof f);
    if (!f) {
        fprintf(stderr, "symbol %s not found\n", name);
        exit(2);
    }
    return f;
}

#define LOAD(type, name) type *name = (type *)symbol(library, #name)

static int checked(fmi3Status status, const char *what) {
    if (status != fmi3OK) fprintf(stderr, "%s returned status %d\n", what, (int)status);
    return status == fmi3OK ? 0 : 1;
}

int main(int argc, char **argv) {
    if (argc < 6 || argc - 5 > MAX_STATES) {
        fprintf(stderr, "usage: %s LIBRARY TOKEN VR_integrator INTEGRATOR VR_state... (1 to %d states)\n", argv[0],
                MAX_STATES);
        return 2;
    }
    void *library = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!library) {
        fprintf(stderr, "cannot load %s: %s\n", argv[1], dlerror());
        return 2;
    }
    LOAD(fmi3InstantiateCoSimulationTYPE, fmi3InstantiateCoSimulation);
    LOAD(fmi3EnterInitializationModeTYPE, fmi3EnterInitializationMode);
    LOAD(fmi3ExitInitializationModeTYPE, fmi3ExitInitializationMode);
    LOAD(fmi3SetInt64TYPE, fmi3SetInt64);
    LOAD(fmi3GetFloat64TYPE, fmi3GetFloat64);
    LOAD(fmi3DoStepTYPE, fmi3DoStep);
    LOAD(fmi3TerminateTYPE, fmi3Terminate);
    LOAD(fmi3FreeInstanceTYPE, fmi3FreeInstance);

    const fmi3ValueReference integrator_vr = (fmi3ValueReference)strtoul(argv[3], NULL, 10);
    const fmi3Int64 integrator = strtoll(argv[4], NULL, 10);
    const size_t n = (size_t)(argc - 5);
    fmi3ValueReference states[MAX_STATES];
    for (size_t i = 0; i < n; i++) states[i] = (fmi3ValueReference)strtoul(argv[5 + i], NULL, 10);

    fmi3Instance cs = fmi3InstantiateCoSimulation("swing", argv[2], "", fmi3False, fmi3False, fmi3False, fmi3False,
                                                  NULL, 0, NULL, logger, NULL);
    if (!cs) {
        fprintf(stderr, "fmi3InstantiateCoSimulation failed\n");
        return 3;
    }
    int failures = checked(fmi3SetInt64(cs, &integrator_vr, 1, &integrator, 1), "fmi3SetInt64");
    failures += checked(fmi3EnterInitializationMode(cs, fmi3False, 0.0, 0.0, fmi3True, STEPS * STEP),
                        "fmi3EnterInitializationMode");
    failures += checked(fmi3ExitInitializationMode(cs), "fmi3ExitInitializationMode");
    double x[MAX_STATES];
    for (int k = 0; k < STEPS && !failures; k++) {
        fmi3Boolean event, terminate, early;
        fmi3Float64 reached;
        failures += checked(fmi3DoStep(cs, k * STEP, STEP, fmi3True, &event, &terminate, &early, &reached),
                            "fmi3DoStep");
        if ((k + 1) % STEPS_PER_PRINT == 0) {
            failures += checked(fmi3GetFloat64(cs, states, n, x, n), "fmi3GetFloat64");
            printf("swing %.17g", (k + 1) * STEP);
            for (size_t i = 0; i < n; i++) printf(" %.17g", x[i]);
            printf("\n");
        }
    }
    failures += checked(fmi3Terminate(cs), "fmi3Terminate");
    fmi3FreeInstance(cs);
    printf("failures %d\n", failures);
    return failures ? 1 : 0;
}
