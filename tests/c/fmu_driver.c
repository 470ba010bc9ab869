/* A C importer for CartPole.so: dlopen()s the binary and drives the FMI 2.0 API
 * directly, without FMPy, to check what a Python test cannot see well: the full
 * life cycles (Model Exchange, Co-Simulation, fmi2Reset), many instances at once,
 * instantiate/free cycles, every call in every state where FMI 2.0 forbids it, bad
 * arguments, eight instances in eight threads, and a long soak.
 *
 *   fmu_driver [--quick] [--only group,group] [--soak-steps N] [--verbose] CartPole.so
 *
 * groups: lifecycle instances cycles states inputs threads soak, each in its file
 * (fmu_driver_<group>.c; what they share: fmu_driver.h). --quick shortens the
 * cycles, the threads and the soak (for valgrind). Prints one line per group and
 * "N passed, M failed"; the exit code is 1 when anything failed, 2 on bad usage.
 *
 * Value references come from the model's generated model_variables.h and the GUID
 * from the build (-DCARTPOLE_GUID), so nothing here repeats the XML. The physics
 * reference (closed form of docs/model.md) is independent of the FMU's Newton-Euler. */
#include "fmu_driver.h"

typedef struct {
    const char *name;
    void (*run)(void);
} Group;

static const Group GROUPS[] = {
    {"lifecycle", group_lifecycle}, {"instances", group_instances}, {"cycles", group_cycles},
    {"states", group_states},       {"inputs", group_inputs},       {"threads", group_threads},
    {"soak", group_soak},
};

static bool selected(const char *only, const char *name) {
    if (!only) return true;
    const size_t n = strlen(name);
    for (const char *p = only; (p = strstr(p, name)) != NULL; p += n)
        if ((p == only || p[-1] == ',') && (p[n] == '\0' || p[n] == ',')) return true;
    return false;
}

static int usage(void) {
    fprintf(stderr, "usage: fmu_driver [--quick] [--only group,...] [--soak-steps N] [--verbose] CartPole.so\n"
                    "groups: lifecycle instances cycles states inputs threads soak\n");
    return 2;
}

int main(int argc, char **argv) {
    const char *only = NULL, *path = NULL;
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--quick") == 0) quick = true;
        else if (strcmp(argv[i], "--verbose") == 0) verbose = true;
        else if (strcmp(argv[i], "--only") == 0 && i + 1 < argc) only = argv[++i];
        else if (strcmp(argv[i], "--soak-steps") == 0 && i + 1 < argc) soak_steps = atol(argv[++i]);
        else if (argv[i][0] != '-' && !path) path = argv[i];
        else return usage();
    }
    if (!path || soak_steps < 100) return usage();
    if (!load(path)) return 2;
    printf("fmu_driver: %s%s\n", path, quick ? " (quick)" : "");
    const double start = now();
    for (size_t k = 0; k < sizeof GROUPS / sizeof GROUPS[0]; k++) {
        if (!selected(only, GROUPS[k].name)) continue;
        group = GROUPS[k].name;
        group_passed = group_failed = 0;
        const double t = now();
        GROUPS[k].run();
        printf("%-10s %5d passed, %d failed (%.2f s)\n", group, group_passed, group_failed, now() - t);
        fflush(stdout);
    }
    printf("%d passed, %d failed (%.1f s)\n", passed, failed, now() - start);
    dlclose(library);
    return failed == 0 && passed > 0 ? 0 : 1;
}
