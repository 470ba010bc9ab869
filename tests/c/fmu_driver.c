/* A C importer for CartPole.so: dlopen()s the binary and drives the FMI 2.0 API
 * directly, without FMPy, to check what a Python test cannot see well: the full
 * life cycles (Model Exchange, Co-Simulation, fmi2Reset), many instances at once,
 * instantiate/free cycles, every call in every state where FMI 2.0 forbids it, bad
 * arguments, eight instances in eight threads, and a long soak.
 *
 *   fmu_driver [--quick] [--only group,group] [--soak-steps N] [--verbose] CartPole.so
 *
 * groups: lifecycle instances cycles states inputs threads soak. --quick shortens the
 * cycles, the threads and the soak (for valgrind). Prints one line per group and
 * "N passed, M failed"; the exit code is 1 when anything failed, 2 on bad usage.
 *
 * Value references come from the model's generated model_variables.h and the GUID
 * from the build (-DCARTPOLE_GUID), so nothing here repeats the XML. The physics
 * reference (closed form of docs/model.md) is independent of the FMU's Newton-Euler. */
#define _POSIX_C_SOURCE 200809L

#include <dlfcn.h>
#include <float.h>
#include <limits.h>
#include <math.h>
#include <pthread.h>
#include <stdarg.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

#include "fmi2FunctionTypes.h"
#include "model_variables.h"

#ifndef CARTPOLE_GUID
#error "build with -DCARTPOLE_GUID=\"{...}\" (tools/hardening.py does)"
#endif

#define N_STATES 4
#define N_REAL MODEL_N_REAL
#define PI 3.14159265358979323846

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define SANITIZED 1
#else
#define SANITIZED 0
#endif

/* ---- the FMI functions, from dlsym ---- */

#define FMI2_FUNCTIONS(X)                                                                            \
    X(GetTypesPlatform) X(GetVersion) X(SetDebugLogging) X(Instantiate) X(FreeInstance)             \
    X(SetupExperiment) X(EnterInitializationMode) X(ExitInitializationMode) X(Terminate) X(Reset)   \
    X(GetReal) X(GetInteger) X(GetBoolean) X(GetString) X(SetReal) X(SetInteger) X(SetBoolean)      \
    X(SetString) X(GetFMUstate) X(SetFMUstate) X(FreeFMUstate) X(SerializedFMUstateSize)            \
    X(SerializeFMUstate) X(DeSerializeFMUstate) X(GetDirectionalDerivative) X(EnterEventMode)       \
    X(NewDiscreteStates) X(EnterContinuousTimeMode) X(CompletedIntegratorStep) X(SetTime)           \
    X(SetContinuousStates) X(GetDerivatives) X(GetEventIndicators) X(GetContinuousStates)           \
    X(GetNominalsOfContinuousStates) X(SetRealInputDerivatives) X(GetRealOutputDerivatives)         \
    X(DoStep) X(CancelStep) X(GetStatus) X(GetRealStatus) X(GetIntegerStatus) X(GetBooleanStatus)  \
    X(GetStringStatus)

#define DECLARE(name) fmi2##name##TYPE *name;
static struct { FMI2_FUNCTIONS(DECLARE) } api;
#undef DECLARE
static void *library;

static bool load(const char *path) {
    void *handle = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (!handle) {
        fprintf(stderr, "cannot load %s: %s\n", path, dlerror());
        return false;
    }
    bool ok = true;
    /* a function pointer from void *: memcpy, as ISO C has no cast between the two */
#define LOAD(name)                                                             \
    {                                                                          \
        void *symbol = dlsym(handle, "fmi2" #name);                            \
        if (!symbol) {                                                         \
            fprintf(stderr, "%s does not export fmi2" #name "\n", path);       \
            ok = false;                                                        \
        }                                                                      \
        memcpy(&api.name, &symbol, sizeof symbol);                             \
    }
    FMI2_FUNCTIONS(LOAD)
#undef LOAD
    library = handle;
    return ok;
}

/* ---- bookkeeping of the checks ---- */

static int passed, failed, group_passed, group_failed;
static const char *group = "";
static bool verbose, quick;

static bool check(bool ok, const char *format, ...) __attribute__((format(printf, 2, 3)));
static bool check(bool ok, const char *format, ...) {
    if (ok) {
        passed++;
        group_passed++;
        return true;
    }
    failed++;
    group_failed++;
    va_list args;
    va_start(args, format);
    fprintf(stdout, "FAIL [%s] ", group);
    vfprintf(stdout, format, args);
    fputc('\n', stdout);
    va_end(args);
    return false;
}

static double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* resident set size in KiB from /proc/self/statm: all of it, or only the anonymous part
 * (heap and stacks; file-backed pages such as code come in as first used) */
static long rss_kib_of(bool anonymous) {
    FILE *f = fopen("/proc/self/statm", "r");
    long size = 0, resident = 0, shared = 0;
    if (!f) return -1;
    if (fscanf(f, "%ld %ld %ld", &size, &resident, &shared) != 3) resident = -1;
    fclose(f);
    if (anonymous) resident -= shared;
    return resident < 0 ? -1 : resident * (sysconf(_SC_PAGESIZE) / 1024);
}

static long rss_kib(void) { return rss_kib_of(false); }

static const char *status_name(fmi2Status s) {
    static const char *const names[] = {"fmi2OK", "fmi2Warning", "fmi2Discard", "fmi2Error", "fmi2Fatal",
                                        "fmi2Pending"};
    return (unsigned)s < 6 ? names[s] : "(not a status)";
}

/* ---- memory and logging callbacks ---- */

static long live_allocations;  /* through the FMI allocator, updated atomically */

static void *counting_calloc(size_t n, size_t size) {
    void *p = calloc(n, size);
    if (p) __atomic_add_fetch(&live_allocations, 1, __ATOMIC_RELAXED);
    return p;
}

static void counting_free(void *p) {
    if (p) __atomic_sub_fetch(&live_allocations, 1, __ATOMIC_RELAXED);
    free(p);
}

static long live(void) { return __atomic_load_n(&live_allocations, __ATOMIC_RELAXED); }

/* what the logger of one instance has received since log_clear */
typedef struct {
    int count, errors;
    fmi2Status status;   /* of the last message */
    char last[1024];
    char all[4096];      /* the messages, one per line, truncated when full */
} Log;

static void log_clear(Log *log) {
    log->count = log->errors = 0;
    log->status = fmi2OK;
    log->last[0] = log->all[0] = '\0';
}

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    Log *log = env;
    (void)category;
    if (!log) return;
    va_list args;
    va_start(args, message);
    vsnprintf(log->last, sizeof log->last, message, args);
    va_end(args);
    log->count++;
    log->status = status;
    if (status == fmi2Error) log->errors++;
    size_t used = strlen(log->all);
    snprintf(log->all + used, sizeof log->all - used, "%s\n", log->last);
    if (verbose) fprintf(stderr, "    log [%s] %s: %s\n", instance ? instance : "?", status_name(status), log->last);
}

/* ---- an instance with its own log ---- */

typedef struct {
    fmi2Component c;
    fmi2Type type;
    Log log;
    fmi2CallbackFunctions callbacks;
} Fx;

static bool fx_open(Fx *fx, fmi2Type type, const char *name) {
    memset(fx, 0, sizeof *fx);
    fmi2CallbackFunctions callbacks = {logger, counting_calloc, counting_free, NULL, &fx->log};
    fx->callbacks = callbacks;
    fx->type = type;
    fx->c = api.Instantiate(name, type, CARTPOLE_GUID, "file:///nonexistent", &fx->callbacks, fmi2False,
                            fmi2False);
    return fx->c != NULL;
}

static void fx_close(Fx *fx) {
    if (fx->c) api.FreeInstance(fx->c);
    fx->c = NULL;
}

static const fmi2ValueReference STATE_VR[N_STATES] = {VR_q1, VR_q2, VR_qd1, VR_qd2};
static const fmi2ValueReference DERIVATIVE_VR[N_STATES] = {VR_der_q1, VR_der_q2, VR_der_qd1, VR_der_qd2};

static fmi2Status set1(Fx *fx, fmi2ValueReference vr, double value) {
    return api.SetReal(fx->c, &vr, 1, &value);
}

static double get1(Fx *fx, fmi2ValueReference vr) {
    double value = NAN;
    if (api.GetReal(fx->c, &vr, 1, &value) != fmi2OK) return NAN;
    return value;
}

/* the call returned fmi2Error and the logger got an error that names the function */
static void refused(Fx *fx, fmi2Status status, const char *function, const char *what) {
    check(status == fmi2Error, "%s: %s returned %s, expected fmi2Error", what, function, status_name(status));
    check(fx->log.errors > 0 && strstr(fx->log.all, function) != NULL,
          "%s: %s logged no error naming it (log: \"%s\")", what, function, fx->log.all);
}

#define REFUSED(fx, call, function, what) \
    do {                                  \
        log_clear(&(fx)->log);            \
        refused((fx), (call), (function), (what)); \
    } while (0)

#define OK(call, what) check((call) == fmi2OK, "%s: expected fmi2OK", (what))

/* the serialized FMU state: everything the instance holds, as bytes */
typedef struct {
    size_t size;
    unsigned char bytes[512];
} Snapshot;

static bool snapshot(Fx *fx, Snapshot *s) {
    fmi2FMUstate state = NULL;
    s->size = 0;
    bool ok = api.GetFMUstate(fx->c, &state) == fmi2OK &&
              api.SerializedFMUstateSize(fx->c, state, &s->size) == fmi2OK && s->size <= sizeof s->bytes &&
              api.SerializeFMUstate(fx->c, state, (fmi2Byte *)s->bytes, sizeof s->bytes) == fmi2OK;
    if (state) api.FreeFMUstate(fx->c, &state);
    return ok;
}

static bool same_snapshot(const Snapshot *a, const Snapshot *b) {
    return a->size == b->size && memcmp(a->bytes, b->bytes, a->size) == 0;
}

/* ---- the independent physics: closed form of docs/model.md ---- */

typedef struct {
    double m1, m2, l, g, fp, fa;
} Params;

static const Params DEFAULTS = {1.0, 0.5, 0.5, 9.81, 0.1, 0.01};

static void closed_form(const Params *p, const double x[N_STATES], double tau1, double tau2, double dx[N_STATES]) {
    const double s = sin(x[1]), c = cos(x[1]);
    const double M11 = p->m1 + p->m2, M12 = p->m2 * p->l * c, M22 = p->m2 * p->l * p->l;
    const double r1 = tau1 - p->fp * x[2] + p->m2 * p->l * s * x[3] * x[3];
    const double r2 = tau2 - p->fa * x[3] + p->m2 * p->g * p->l * s;
    const double det = M11 * M22 - M12 * M12;
    dx[0] = x[2];
    dx[1] = x[3];
    dx[2] = (M22 * r1 - M12 * r2) / det;
    dx[3] = (M11 * r2 - M12 * r1) / det;
}

static double closed_energy(const Params *p, const double x[N_STATES]) {
    const double c = cos(x[1]);
    return 0.5 * (p->m1 + p->m2) * x[2] * x[2] + p->m2 * p->l * c * x[2] * x[3] +
           0.5 * p->m2 * p->l * p->l * x[3] * x[3] + p->m2 * p->g * p->l * c;
}

static bool close_to(double a, double b, double rel, double abs_tol) {
    return fabs(a - b) <= abs_tol + rel * fmax(fabs(a), fabs(b));
}

/* ---- simulation helpers (thread-safe: no shared state but the allocation counter) ---- */

static uint64_t fnv1a(uint64_t hash, const double *values, size_t n) {
    const unsigned char *bytes = (const unsigned char *)values;
    for (size_t i = 0; i < n * sizeof *values; i++) hash = (hash ^ bytes[i]) * 1099511628211ull;
    return hash;
}

typedef struct {
    bool model_exchange;
    double q2, amplitude, omega, h, rtol;   /* rtol <= 0: the FMU's default */
    long steps;
    int substeps;                           /* Model Exchange: RK4 steps per macro step */
} Scenario;

typedef struct {
    double x[N_STATES], energy;
    uint64_t hash;
    bool ok;
    char error[1400];
} Trace;

/* Model Exchange up to continuous-time mode: setup, initialization, event iteration */
static bool me_start(Fx *fx, double start_time) {
    fmi2EventInfo info;
    memset(&info, 0, sizeof info);
    if (api.SetupExperiment(fx->c, fmi2False, 0.0, start_time, fmi2False, 0.0) != fmi2OK) return false;
    if (api.EnterInitializationMode(fx->c) != fmi2OK || api.ExitInitializationMode(fx->c) != fmi2OK) return false;
    do {
        if (api.NewDiscreteStates(fx->c, &info) != fmi2OK) return false;
    } while (info.newDiscreteStatesNeeded);
    return api.EnterContinuousTimeMode(fx->c) == fmi2OK;
}

static bool cs_start(Fx *fx, double start_time, bool stop_defined, double stop_time) {
    return api.SetupExperiment(fx->c, fmi2False, 0.0, start_time, stop_defined, stop_time) == fmi2OK &&
           api.EnterInitializationMode(fx->c) == fmi2OK && api.ExitInitializationMode(fx->c) == fmi2OK;
}

static bool me_derivatives(Fx *fx, double t, const double x[N_STATES], double dx[N_STATES]) {
    return api.SetTime(fx->c, t) == fmi2OK && api.SetContinuousStates(fx->c, x, N_STATES) == fmi2OK &&
           api.GetDerivatives(fx->c, dx, N_STATES) == fmi2OK;
}

/* one classical Runge-Kutta step of the FMU's derivatives, inputs held */
static bool me_rk4(Fx *fx, double t, double x[N_STATES], double h) {
    double k1[N_STATES], k2[N_STATES], k3[N_STATES], k4[N_STATES], y[N_STATES];
    if (!me_derivatives(fx, t, x, k1)) return false;
    for (int i = 0; i < N_STATES; i++) y[i] = x[i] + 0.5 * h * k1[i];
    if (!me_derivatives(fx, t + 0.5 * h, y, k2)) return false;
    for (int i = 0; i < N_STATES; i++) y[i] = x[i] + 0.5 * h * k2[i];
    if (!me_derivatives(fx, t + 0.5 * h, y, k3)) return false;
    for (int i = 0; i < N_STATES; i++) y[i] = x[i] + h * k3[i];
    if (!me_derivatives(fx, t + h, y, k4)) return false;
    for (int i = 0; i < N_STATES; i++) x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    fmi2Boolean enter_event = fmi2True, terminate = fmi2True;
    return api.CompletedIntegratorStep(fx->c, fmi2True, &enter_event, &terminate) == fmi2OK && !enter_event &&
           !terminate;
}

static void fail_trace(Trace *trace, const char *what, long step, const Log *log) {
    trace->ok = false;
    snprintf(trace->error, sizeof trace->error, "%s failed at step %ld: %s", what, step, log->last);
}

/* Run a scenario on a fresh instance of its own: tau1 = amplitude sin(omega t), held
 * over each macro step; the trace hashes every state and E after every step. */
static void run_scenario(const Scenario *s, Trace *trace) {
    Fx fx;
    memset(trace, 0, sizeof *trace);
    trace->ok = true;
    trace->hash = 1469598103934665603ull;
    if (!fx_open(&fx, s->model_exchange ? fmi2ModelExchange : fmi2CoSimulation, "scenario")) {
        fail_trace(trace, "fmi2Instantiate", 0, &fx.log);
        return;
    }
    bool ok = set1(&fx, VR_q2, s->q2) == fmi2OK && (s->rtol <= 0.0 || set1(&fx, VR_rtol, s->rtol) == fmi2OK);
    ok = ok && (s->model_exchange ? me_start(&fx, 0.0) : cs_start(&fx, 0.0, false, 0.0));
    if (!ok) {
        fail_trace(trace, "initialization", 0, &fx.log);
        fx_close(&fx);
        return;
    }
    double t = 0.0, x[N_STATES] = {0.0, s->q2, 0.0, 0.0}, out[N_STATES + 1];
    fmi2ValueReference out_vr[N_STATES + 1] = {VR_q1, VR_q2, VR_qd1, VR_qd2, VR_E};
    for (long k = 0; k < s->steps; k++) {
        if (set1(&fx, VR_tau1, s->amplitude * sin(s->omega * t)) != fmi2OK) {
            fail_trace(trace, "fmi2SetReal(tau1)", k, &fx.log);
            break;
        }
        if (s->model_exchange) {
            const double dt = s->h / s->substeps;
            for (int j = 0; j < s->substeps && ok; j++) ok = me_rk4(&fx, t + j * dt, x, dt);
            ok = ok && api.SetTime(fx.c, t + s->h) == fmi2OK && api.SetContinuousStates(fx.c, x, N_STATES) == fmi2OK;
        } else {
            ok = api.DoStep(fx.c, t, s->h, fmi2True) == fmi2OK;
        }
        if (!ok) {
            fail_trace(trace, s->model_exchange ? "RK4 step" : "fmi2DoStep", k, &fx.log);
            break;
        }
        t += s->h;
        if (api.GetReal(fx.c, out_vr, N_STATES + 1, out) != fmi2OK) {
            fail_trace(trace, "fmi2GetReal", k, &fx.log);
            break;
        }
        trace->hash = fnv1a(trace->hash, out, N_STATES + 1);
    }
    memcpy(trace->x, out, sizeof trace->x);
    trace->energy = out[N_STATES];
    fx_close(&fx);
}

static bool same_trace(const Trace *a, const Trace *b) {
    return a->ok && b->ok && a->hash == b->hash && memcmp(a->x, b->x, sizeof a->x) == 0 &&
           memcmp(&a->energy, &b->energy, sizeof a->energy) == 0;
}

/* ---- group: life cycles ---- */

/* instantiate with a callbacks struct that dies right after the call: the FMU must copy it */
static fmi2Component instantiate_with_temporary_callbacks(Log *log) {
    fmi2CallbackFunctions callbacks = {logger, counting_calloc, counting_free, NULL, log};
    return api.Instantiate("temporary", fmi2CoSimulation, CARTPOLE_GUID, NULL, &callbacks, fmi2False, fmi2False);
}

static void overwrite_stack(void) {
    volatile unsigned char junk[512];
    for (size_t i = 0; i < sizeof junk; i++) junk[i] = 0xA5;
    (void)junk[0];
}

static void group_lifecycle(void) {
    Fx fx;
    check(strcmp(api.GetTypesPlatform(), "default") == 0, "fmi2GetTypesPlatform is \"%s\"", api.GetTypesPlatform());
    check(strcmp(api.GetVersion(), "2.0") == 0, "fmi2GetVersion is \"%s\"", api.GetVersion());

    /* Model Exchange */
    if (!check(fx_open(&fx, fmi2ModelExchange, "me"), "fmi2Instantiate(ModelExchange)")) return;
    const fmi2String categories[] = {"logStatusError", "logEvents"};
    OK(api.SetDebugLogging(fx.c, fmi2True, 0, NULL), "fmi2SetDebugLogging(all)");
    OK(api.SetDebugLogging(fx.c, fmi2False, 2, categories), "fmi2SetDebugLogging(two categories)");
    double x0[N_STATES] = {0.2, 0.3, -0.4, 0.5};
    const double tau1 = 0.7, tau2 = -0.2;
    for (int i = 0; i < N_STATES; i++) OK(set1(&fx, STATE_VR[i], x0[i]), "set a start state");
    OK(set1(&fx, VR_tau1, tau1), "set tau1");
    OK(set1(&fx, VR_tau2, tau2), "set tau2");
    OK(api.SetupExperiment(fx.c, fmi2False, 0.0, 0.0, fmi2True, 10.0), "fmi2SetupExperiment");
    OK(api.EnterInitializationMode(fx.c), "fmi2EnterInitializationMode");
    OK(api.ExitInitializationMode(fx.c), "fmi2ExitInitializationMode");
    fmi2EventInfo info;
    memset(&info, 0xFF, sizeof info);
    OK(api.NewDiscreteStates(fx.c, &info), "fmi2NewDiscreteStates");
    check(!info.newDiscreteStatesNeeded && !info.terminateSimulation && !info.nextEventTimeDefined &&
              !info.valuesOfContinuousStatesChanged && !info.nominalsOfContinuousStatesChanged,
          "fmi2NewDiscreteStates: no events expected");
    OK(api.EnterContinuousTimeMode(fx.c), "fmi2EnterContinuousTimeMode");
    double x[N_STATES], nominal[N_STATES], dx[N_STATES], expected[N_STATES];
    OK(api.GetContinuousStates(fx.c, x, N_STATES), "fmi2GetContinuousStates");
    check(memcmp(x, x0, sizeof x) == 0, "fmi2GetContinuousStates returns the start values");
    OK(api.GetNominalsOfContinuousStates(fx.c, nominal, N_STATES), "fmi2GetNominalsOfContinuousStates");
    check(nominal[0] == 1.0 && nominal[3] == 1.0, "nominals are 1");
    OK(api.GetDerivatives(fx.c, dx, N_STATES), "fmi2GetDerivatives");
    {
        double by_vr[N_STATES];
        OK(api.GetReal(fx.c, DERIVATIVE_VR, N_STATES, by_vr), "fmi2GetReal of der(...)");
        check(memcmp(by_vr, dx, sizeof dx) == 0, "fmi2GetReal(der(...)) equals fmi2GetDerivatives");
    }
    closed_form(&DEFAULTS, x0, tau1, tau2, expected);
    for (int i = 0; i < N_STATES; i++)
        check(close_to(dx[i], expected[i], 1e-12, 1e-14), "derivative %d: FMU %.17g, closed form %.17g", i, dx[i],
              expected[i]);
    check(close_to(get1(&fx, VR_E), closed_energy(&DEFAULTS, x0), 1e-13, 1e-14), "E equals the closed form");
    check(close_to(get1(&fx, VR_tip_x), x0[0] + DEFAULTS.l * sin(x0[1]), 1e-13, 1e-15), "tip_x = q1 + l sin q2");
    check(close_to(get1(&fx, VR_tip_y), DEFAULTS.l * cos(x0[1]), 1e-13, 1e-15), "tip_y = l cos q2");

    /* directional derivative d der(qd1..qd2)/d q2 against central differences of the closed form */
    {
        const fmi2ValueReference unknown[2] = {VR_der_qd1, VR_der_qd2}, known[1] = {VR_q2};
        const double seed[1] = {1.0};
        double d[2], xp[N_STATES], xm[N_STATES], fp_[N_STATES], fm[N_STATES];
        const double delta = 1e-6;
        OK(api.GetDirectionalDerivative(fx.c, unknown, 2, known, 1, seed, d), "fmi2GetDirectionalDerivative");
        memcpy(xp, x0, sizeof xp);
        memcpy(xm, x0, sizeof xm);
        xp[1] += delta;
        xm[1] -= delta;
        closed_form(&DEFAULTS, xp, tau1, tau2, fp_);
        closed_form(&DEFAULTS, xm, tau1, tau2, fm);
        for (int i = 0; i < 2; i++) {
            const double fd = (fp_[2 + i] - fm[2 + i]) / (2 * delta);
            check(close_to(d[i], fd, 1e-7, 1e-9), "directional derivative %d: %.17g vs differences %.17g", i, d[i], fd);
        }
    }
    /* RK4 with friction and no input: E never increases */
    {
        double t = 0.0, e_prev = get1(&fx, VR_E);
        bool monotone = true, stepped = true;
        OK(set1(&fx, VR_tau1, 0.0), "tau1 = 0 in continuous-time mode");
        OK(set1(&fx, VR_tau2, 0.0), "tau2 = 0 in continuous-time mode");
        memcpy(x, x0, sizeof x);
        for (int k = 0; k < 2000 && stepped; k++, t += 1e-3) {
            stepped = me_rk4(&fx, t, x, 1e-3) && api.SetContinuousStates(fx.c, x, N_STATES) == fmi2OK;
            const double e = get1(&fx, VR_E);
            monotone = monotone && e <= e_prev + 1e-12 * fmax(1.0, fabs(e_prev));
            e_prev = e;
        }
        check(stepped, "2000 RK4 steps through SetTime/SetContinuousStates/GetDerivatives/CompletedIntegratorStep");
        check(monotone, "with friction and no input, E never increases");
    }
    OK(api.EnterEventMode(fx.c), "fmi2EnterEventMode");
    OK(api.Terminate(fx.c), "fmi2Terminate");
    check(isfinite(get1(&fx, VR_q1)), "fmi2GetReal after fmi2Terminate");
    OK(api.Reset(fx.c), "fmi2Reset");
    OK(api.SetupExperiment(fx.c, fmi2False, 0.0, 0.0, fmi2False, 0.0), "fmi2SetupExperiment after fmi2Reset");
    OK(api.EnterInitializationMode(fx.c), "fmi2EnterInitializationMode after fmi2Reset");
    check(get1(&fx, VR_q2) == 0.1 && get1(&fx, VR_tau1) == 0.0, "fmi2Reset restores the start values");
    fx_close(&fx);

    /* Model Exchange without friction or input: E is conserved by the RK4 integration */
    {
        if (check(fx_open(&fx, fmi2ModelExchange, "conservative"), "instantiate")) {
            OK(set1(&fx, VR_fp, 0.0), "fp = 0");
            OK(set1(&fx, VR_fa, 0.0), "fa = 0");
            OK(set1(&fx, VR_q2, 2.0), "q2 = 2");
            check(me_start(&fx, 0.0), "to continuous-time mode");
            double y[N_STATES] = {0.0, 2.0, 0.0, 0.0}, t = 0.0;
            const double e0 = get1(&fx, VR_E);
            bool stepped = true;
            for (int k = 0; k < 5000 && stepped; k++, t += 1e-3) stepped = me_rk4(&fx, t, y, 1e-3);
            OK(api.SetContinuousStates(fx.c, y, N_STATES), "set states");
            check(stepped && fabs(get1(&fx, VR_E) - e0) < 1e-9, "E conserved without friction: %.3g drift",
                  get1(&fx, VR_E) - e0);
            fx_close(&fx);
        }
    }

    /* Co-Simulation, compared with the driver's own RK4 of Model Exchange, then reset and run again */
    Scenario cs = {false, 2.5, 1.0, 1.0, 0.01, 0.0, 500, 0};
    Scenario me = cs;
    me.model_exchange = true;
    me.substeps = 10;
    Trace a, b, ref;
    run_scenario(&cs, &a);
    run_scenario(&me, &ref);
    check(a.ok, "Co-Simulation run: %s", a.error);
    check(ref.ok, "Model Exchange run: %s", ref.error);
    for (int i = 0; i < N_STATES; i++)
        check(fabs(a.x[i] - ref.x[i]) < 1e-7, "state %d after 5 s: Co-Simulation %.17g, RK4 %.17g", i, a.x[i], ref.x[i]);

    if (check(fx_open(&fx, fmi2CoSimulation, "cs"), "fmi2Instantiate(CoSimulation)")) {
        for (int round = 0; round < 2; round++) {
            Trace *trace = round == 0 ? &b : &ref;
            double t = 0.0, out[N_STATES + 1];
            const fmi2ValueReference out_vr[N_STATES + 1] = {VR_q1, VR_q2, VR_qd1, VR_qd2, VR_E};
            bool ok = set1(&fx, VR_q2, cs.q2) == fmi2OK && cs_start(&fx, 0.0, true, 5.0);
            trace->hash = 1469598103934665603ull;
            for (long k = 0; k < cs.steps && ok; k++) {
                ok = set1(&fx, VR_tau1, cs.amplitude * sin(cs.omega * t)) == fmi2OK &&
                     api.DoStep(fx.c, t, cs.h, fmi2False) == fmi2OK;
                t += cs.h;
                ok = ok && api.GetReal(fx.c, out_vr, N_STATES + 1, out) == fmi2OK;
                trace->hash = fnv1a(trace->hash, out, N_STATES + 1);
            }
            memcpy(trace->x, out, sizeof trace->x);
            trace->energy = out[N_STATES];
            trace->ok = ok;
            check(ok, "Co-Simulation life cycle, round %d", round + 1);
            double last = 0.0;
            fmi2Boolean terminated = fmi2True;
            OK(api.GetRealStatus(fx.c, fmi2LastSuccessfulTime, &last), "fmi2GetRealStatus");
            check(fabs(last - 5.0) < 1e-12, "last successful time %.17g", last);
            OK(api.GetBooleanStatus(fx.c, fmi2Terminated, &terminated), "fmi2GetBooleanStatus");
            check(!terminated, "fmi2Terminated is false");
            OK(api.Terminate(fx.c), "fmi2Terminate");
            OK(api.Reset(fx.c), "fmi2Reset");
        }
        check(same_trace(&a, &b), "a fresh instance and one reused after fmi2Reset give identical runs");
        check(same_trace(&b, &ref), "the run after fmi2Reset is identical, bit for bit");
        fx_close(&fx);
    }

    /* the callbacks struct may be temporary: the FMU keeps its own copy */
    Log log;
    log_clear(&log);
    fmi2Component c = instantiate_with_temporary_callbacks(&log);
    overwrite_stack();
    if (check(c != NULL, "instantiate with temporary callbacks")) {
        const fmi2ValueReference bad = 9999;
        double v;
        check(api.GetReal(c, &bad, 1, &v) == fmi2Error && log.errors == 1 && strstr(log.last, "fmi2GetReal"),
              "the copied logger still works");
        api.FreeInstance(c);
    }
    check(live() == 0, "every FMI allocation freed (%ld live)", live());
}

/* ---- group: many instances at once ---- */

static void group_instances(void) {
    const int n = quick ? 8 : 64;
    const long steps = quick ? 20 : 100;
    Fx *cs = calloc((size_t)n, sizeof *cs), *me = calloc((size_t)n, sizeof *me);
    double *t = calloc((size_t)n, sizeof *t);
    if (!cs || !me || !t) {
        check(false, "out of memory");
        free(cs), free(me), free(t);
        return;
    }
    int opened = 0;
    for (int k = 0; k < n; k++) {
        char name[32];
        snprintf(name, sizeof name, "cs%d", k);
        bool ok = fx_open(&cs[k], fmi2CoSimulation, name);
        snprintf(name, sizeof name, "me%d", k);
        ok = fx_open(&me[k], fmi2ModelExchange, name) && ok;
        ok = ok && set1(&cs[k], VR_q2, 0.2 + 0.05 * k) == fmi2OK && cs_start(&cs[k], 0.0, false, 0.0);
        ok = ok && set1(&me[k], VR_q2, 0.2 + 0.05 * k) == fmi2OK && me_start(&me[k], 0.0);
        opened += ok;
    }
    check(opened == n, "%d Model Exchange and %d Co-Simulation instances alive together (%d ready)", n, n, opened);
    bool distinct = true;
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++)
            distinct = distinct && cs[i].c != me[j].c && (i == j || (cs[i].c != cs[j].c && me[i].c != me[j].c));
    check(distinct, "every instance has its own component");

    /* interleaved: each Co-Simulation instance one step in turn; each ME instance its own states */
    bool ok = true;
    for (long s = 0; s < steps && ok; s++) {
        for (int k = 0; k < n && ok; k++) {
            ok = set1(&cs[k], VR_tau1, sin(1.3 * t[k] + k)) == fmi2OK && api.DoStep(cs[k].c, t[k], 0.01, fmi2True) == fmi2OK;
            t[k] += 0.01;
            double x[N_STATES] = {0.01 * k, 0.3 * k + 0.01 * (double)s, -0.1 * k, 0.02 * (double)s};
            double dx[N_STATES], ref[N_STATES];
            ok = ok && me_derivatives(&me[k], 0.0, x, dx);
            closed_form(&DEFAULTS, x, 0.0, 0.0, ref);
            for (int i = 0; i < N_STATES && ok; i++) ok = close_to(dx[i], ref[i], 1e-12, 1e-13);
        }
    }
    check(ok, "%ld interleaved steps of all instances; ME derivatives match the closed form", steps);

    /* each interleaved Co-Simulation run equals the same run alone, bit for bit */
    bool identical = true;
    for (int k = 0; k < n && identical; k++) {
        Fx solo;
        double ts = 0.0;
        bool fine = fx_open(&solo, fmi2CoSimulation, "solo") && set1(&solo, VR_q2, 0.2 + 0.05 * k) == fmi2OK &&
                    cs_start(&solo, 0.0, false, 0.0);
        for (long s = 0; s < steps && fine; s++) {
            fine = set1(&solo, VR_tau1, sin(1.3 * ts + k)) == fmi2OK && api.DoStep(solo.c, ts, 0.01, fmi2True) == fmi2OK;
            ts += 0.01;
        }
        double a[N_STATES], b[N_STATES];
        fine = fine && api.GetReal(solo.c, STATE_VR, N_STATES, a) == fmi2OK &&
               api.GetReal(cs[k].c, STATE_VR, N_STATES, b) == fmi2OK;
        identical = fine && memcmp(a, b, sizeof a) == 0;
        fx_close(&solo);
    }
    check(identical, "interleaved instances do not influence each other (bitwise equal to solo runs)");
    /* free in an order unlike creation */
    for (int k = 0; k < n; k += 2) fx_close(&cs[k]);
    for (int k = n - 1; k >= 0; k--) fx_close(&me[k]);
    for (int k = 1; k < n; k += 2) fx_close(&cs[k]);
    check(live() == 0, "every FMI allocation freed (%ld live)", live());
    free(cs);
    free(me);
    free(t);
}

/* ---- group: instantiate/free cycles ---- */

static void group_cycles(void) {
    const long cycles = quick ? 200 : 10000;
    long failures = 0, rss_warm = 0, rss_end = 0;
    const double start = now();
    for (long k = 0; k < cycles; k++) {
        Fx fx;
        const bool co = k % 2 == 0;
        if (!fx_open(&fx, co ? fmi2CoSimulation : fmi2ModelExchange, "cycle")) {
            failures++;
            continue;
        }
        double dx[N_STATES];
        bool ok = set1(&fx, VR_q2, 0.001 * (double)(k % 1000)) == fmi2OK;
        if (co) ok = ok && cs_start(&fx, 0.0, false, 0.0) && api.DoStep(fx.c, 0.0, 0.01, fmi2True) == fmi2OK;
        else ok = ok && me_start(&fx, 0.0) && api.GetDerivatives(fx.c, dx, N_STATES) == fmi2OK;
        /* every tenth instance also goes through fmi2Reset and a second run */
        if (k % 10 == 0) {
            ok = ok && api.Terminate(fx.c) == fmi2OK && api.Reset(fx.c) == fmi2OK;
            if (co) ok = ok && cs_start(&fx, 0.0, false, 0.0) && api.DoStep(fx.c, 0.0, 0.01, fmi2True) == fmi2OK;
            else ok = ok && me_start(&fx, 0.0);
        }
        failures += !ok;
        fx_close(&fx);
        if (k == cycles / 10) rss_warm = rss_kib();
    }
    rss_end = rss_kib();
    const double elapsed = now() - start;
    check(failures == 0, "%ld instantiate/initialize/step/free cycles: %ld failed", cycles, failures);
    check(live() == 0, "every FMI allocation freed after %ld cycles (%ld live)", cycles, live());
    printf("  cycles: %ld in %.2f s, RSS %ld KiB after %ld cycles, %ld KiB at the end\n", cycles, elapsed, rss_warm,
           cycles / 10, rss_end);
    if (!quick && !SANITIZED)
        check(rss_end - rss_warm <= 512, "RSS flat over the cycles: grew by %ld KiB", rss_end - rss_warm);
}

/* ---- group: every call in every state where FMI 2.0 forbids it ---- */

enum { ST_INSTANTIATED, ST_INIT, ST_EVENT, ST_CONTINUOUS, ST_STEP_COMPLETE, ST_TERMINATED, ST_ERROR, N_ST };
static const char *const STATE_NAMES[N_ST] = {"instantiated", "initializationMode", "eventMode",
                                              "continuousTimeMode", "stepComplete", "terminated", "error"};
#define B(s) (1u << (s))
#define ALL_STATES (B(N_ST) - 1u)
#define I_ B(ST_INSTANTIATED)
#define N_ B(ST_INIT)
#define E_ B(ST_EVENT)
#define C_ B(ST_CONTINUOUS)
#define S_ B(ST_STEP_COMPLETE)
#define T_ B(ST_TERMINATED)
#define X_ B(ST_ERROR)

enum { BOTH, ME, CS };

/* valid arguments for every call, so that only the state can make it fail */
static fmi2Status call_setup(Fx *f) { return api.SetupExperiment(f->c, fmi2False, 0.0, 0.0, fmi2False, 0.0); }
static fmi2Status call_enter_init(Fx *f) { return api.EnterInitializationMode(f->c); }
static fmi2Status call_exit_init(Fx *f) { return api.ExitInitializationMode(f->c); }
static fmi2Status call_terminate(Fx *f) { return api.Terminate(f->c); }
static fmi2Status call_get_real(Fx *f) {
    const fmi2ValueReference vr = VR_q1;
    double v;
    return api.GetReal(f->c, &vr, 1, &v);
}
static fmi2Status call_get_integer(Fx *f) {
    fmi2Integer v;
    return api.GetInteger(f->c, NULL, 0, &v);
}
static fmi2Status call_get_boolean(Fx *f) {
    fmi2Boolean v;
    return api.GetBoolean(f->c, NULL, 0, &v);
}
static fmi2Status call_get_string(Fx *f) {
    fmi2String v;
    return api.GetString(f->c, NULL, 0, &v);
}
static fmi2Status call_set_real(Fx *f) {
    const fmi2ValueReference vr = VR_tau1;
    const double v = 0.5;
    return api.SetReal(f->c, &vr, 1, &v);
}
static fmi2Status call_set_integer(Fx *f) {
    const fmi2Integer v = 0;
    return api.SetInteger(f->c, NULL, 0, &v);
}
static fmi2Status call_set_boolean(Fx *f) {
    const fmi2Boolean v = fmi2False;
    return api.SetBoolean(f->c, NULL, 0, &v);
}
static fmi2Status call_set_string(Fx *f) {
    const fmi2String v = "";
    return api.SetString(f->c, NULL, 0, &v);
}
static fmi2Status call_directional(Fx *f) {
    const fmi2ValueReference unknown = VR_der_qd1, known = VR_q2;
    const double seed = 1.0;
    double d;
    return api.GetDirectionalDerivative(f->c, &unknown, 1, &known, 1, &seed, &d);
}
static fmi2Status call_enter_event(Fx *f) { return api.EnterEventMode(f->c); }
static fmi2Status call_new_discrete(Fx *f) {
    fmi2EventInfo info;
    return api.NewDiscreteStates(f->c, &info);
}
static fmi2Status call_enter_continuous(Fx *f) { return api.EnterContinuousTimeMode(f->c); }
static fmi2Status call_completed(Fx *f) {
    fmi2Boolean a, b;
    return api.CompletedIntegratorStep(f->c, fmi2True, &a, &b);
}
static fmi2Status call_set_time(Fx *f) { return api.SetTime(f->c, 0.0); }
static fmi2Status call_set_states(Fx *f) {
    const double x[N_STATES] = {0.0, 0.1, 0.0, 0.0};
    return api.SetContinuousStates(f->c, x, N_STATES);
}
static fmi2Status call_derivatives(Fx *f) {
    double dx[N_STATES];
    return api.GetDerivatives(f->c, dx, N_STATES);
}
static fmi2Status call_indicators(Fx *f) { return api.GetEventIndicators(f->c, NULL, 0); }
static fmi2Status call_get_states(Fx *f) {
    double x[N_STATES];
    return api.GetContinuousStates(f->c, x, N_STATES);
}
static fmi2Status call_nominals(Fx *f) {
    double x[N_STATES];
    return api.GetNominalsOfContinuousStates(f->c, x, N_STATES);
}
static fmi2Status call_set_input_derivatives(Fx *f) {
    const fmi2ValueReference vr = VR_tau1;
    const fmi2Integer order = 1;
    const double v = 0.0;
    return api.SetRealInputDerivatives(f->c, &vr, 1, &order, &v);
}
static fmi2Status call_get_output_derivatives(Fx *f) {
    const fmi2ValueReference vr = VR_q1;
    const fmi2Integer order = 1;
    double v;
    return api.GetRealOutputDerivatives(f->c, &vr, 1, &order, &v);
}
static fmi2Status call_do_step(Fx *f) { return api.DoStep(f->c, 0.0, 0.01, fmi2True); }
static fmi2Status call_cancel_step(Fx *f) { return api.CancelStep(f->c); }
static fmi2Status call_get_status(Fx *f) {
    fmi2Status v;
    return api.GetStatus(f->c, fmi2DoStepStatus, &v);
}
static fmi2Status call_get_real_status(Fx *f) {
    double v;
    return api.GetRealStatus(f->c, fmi2LastSuccessfulTime, &v);
}
static fmi2Status call_get_integer_status(Fx *f) {
    fmi2Integer v;
    return api.GetIntegerStatus(f->c, fmi2DoStepStatus, &v);
}
static fmi2Status call_get_boolean_status(Fx *f) {
    fmi2Boolean v;
    return api.GetBooleanStatus(f->c, fmi2Terminated, &v);
}
static fmi2Status call_get_string_status(Fx *f) {
    fmi2String v;
    return api.GetStringStatus(f->c, fmi2PendingStatus, &v);
}

typedef struct {
    const char *name;
    int interface;
    unsigned allowed;     /* FMI 2.0 tables 3.2.3 and 4.2.4 */
    unsigned unsure;      /* states where the tables of FMI 2.0.x differ: not tested */
    fmi2Status (*call)(Fx *);
} Call;

/* fmi2SetDebugLogging, fmi2Reset, fmi2FreeInstance and the FMU-state functions are
 * allowed in every state and so missing here; fmi2GetDerivatives & co. in
 * initialization mode changed between FMI 2.0 revisions. */
static const Call CALLS[] = {
    {"fmi2SetupExperiment", BOTH, I_, 0, call_setup},
    {"fmi2EnterInitializationMode", BOTH, I_, 0, call_enter_init},
    {"fmi2ExitInitializationMode", BOTH, N_, 0, call_exit_init},
    {"fmi2Terminate", BOTH, E_ | C_ | S_, 0, call_terminate},
    {"fmi2GetReal", BOTH, N_ | E_ | C_ | S_ | T_ | X_, 0, call_get_real},
    {"fmi2GetInteger", BOTH, N_ | E_ | C_ | S_ | T_ | X_, 0, call_get_integer},
    {"fmi2GetBoolean", BOTH, N_ | E_ | C_ | S_ | T_ | X_, 0, call_get_boolean},
    {"fmi2GetString", BOTH, N_ | E_ | C_ | S_ | T_ | X_, 0, call_get_string},
    {"fmi2SetReal", BOTH, I_ | N_ | E_ | C_ | S_, 0, call_set_real},
    {"fmi2SetInteger", BOTH, I_ | N_ | E_ | S_, 0, call_set_integer},
    {"fmi2SetBoolean", BOTH, I_ | N_ | E_ | S_, 0, call_set_boolean},
    {"fmi2SetString", BOTH, I_ | N_ | E_ | S_, 0, call_set_string},
    {"fmi2GetDirectionalDerivative", BOTH, N_ | E_ | C_ | S_ | T_ | X_, 0, call_directional},
    {"fmi2EnterEventMode", ME, E_ | C_, 0, call_enter_event},
    {"fmi2NewDiscreteStates", ME, E_, 0, call_new_discrete},
    {"fmi2EnterContinuousTimeMode", ME, E_, 0, call_enter_continuous},
    {"fmi2CompletedIntegratorStep", ME, C_, 0, call_completed},
    {"fmi2SetTime", ME, E_ | C_, 0, call_set_time},
    {"fmi2SetContinuousStates", ME, C_, 0, call_set_states},
    {"fmi2GetDerivatives", ME, E_ | C_ | T_ | X_, N_, call_derivatives},
    {"fmi2GetEventIndicators", ME, E_ | C_ | T_ | X_, N_, call_indicators},
    {"fmi2GetContinuousStates", ME, E_ | C_ | T_ | X_, N_, call_get_states},
    {"fmi2GetNominalsOfContinuousStates", ME, I_ | E_ | C_ | T_ | X_, N_, call_nominals},
    {"fmi2SetRealInputDerivatives", CS, I_ | N_ | S_, 0, call_set_input_derivatives},
    {"fmi2GetRealOutputDerivatives", CS, S_ | T_ | X_, 0, call_get_output_derivatives},
    {"fmi2DoStep", CS, S_, 0, call_do_step},
    {"fmi2CancelStep", CS, 0, 0, call_cancel_step},
    {"fmi2GetStatus", CS, S_ | T_, 0, call_get_status},
    {"fmi2GetRealStatus", CS, S_ | T_, 0, call_get_real_status},
    {"fmi2GetIntegerStatus", CS, S_ | T_, 0, call_get_integer_status},
    {"fmi2GetBooleanStatus", CS, S_ | T_, 0, call_get_boolean_status},
    {"fmi2GetStringStatus", CS, S_ | T_, 0, call_get_string_status},
};

/* a fresh instance driven into state s; false when s does not exist for this interface */
static bool reach(Fx *fx, fmi2Type type, int s) {
    const bool me = type == fmi2ModelExchange;
    fx->c = NULL;
    if ((s == ST_EVENT || s == ST_CONTINUOUS) && !me) return false;
    if (s == ST_STEP_COMPLETE && me) return false;
    if (!fx_open(fx, type, "state")) return false;
    bool ok = true;
    if (s == ST_ERROR) {
        /* invalid parameters refused at initialization: the instance is in the error state */
        ok = set1(fx, VR_m1, -1.0) == fmi2OK && api.EnterInitializationMode(fx->c) == fmi2OK &&
             api.ExitInitializationMode(fx->c) == fmi2Error;
    } else if (s != ST_INSTANTIATED) {
        ok = api.EnterInitializationMode(fx->c) == fmi2OK;
        if (s != ST_INIT) ok = ok && api.ExitInitializationMode(fx->c) == fmi2OK;
        if (s == ST_CONTINUOUS) ok = ok && api.EnterContinuousTimeMode(fx->c) == fmi2OK;
        if (s == ST_TERMINATED) ok = ok && api.Terminate(fx->c) == fmi2OK;
    }
    log_clear(&fx->log);
    return ok;
}

static void group_states(void) {
    int refusals = 0, allowances = 0;
    for (int t = 0; t < 2; t++) {
        const fmi2Type type = t == 0 ? fmi2ModelExchange : fmi2CoSimulation;
        for (size_t k = 0; k < sizeof CALLS / sizeof CALLS[0]; k++) {
            const Call *call = &CALLS[k];
            const bool foreign = (call->interface == ME && type != fmi2ModelExchange) ||
                                 (call->interface == CS && type != fmi2CoSimulation);
            for (int s = 0; s < N_ST; s++) {
                Fx fx;
                if ((call->unsure & B(s)) && !foreign) continue;
                if (!reach(&fx, type, s)) {
                    if (fx.c) check(false, "cannot reach %s", STATE_NAMES[s]);
                    fx_close(&fx);
                    continue;
                }
                char what[160];
                snprintf(what, sizeof what, "%s %s in %s", type == fmi2ModelExchange ? "ME" : "CS", call->name,
                         STATE_NAMES[s]);
                if (foreign || !(call->allowed & B(s))) {
                    Snapshot before, after;
                    const bool saved = snapshot(&fx, &before);
                    REFUSED(&fx, call->call(&fx), call->name, what);
                    check(strstr(fx.log.all, foreign ? "not available" : "illegal call sequence") != NULL,
                          "%s: the message says why (log: \"%s\")", what, fx.log.all);
                    check(saved && snapshot(&fx, &after) && same_snapshot(&before, &after),
                          "%s: the refused call changed the instance", what);
                    refusals++;
                } else {
                    /* allowed: it may fail for its own reasons, never for the state */
                    const fmi2Status status = call->call(&fx);
                    check(status != fmi2Error || !strstr(fx.log.all, "illegal call sequence"),
                          "%s is allowed by FMI 2.0 but refused: %s", what, fx.log.all);
                    allowances++;
                }
                fx_close(&fx);
            }
        }
    }
    /* every function refuses a NULL instance without crashing */
    {
        fmi2FMUstate state = NULL;
        fmi2Status s = fmi2OK;
        double r = 0.0;
        size_t size = 0;
        fmi2Byte bytes[8];
        fmi2EventInfo info;
        fmi2Boolean b1, b2;
        fmi2Integer i1;
        fmi2String str;
        const fmi2ValueReference vr = 0;
        const fmi2Status results[] = {
            api.SetDebugLogging(NULL, fmi2True, 0, NULL), api.SetupExperiment(NULL, fmi2False, 0, 0, fmi2False, 0),
            api.EnterInitializationMode(NULL), api.ExitInitializationMode(NULL), api.Terminate(NULL),
            api.Reset(NULL), api.GetReal(NULL, &vr, 1, &r), api.GetInteger(NULL, &vr, 1, &i1),
            api.GetBoolean(NULL, &vr, 1, &b1), api.GetString(NULL, &vr, 1, &str), api.SetReal(NULL, &vr, 1, &r),
            api.SetInteger(NULL, &vr, 1, &i1), api.SetBoolean(NULL, &vr, 1, &b1), api.SetString(NULL, &vr, 1, &str),
            api.GetFMUstate(NULL, &state), api.SetFMUstate(NULL, state), api.FreeFMUstate(NULL, &state),
            api.SerializedFMUstateSize(NULL, state, &size), api.SerializeFMUstate(NULL, state, bytes, 8),
            api.DeSerializeFMUstate(NULL, bytes, 8, &state),
            api.GetDirectionalDerivative(NULL, &vr, 1, &vr, 1, &r, &r), api.EnterEventMode(NULL),
            api.NewDiscreteStates(NULL, &info), api.EnterContinuousTimeMode(NULL),
            api.CompletedIntegratorStep(NULL, fmi2True, &b1, &b2), api.SetTime(NULL, 0.0),
            api.SetContinuousStates(NULL, &r, 1), api.GetDerivatives(NULL, &r, 1), api.GetEventIndicators(NULL, &r, 1),
            api.GetContinuousStates(NULL, &r, 1), api.GetNominalsOfContinuousStates(NULL, &r, 1),
            api.SetRealInputDerivatives(NULL, &vr, 1, &i1, &r), api.GetRealOutputDerivatives(NULL, &vr, 1, &i1, &r),
            api.DoStep(NULL, 0.0, 0.01, fmi2True), api.CancelStep(NULL), api.GetStatus(NULL, fmi2DoStepStatus, &s),
            api.GetRealStatus(NULL, fmi2LastSuccessfulTime, &r), api.GetIntegerStatus(NULL, fmi2DoStepStatus, &i1),
            api.GetBooleanStatus(NULL, fmi2Terminated, &b1), api.GetStringStatus(NULL, fmi2PendingStatus, &str),
        };
        for (size_t k = 0; k < sizeof results / sizeof results[0]; k++)
            check(results[k] == fmi2Error, "NULL instance: call %zu returned %s", k, status_name(results[k]));
        api.FreeInstance(NULL);
        check(state == NULL, "NULL instance: no FMU state was created");
    }
    printf("  states: %d refused calls checked, %d allowed calls checked\n", refusals, allowances);
    check(live() == 0, "every FMI allocation freed (%ld live)", live());
}

/* ---- group: bad arguments ---- */

static void bad_instantiation(void) {
    Log log;
    const fmi2CallbackFunctions good = {logger, counting_calloc, counting_free, NULL, &log};
    const fmi2CallbackFunctions no_alloc = {logger, NULL, counting_free, NULL, &log};
    const fmi2CallbackFunctions no_free = {logger, counting_calloc, NULL, NULL, &log};
    const fmi2CallbackFunctions no_logger = {NULL, counting_calloc, counting_free, NULL, NULL};
    struct {
        const char *what, *name, *guid;
        int type;
        const fmi2CallbackFunctions *callbacks;
        bool logs;
    } cases[] = {
        {"NULL callbacks", "x", CARTPOLE_GUID, fmi2CoSimulation, NULL, false},
        {"NULL allocateMemory", "x", CARTPOLE_GUID, fmi2CoSimulation, &no_alloc, true},
        {"NULL freeMemory", "x", CARTPOLE_GUID, fmi2CoSimulation, &no_free, true},
        {"wrong GUID", "x", "{00000000-0000-0000-0000-000000000000}", fmi2CoSimulation, &good, true},
        {"NULL GUID", "x", NULL, fmi2ModelExchange, &good, true},
        {"empty GUID", "x", "", fmi2ModelExchange, &good, true},
        {"NULL instanceName", NULL, CARTPOLE_GUID, fmi2ModelExchange, &good, true},
        {"empty instanceName", "", CARTPOLE_GUID, fmi2ModelExchange, &good, true},
        {"fmuType 7", "x", CARTPOLE_GUID, 7, &good, true},
        {"fmuType -1", "x", CARTPOLE_GUID, -1, &good, true},
        {"wrong GUID, no logger", "x", "{bad}", fmi2CoSimulation, &no_logger, false},
    };
    for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
        log_clear(&log);
        fmi2Component c = api.Instantiate(cases[k].name, (fmi2Type)cases[k].type, cases[k].guid, NULL,
                                          cases[k].callbacks, fmi2False, fmi2True);
        check(c == NULL, "fmi2Instantiate with %s returned an instance", cases[k].what);
        if (cases[k].logs)
            check(log.errors == 1 && strstr(log.last, "fmi2Instantiate"), "fmi2Instantiate with %s: log \"%s\"",
                  cases[k].what, log.all);
        if (c) api.FreeInstance(c);
    }
    /* a long instance name and a NULL resource location are fine */
    char name[4096];
    memset(name, 'n', sizeof name - 1);
    name[sizeof name - 1] = '\0';
    log_clear(&log);
    fmi2Component c = api.Instantiate(name, fmi2CoSimulation, CARTPOLE_GUID, NULL, &good, fmi2True, fmi2True);
    check(c != NULL, "a 4095-character instance name");
    if (c) {
        const fmi2ValueReference bad = 12345;
        double v;
        log_clear(&log);
        check(api.GetReal(c, &bad, 1, &v) == fmi2Error && strstr(log.last, "fmi2GetReal"),
              "a long name does not break the messages");
        api.FreeInstance(c);
    }
    /* an instance without a logger refuses bad calls just the same */
    c = api.Instantiate("quiet", fmi2CoSimulation, CARTPOLE_GUID, NULL, &no_logger, fmi2False, fmi2True);
    if (check(c != NULL, "instantiate without a logger")) {
        const fmi2ValueReference bad = 12345;
        double v;
        check(api.GetReal(c, &bad, 1, &v) == fmi2Error, "bad vr without a logger");
        check(api.DoStep(c, 0.0, 0.01, fmi2True) == fmi2Error, "doStep before initialization without a logger");
        api.FreeInstance(c);
    }
}

static void bad_values(void) {
    Fx fx;
    if (!check(fx_open(&fx, fmi2CoSimulation, "values"), "instantiate")) return;
    const fmi2ValueReference q1 = VR_q1, unknown[] = {N_REAL, 1000, UINT_MAX};
    double v = 1.0, two[2];
    const fmi2String categories[] = {"logNoSuchCategory"}, null_category[] = {NULL};

    REFUSED(&fx, api.SetDebugLogging(fx.c, fmi2True, 1, categories), "fmi2SetDebugLogging", "unknown category");
    REFUSED(&fx, api.SetDebugLogging(fx.c, fmi2True, 2, NULL), "fmi2SetDebugLogging", "NULL categories");
    REFUSED(&fx, api.SetDebugLogging(fx.c, fmi2True, 1, null_category), "fmi2SetDebugLogging", "a NULL category");

    REFUSED(&fx, api.SetupExperiment(fx.c, fmi2False, 0, NAN, fmi2False, 0), "fmi2SetupExperiment", "startTime NaN");
    REFUSED(&fx, api.SetupExperiment(fx.c, fmi2False, 0, INFINITY, fmi2False, 0), "fmi2SetupExperiment",
            "startTime inf");
    REFUSED(&fx, api.SetupExperiment(fx.c, fmi2False, 0, 1.0, fmi2True, 0.5), "fmi2SetupExperiment",
            "stopTime < startTime");
    REFUSED(&fx, api.SetupExperiment(fx.c, fmi2False, 0, 0.0, fmi2True, NAN), "fmi2SetupExperiment", "stopTime NaN");
    const double tolerances[] = {0.0, -1e-6, 1.0, 2.0, NAN, INFINITY, -INFINITY};
    for (size_t k = 0; k < sizeof tolerances / sizeof tolerances[0]; k++) {
        char what[64];
        snprintf(what, sizeof what, "tolerance %g", tolerances[k]);
        REFUSED(&fx, api.SetupExperiment(fx.c, fmi2True, tolerances[k], 0.0, fmi2False, 0), "fmi2SetupExperiment",
                what);
    }
    OK(api.SetupExperiment(fx.c, fmi2False, NAN, 0.0, fmi2False, NAN), "an undefined tolerance and stopTime are ignored");

    /* value references and NULL arrays (in initialization mode, where getting is allowed) */
    OK(api.EnterInitializationMode(fx.c), "fmi2EnterInitializationMode");
    for (size_t k = 0; k < 3; k++) {
        char what[64];
        snprintf(what, sizeof what, "unknown vr %u", unknown[k]);
        REFUSED(&fx, api.GetReal(fx.c, &unknown[k], 1, &v), "fmi2GetReal", what);
        REFUSED(&fx, api.SetReal(fx.c, &unknown[k], 1, &v), "fmi2SetReal", what);
        check(strstr(fx.log.all, "value reference") != NULL, "%s: the message names the value reference", what);
    }
    REFUSED(&fx, api.GetReal(fx.c, NULL, 1, &v), "fmi2GetReal", "NULL vr");
    REFUSED(&fx, api.GetReal(fx.c, &q1, 1, NULL), "fmi2GetReal", "NULL value");
    REFUSED(&fx, api.SetReal(fx.c, NULL, 1, &v), "fmi2SetReal", "NULL vr");
    REFUSED(&fx, api.SetReal(fx.c, &q1, 1, NULL), "fmi2SetReal", "NULL value");
    check(api.GetReal(fx.c, NULL, 0, NULL) == fmi2OK, "nvr = 0 with NULL arrays is fine");
    {
        /* one bad reference among good ones: nothing is written */
        const fmi2ValueReference mixed[2] = {VR_q1, 4242};
        const double values[2] = {5.0, 6.0};
        two[0] = two[1] = -7.0;
        REFUSED(&fx, api.SetReal(fx.c, mixed, 2, values), "fmi2SetReal", "good and unknown vr");
        check(get1(&fx, VR_q1) == 0.0, "a refused fmi2SetReal writes nothing");
        REFUSED(&fx, api.GetReal(fx.c, mixed, 2, two), "fmi2GetReal", "good and unknown vr");
        check(two[0] == -7.0 && two[1] == -7.0, "a refused fmi2GetReal writes nothing");
    }
    const double non_finite[] = {NAN, INFINITY, -INFINITY};
    const fmi2ValueReference must_be_finite[] = {VR_tau1, VR_tau2, VR_q1, VR_q2, VR_qd1, VR_qd2};
    for (size_t i = 0; i < sizeof must_be_finite / sizeof must_be_finite[0]; i++) {
        for (size_t k = 0; k < 3; k++) {
            char what[64];
            snprintf(what, sizeof what, "vr %u = %g", must_be_finite[i], non_finite[k]);
            REFUSED(&fx, api.SetReal(fx.c, &must_be_finite[i], 1, &non_finite[k]), "fmi2SetReal", what);
        }
    }
    const fmi2ValueReference calculated[] = {VR_der_q1, VR_der_qd2, VR_E, VR_tip_x, VR_tip_y};
    for (size_t i = 0; i < sizeof calculated / sizeof calculated[0]; i++)
        REFUSED(&fx, api.SetReal(fx.c, &calculated[i], 1, &v), "fmi2SetReal", "a calculated variable");
    {
        /* Integer vr 0 is the Enumeration `integrator`, the only Integer-typed variable */
        const fmi2ValueReference zero = 0, first_unknown_integer = VR_integrator + 1;
        const fmi2Integer i = 1;
        const fmi2Boolean b = fmi2True;
        const fmi2String s = "x";
        fmi2Integer io;
        fmi2Boolean bo;
        fmi2String so;
        REFUSED(&fx, api.SetInteger(fx.c, &first_unknown_integer, 1, &i), "fmi2SetInteger", "unknown Integer vr");
        REFUSED(&fx, api.SetBoolean(fx.c, &zero, 1, &b), "fmi2SetBoolean", "no Boolean variables");
        REFUSED(&fx, api.SetString(fx.c, &zero, 1, &s), "fmi2SetString", "no String variables");
        REFUSED(&fx, api.GetInteger(fx.c, &first_unknown_integer, 1, &io), "fmi2GetInteger", "unknown Integer vr");
        REFUSED(&fx, api.GetBoolean(fx.c, &zero, 1, &bo), "fmi2GetBoolean", "no Boolean variables");
        REFUSED(&fx, api.GetString(fx.c, &zero, 1, &so), "fmi2GetString", "no String variables");
        REFUSED(&fx, api.SetString(fx.c, NULL, 1, &s), "fmi2SetString", "NULL vr");
    }
    OK(api.ExitInitializationMode(fx.c), "fmi2ExitInitializationMode");
    {
        const fmi2ValueReference m1 = VR_m1;
        const double two_kg = 2.0;
        REFUSED(&fx, api.SetReal(fx.c, &m1, 1, &two_kg), "fmi2SetReal", "a fixed parameter after initialization");
    }

    /* directional derivatives */
    {
        const fmi2ValueReference unknown_ok = VR_der_qd1, known_ok = VR_q2, known_param = VR_m1, bad = 777;
        const double seed = 1.0, seed_nan = NAN, seed_inf = INFINITY;
        double d = 0.0;
        REFUSED(&fx, api.GetDirectionalDerivative(fx.c, &bad, 1, &known_ok, 1, &seed, &d),
                "fmi2GetDirectionalDerivative", "unknown vr of an unknown");
        REFUSED(&fx, api.GetDirectionalDerivative(fx.c, &unknown_ok, 1, &bad, 1, &seed, &d),
                "fmi2GetDirectionalDerivative", "unknown vr of a known");
        REFUSED(&fx, api.GetDirectionalDerivative(fx.c, &unknown_ok, 1, &known_param, 1, &seed, &d),
                "fmi2GetDirectionalDerivative", "a parameter as a known");
        REFUSED(&fx, api.GetDirectionalDerivative(fx.c, &unknown_ok, 1, &known_ok, 1, &seed_nan, &d),
                "fmi2GetDirectionalDerivative", "NaN seed");
        REFUSED(&fx, api.GetDirectionalDerivative(fx.c, &unknown_ok, 1, &known_ok, 1, &seed_inf, &d),
                "fmi2GetDirectionalDerivative", "inf seed");
        REFUSED(&fx, api.GetDirectionalDerivative(fx.c, &unknown_ok, 1, &known_ok, 1, NULL, &d),
                "fmi2GetDirectionalDerivative", "NULL dvKnown");
        REFUSED(&fx, api.GetDirectionalDerivative(fx.c, &unknown_ok, 1, &known_ok, 1, &seed, NULL),
                "fmi2GetDirectionalDerivative", "NULL dvUnknown");
        REFUSED(&fx, api.GetDirectionalDerivative(fx.c, NULL, 1, &known_ok, 1, &seed, &d),
                "fmi2GetDirectionalDerivative", "NULL vUnknown_ref");
        OK(api.GetDirectionalDerivative(fx.c, &unknown_ok, 1, &known_ok, 1, &seed, &d), "a valid directional derivative");
    }

    /* Co-Simulation steps */
    REFUSED(&fx, api.DoStep(fx.c, 0.0, 0.0, fmi2True), "fmi2DoStep", "h = 0");
    REFUSED(&fx, api.DoStep(fx.c, 0.0, -0.01, fmi2True), "fmi2DoStep", "h < 0");
    REFUSED(&fx, api.DoStep(fx.c, 0.0, -0.0, fmi2True), "fmi2DoStep", "h = -0");
    REFUSED(&fx, api.DoStep(fx.c, 0.0, NAN, fmi2True), "fmi2DoStep", "h NaN");
    REFUSED(&fx, api.DoStep(fx.c, 0.0, INFINITY, fmi2True), "fmi2DoStep", "h inf");
    REFUSED(&fx, api.DoStep(fx.c, 0.0, -INFINITY, fmi2True), "fmi2DoStep", "h -inf");
    REFUSED(&fx, api.DoStep(fx.c, 0.1, 0.01, fmi2True), "fmi2DoStep", "communication point ahead");
    REFUSED(&fx, api.DoStep(fx.c, -0.1, 0.01, fmi2True), "fmi2DoStep", "communication point behind");
    REFUSED(&fx, api.DoStep(fx.c, NAN, 0.01, fmi2True), "fmi2DoStep", "communication point NaN");
    OK(api.DoStep(fx.c, 0.0, 0.01, fmi2True), "a good step after refused ones");
    REFUSED(&fx, api.DoStep(fx.c, 0.0, 0.01, fmi2True), "fmi2DoStep", "the same communication point twice");
    OK(api.DoStep(fx.c, 0.01, 0.01, fmi2True), "the next step");
    {
        double d;
        fmi2Status st;
        fmi2Integer i;
        fmi2Boolean b;
        fmi2String s;
        const fmi2ValueReference vr = VR_tau1;
        const fmi2Integer order = 1;
        REFUSED(&fx, api.GetRealStatus(fx.c, fmi2LastSuccessfulTime, NULL), "fmi2GetRealStatus", "NULL value");
        REFUSED(&fx, api.GetRealStatus(fx.c, fmi2DoStepStatus, &d), "fmi2GetRealStatus", "not a Real status");
        REFUSED(&fx, api.GetBooleanStatus(fx.c, fmi2Terminated, NULL), "fmi2GetBooleanStatus", "NULL value");
        REFUSED(&fx, api.GetBooleanStatus(fx.c, fmi2DoStepStatus, &b), "fmi2GetBooleanStatus", "not a Boolean status");
        REFUSED(&fx, api.GetStatus(fx.c, fmi2DoStepStatus, &st), "fmi2GetStatus", "nothing runs asynchronously");
        REFUSED(&fx, api.GetIntegerStatus(fx.c, fmi2DoStepStatus, &i), "fmi2GetIntegerStatus", "no Integer status");
        REFUSED(&fx, api.GetStringStatus(fx.c, fmi2PendingStatus, &s), "fmi2GetStringStatus", "no String status");
        REFUSED(&fx, api.CancelStep(fx.c), "fmi2CancelStep", "no step to cancel");
        REFUSED(&fx, api.SetRealInputDerivatives(fx.c, &vr, 1, &order, &d), "fmi2SetRealInputDerivatives",
                "canInterpolateInputs is false");
        REFUSED(&fx, api.GetRealOutputDerivatives(fx.c, &vr, 1, &order, &d), "fmi2GetRealOutputDerivatives",
                "maxOutputDerivativeOrder is 0");
        REFUSED(&fx, api.EnterEventMode(fx.c), "fmi2EnterEventMode", "ME call on a CS instance");
    }
    check(fabs(get1(&fx, VR_q2) - 0.1) < 0.01, "still a sound instance after every refusal");
    fx_close(&fx);
}

static void bad_model_exchange(void) {
    Fx fx;
    if (!check(fx_open(&fx, fmi2ModelExchange, "me-values"), "instantiate")) return;
    check(me_start(&fx, 0.0), "to continuous-time mode");
    double x[N_STATES + 1] = {0.0, 0.1, 0.0, 0.0, 0.0}, dx[N_STATES + 1];
    fmi2EventInfo *no_info = NULL;
    REFUSED(&fx, api.SetContinuousStates(fx.c, x, 3), "fmi2SetContinuousStates", "nx = 3");
    REFUSED(&fx, api.SetContinuousStates(fx.c, x, 5), "fmi2SetContinuousStates", "nx = 5");
    REFUSED(&fx, api.SetContinuousStates(fx.c, NULL, 4), "fmi2SetContinuousStates", "NULL x");
    for (int i = 0; i < N_STATES; i++) {
        const double bad[] = {NAN, INFINITY, -INFINITY};
        for (int k = 0; k < 3; k++) {
            double y[N_STATES] = {0.0, 0.1, 0.0, 0.0};
            y[i] = bad[k];
            char what[64];
            snprintf(what, sizeof what, "state %d = %g", i, bad[k]);
            REFUSED(&fx, api.SetContinuousStates(fx.c, y, N_STATES), "fmi2SetContinuousStates", what);
        }
    }
    REFUSED(&fx, api.GetDerivatives(fx.c, dx, 3), "fmi2GetDerivatives", "nx = 3");
    REFUSED(&fx, api.GetDerivatives(fx.c, NULL, 4), "fmi2GetDerivatives", "NULL derivatives");
    REFUSED(&fx, api.GetContinuousStates(fx.c, x, 2), "fmi2GetContinuousStates", "nx = 2");
    REFUSED(&fx, api.GetContinuousStates(fx.c, NULL, 4), "fmi2GetContinuousStates", "NULL x");
    REFUSED(&fx, api.GetNominalsOfContinuousStates(fx.c, x, 0), "fmi2GetNominalsOfContinuousStates", "nx = 0");
    REFUSED(&fx, api.GetEventIndicators(fx.c, dx, 1), "fmi2GetEventIndicators", "ni = 1");
    OK(api.GetEventIndicators(fx.c, NULL, 0), "ni = 0");
    REFUSED(&fx, api.SetTime(fx.c, NAN), "fmi2SetTime", "time NaN");
    REFUSED(&fx, api.SetTime(fx.c, INFINITY), "fmi2SetTime", "time inf");
    REFUSED(&fx, api.CompletedIntegratorStep(fx.c, fmi2True, NULL, NULL), "fmi2CompletedIntegratorStep", "NULL flags");
    REFUSED(&fx, api.DoStep(fx.c, 0.0, 0.01, fmi2True), "fmi2DoStep", "CS call on an ME instance");
    OK(api.GetDerivatives(fx.c, dx, N_STATES), "derivatives after refused calls");
    OK(api.EnterEventMode(fx.c), "fmi2EnterEventMode");
    REFUSED(&fx, api.NewDiscreteStates(fx.c, no_info), "fmi2NewDiscreteStates", "NULL eventInfo");
    OK(api.EnterContinuousTimeMode(fx.c), "back to continuous-time mode");

    /* huge but finite states overflow the model: an error naming the call, then the error state */
    {
        const double huge[N_STATES] = {0.0, 0.1, 0.0, 1e300};   /* qd2^2 overflows qdd */
        OK(api.SetContinuousStates(fx.c, huge, N_STATES), "huge states are finite: accepted");
        REFUSED(&fx, api.GetDerivatives(fx.c, dx, N_STATES), "fmi2GetDerivatives", "overflowing states");
        check(strstr(fx.log.all, "not finite") != NULL, "the message says the result is not finite");
        REFUSED(&fx, api.SetTime(fx.c, 0.0), "fmi2SetTime", "in the error state");
        OK(api.Reset(fx.c), "fmi2Reset from the error state");
        check(me_start(&fx, 0.0), "a normal start after the reset");
        OK(api.GetDerivatives(fx.c, dx, N_STATES), "derivatives after the reset");
    }
    fx_close(&fx);
}

static void bad_parameters(void) {
    struct {
        fmi2ValueReference vr;
        const char *name;
        double value;
    } cases[] = {
        {VR_m1, "m1", 0.0},      {VR_m1, "m1", -1.0},      {VR_m1, "m1", NAN},    {VR_m1, "m1", INFINITY},
        {VR_m_rod, "m_rod", -1.0}, {VR_m2, "m2", -0.5},    {VR_m2, "m2", NAN},    {VR_l, "l", 0.0},
        {VR_l, "l", -0.5},       {VR_l, "l", -INFINITY},   {VR_g, "g", NAN},      {VR_g, "g", INFINITY},
        {VR_fp, "fp", -0.1},     {VR_fp, "fp", NAN},       {VR_fa, "fa", -1e-9},  {VR_fa, "fa", INFINITY},
        {VR_rtol, "rtol", 0.0},  {VR_rtol, "rtol", 1.0},   {VR_rtol, "rtol", -1}, {VR_rtol, "rtol", NAN},
    };
    for (int t = 0; t < 2; t++) {
        for (size_t k = 0; k < sizeof cases / sizeof cases[0]; k++) {
            Fx fx;
            if (!fx_open(&fx, t == 0 ? fmi2ModelExchange : fmi2CoSimulation, "params")) continue;
            char what[96];
            snprintf(what, sizeof what, "%s %s = %g", t == 0 ? "ME" : "CS", cases[k].name, cases[k].value);
            check(set1(&fx, cases[k].vr, cases[k].value) == fmi2OK, "%s: parameters are judged at initialization",
                  what);
            OK(api.EnterInitializationMode(fx.c), "fmi2EnterInitializationMode");
            REFUSED(&fx, api.ExitInitializationMode(fx.c), "fmi2ExitInitializationMode", what);
            char needle[32];
            snprintf(needle, sizeof needle, "parameter %s ", cases[k].name);
            check(strstr(fx.log.all, needle) != NULL, "%s: the message names the parameter (log: \"%s\")", what,
                  fx.log.all);
            /* the error state: no simulation, but fmi2Reset recovers */
            if (t == 1) REFUSED(&fx, api.DoStep(fx.c, 0.0, 0.01, fmi2True), "fmi2DoStep", "after a refused initialization");
            else REFUSED(&fx, api.EnterContinuousTimeMode(fx.c), "fmi2EnterContinuousTimeMode", "after a refused initialization");
            check(api.Reset(fx.c) == fmi2OK && (t == 0 ? me_start(&fx, 0.0) : cs_start(&fx, 0.0, false, 0.0)),
                  "%s: fmi2Reset and a normal initialization", what);
            fx_close(&fx);
        }
    }
    /* several invalid parameters at once: every one is named */
    Fx fx;
    if (fx_open(&fx, fmi2CoSimulation, "several")) {
        check(set1(&fx, VR_m1, 0.0) == fmi2OK && set1(&fx, VR_l, -1.0) == fmi2OK && set1(&fx, VR_fa, NAN) == fmi2OK,
              "set three invalid parameters");
        OK(api.EnterInitializationMode(fx.c), "fmi2EnterInitializationMode");
        REFUSED(&fx, api.ExitInitializationMode(fx.c), "fmi2ExitInitializationMode", "three invalid parameters");
        check(strstr(fx.log.all, "parameter m1 ") && strstr(fx.log.all, "parameter l ") &&
                  strstr(fx.log.all, "parameter fa "),
              "every invalid parameter is named (log: \"%s\")", fx.log.all);
        fx_close(&fx);
    }
}

static void bad_steps(void) {
    Fx fx;
    /* past stopTime */
    if (fx_open(&fx, fmi2CoSimulation, "stop")) {
        check(cs_start(&fx, 0.0, true, 1.0), "start with stopTime = 1");
        OK(api.DoStep(fx.c, 0.0, 0.5, fmi2True), "step to 0.5");
        REFUSED(&fx, api.DoStep(fx.c, 0.5, 0.6, fmi2True), "fmi2DoStep", "a step past stopTime");
        check(strstr(fx.log.all, "stopTime") != NULL, "the message names stopTime");
        OK(api.DoStep(fx.c, 0.5, 0.5, fmi2True), "the step up to stopTime");
        REFUSED(&fx, api.DoStep(fx.c, 1.0, 0.01, fmi2True), "fmi2DoStep", "a step after stopTime");
        fx_close(&fx);
    }
    /* a start time other than 0 */
    if (fx_open(&fx, fmi2CoSimulation, "start")) {
        check(cs_start(&fx, 100.0, true, 101.0), "start at t = 100");
        REFUSED(&fx, api.DoStep(fx.c, 0.0, 0.5, fmi2True), "fmi2DoStep", "communication point 0 after startTime 100");
        OK(api.DoStep(fx.c, 100.0, 0.5, fmi2True), "step from the start time");
        fx_close(&fx);
    }
    /* absurd tolerances: the integrator fails, the step is an error, the instance is in the error state */
    const struct {
        const char *what;
        bool by_setup;
        double tolerance;
    } absurd[] = {{"tolerance 1e-300 in fmi2SetupExperiment", true, 1e-300},
                  {"rtol parameter 1e-300", false, 1e-300},
                  {"tolerance 4e-324 (denormal) in fmi2SetupExperiment", true, 4.9406564584124654e-324}};
    for (size_t k = 0; k < sizeof absurd / sizeof absurd[0]; k++) {
        if (!fx_open(&fx, fmi2CoSimulation, "absurd")) continue;
        bool ok = absurd[k].by_setup
                      ? api.SetupExperiment(fx.c, fmi2True, absurd[k].tolerance, 0.0, fmi2False, 0.0) == fmi2OK
                      : set1(&fx, VR_rtol, absurd[k].tolerance) == fmi2OK &&
                            api.SetupExperiment(fx.c, fmi2False, 0.0, 0.0, fmi2False, 0.0) == fmi2OK;
        ok = ok && api.EnterInitializationMode(fx.c) == fmi2OK && api.ExitInitializationMode(fx.c) == fmi2OK;
        check(ok, "%s: accepted at initialization (it lies in (0, 1))", absurd[k].what);
        REFUSED(&fx, api.DoStep(fx.c, 0.0, 0.01, fmi2True), "fmi2DoStep", absurd[k].what);
        check(strstr(fx.log.all, "too much accuracy requested") != NULL, "%s: the message says why (log: \"%s\")",
              absurd[k].what, fx.log.all);
        check(get1(&fx, VR_q2) == 0.1, "%s: the states stay at the start of the failed step", absurd[k].what);
        REFUSED(&fx, api.DoStep(fx.c, 0.0, 0.01, fmi2True), "fmi2DoStep", "in the error state");
        check(strstr(fx.log.all, "error state") != NULL, "the message names the error state");
        check(api.Reset(fx.c) == fmi2OK && cs_start(&fx, 0.0, false, 0.0) &&
                  api.DoStep(fx.c, 0.0, 0.01, fmi2True) == fmi2OK,
              "%s: fmi2Reset recovers", absurd[k].what);
        fx_close(&fx);
    }
    /* an input so large that the states overflow within the step */
    if (fx_open(&fx, fmi2CoSimulation, "overflow")) {
        check(set1(&fx, VR_tau1, 1e300) == fmi2OK && cs_start(&fx, 0.0, false, 0.0), "tau1 = 1e300");
        REFUSED(&fx, api.DoStep(fx.c, 0.0, 1.0, fmi2True), "fmi2DoStep", "tau1 = 1e300");
        fx_close(&fx);
    }
    /* a step so long that the integrator's limit of internal steps ends it: an error in bounded time */
    if (!quick && fx_open(&fx, fmi2CoSimulation, "long")) {
        check(set1(&fx, VR_rtol, 1e-6) == fmi2OK && cs_start(&fx, 0.0, false, 0.0), "start");
        const double t0 = now();
        REFUSED(&fx, api.DoStep(fx.c, 0.0, 1e7, fmi2True), "fmi2DoStep", "h = 1e7 s");
        printf("  inputs: a doStep of 1e7 s failed after %.2f s: %s\n", now() - t0, fx.log.last);
        check(get1(&fx, VR_q2) == 0.1, "the states stay at the start of the failed step");
        fx_close(&fx);
    }
    /* regression: a step whose end overflows (t + h = inf) or rounds to t went to CVODE, which
     * failed on it ("the mass matrix is not positive definite at q2 = -nan", "tout too close to
     * t0") and left the instance in the error state; such a step is now refused as an argument */
    const struct {
        double t, h;
        const char *what;
    } ends[] = {{DBL_MAX, DBL_MAX, "t + h overflows"}, {1e300, DBL_MAX, "t + h = inf"},
                {100.0, 1e-20, "t + h rounds to t"}, {1e20, 1.0, "t + h rounds to t at t = 1e20"}};
    for (size_t k = 0; k < sizeof ends / sizeof ends[0]; k++) {
        if (!fx_open(&fx, fmi2CoSimulation, "end of step")) continue;
        check(cs_start(&fx, ends[k].t, false, 0.0), "start at t = %g", ends[k].t);
        REFUSED(&fx, api.DoStep(fx.c, ends[k].t, ends[k].h, fmi2True), "fmi2DoStep", ends[k].what);
        check(strstr(fx.log.all, "not a later finite time") != NULL, "%s: the message says why (log: \"%s\")",
              ends[k].what, fx.log.all);
        double last = NAN;
        check(api.GetRealStatus(fx.c, fmi2LastSuccessfulTime, &last) == fmi2OK && last == ends[k].t,
              "%s: not the error state, the time unchanged (last successful time %g)", ends[k].what, last);
        check(ends[k].t > 1e3 || api.DoStep(fx.c, ends[k].t, 0.01, fmi2True) == fmi2OK, "%s: a proper step afterwards",
              ends[k].what);
        fx_close(&fx);
    }
    /* steps so small or so long that they test the integrator's limits */
    if (fx_open(&fx, fmi2CoSimulation, "tiny")) {
        check(cs_start(&fx, 0.0, false, 0.0), "start");
        const fmi2Status st = api.DoStep(fx.c, 0.0, 1e-300, fmi2True);
        check(st == fmi2OK || (st == fmi2Error && fx.log.errors > 0 && strstr(fx.log.all, "fmi2DoStep")),
              "h = 1e-300: done or refused with a message, %s", status_name(st));
        fx_close(&fx);
    }
}

/* the CRC-32 of the FMU state format (fmu_state.h), to craft states that pass the checksum */
static uint32_t crc32(const unsigned char *bytes, size_t n) {
    uint32_t crc = 0xFFFFFFFFu;
    for (size_t i = 0; i < n; i++) {
        crc ^= bytes[i];
        for (int k = 0; k < 8; k++) crc = (crc >> 1) ^ (0xEDB88320u & (0u - (crc & 1u)));
    }
    return ~crc;
}

/* a copy of a serialized state with the double at `offset` replaced, checksum repaired */
static void crafted_state(const unsigned char *bytes, size_t size, size_t offset, double value, unsigned char *out) {
    memcpy(out, bytes, size);
    uint64_t bits;
    memcpy(&bits, &value, sizeof bits);
    for (int k = 0; k < 8; k++) out[offset + (size_t)k] = (unsigned char)(bits >> (8 * k));
    const uint32_t crc = crc32(out, size - 4);
    for (int k = 0; k < 4; k++) out[size - 4 + (size_t)k] = (unsigned char)(crc >> (8 * k));
}

/* byte offsets in the format of fmu_state.h: the five times, then the Real values by vr */
#define STATE_HEADER (8 + 4 + 4 + 2 + sizeof "CartPole" - 1 + 2 + sizeof CARTPOLE_GUID - 1)
#define STATE_TIME(k) (STATE_HEADER + 12 + 8 * (size_t)(k))
#define STATE_REAL(vr) (STATE_HEADER + 12 + 40 + 4 + 8 * (size_t)(vr))

static void bad_fmu_states(void) {
    Fx fx, other;
    if (!fx_open(&fx, fmi2CoSimulation, "fmustate") || !fx_open(&other, fmi2ModelExchange, "other")) {
        check(false, "instantiate");
        fx_close(&fx);
        return;
    }
    check(cs_start(&fx, 0.0, false, 0.0) && api.DoStep(fx.c, 0.0, 0.1, fmi2True) == fmi2OK, "start and one step");
    fmi2FMUstate state = NULL, copy = NULL;
    size_t size = 0;
    unsigned char bytes[1024];
    OK(api.GetFMUstate(fx.c, &state), "fmi2GetFMUstate");
    OK(api.SerializedFMUstateSize(fx.c, state, &size), "fmi2SerializedFMUstateSize");
    check(size > 16 && size <= sizeof bytes, "serialized size %zu", size);
    OK(api.SerializeFMUstate(fx.c, state, (fmi2Byte *)bytes, size), "fmi2SerializeFMUstate");

    REFUSED(&fx, api.GetFMUstate(fx.c, NULL), "fmi2GetFMUstate", "NULL FMUstate");
    REFUSED(&fx, api.SetFMUstate(fx.c, NULL), "fmi2SetFMUstate", "NULL FMUstate");
    REFUSED(&fx, api.FreeFMUstate(fx.c, NULL), "fmi2FreeFMUstate", "NULL FMUstate");
    REFUSED(&fx, api.SerializedFMUstateSize(fx.c, NULL, &size), "fmi2SerializedFMUstateSize", "NULL FMUstate");
    REFUSED(&fx, api.SerializedFMUstateSize(fx.c, state, NULL), "fmi2SerializedFMUstateSize", "NULL size");
    REFUSED(&fx, api.SerializeFMUstate(fx.c, state, (fmi2Byte *)bytes, size - 1), "fmi2SerializeFMUstate",
            "buffer one byte short");
    REFUSED(&fx, api.SerializeFMUstate(fx.c, state, NULL, size), "fmi2SerializeFMUstate", "NULL buffer");
    REFUSED(&fx, api.SerializeFMUstate(fx.c, NULL, (fmi2Byte *)bytes, size), "fmi2SerializeFMUstate", "NULL FMUstate");
    REFUSED(&fx, api.DeSerializeFMUstate(fx.c, NULL, size, &copy), "fmi2DeSerializeFMUstate", "NULL bytes");
    REFUSED(&fx, api.DeSerializeFMUstate(fx.c, (fmi2Byte *)bytes, size, NULL), "fmi2DeSerializeFMUstate",
            "NULL FMUstate");
    REFUSED(&fx, api.DeSerializeFMUstate(fx.c, (fmi2Byte *)bytes, 0, &copy), "fmi2DeSerializeFMUstate", "size 0");
    REFUSED(&fx, api.DeSerializeFMUstate(fx.c, (fmi2Byte *)bytes, size - 1, &copy), "fmi2DeSerializeFMUstate",
            "truncated");
    REFUSED(&fx, api.DeSerializeFMUstate(fx.c, (fmi2Byte *)bytes, size + 1, &copy), "fmi2DeSerializeFMUstate",
            "one byte too many");
    /* every single corrupted byte is caught */
    bool all_caught = true;
    for (size_t i = 0; i < size; i++) {
        unsigned char corrupt[1024];
        memcpy(corrupt, bytes, size);
        corrupt[i] ^= 0x5A;
        log_clear(&fx.log);
        all_caught = all_caught && api.DeSerializeFMUstate(fx.c, (fmi2Byte *)corrupt, size, &copy) == fmi2Error &&
                     fx.log.errors > 0 && strstr(fx.log.last, "fmi2DeSerializeFMUstate");
    }
    check(all_caught && copy == NULL, "each of the %zu bytes corrupted alone is refused", size);
    REFUSED(&other, api.DeSerializeFMUstate(other.c, (fmi2Byte *)bytes, size, &copy), "fmi2DeSerializeFMUstate",
            "a Co-Simulation state into a Model Exchange instance");

    /* regression (fuzzing): a checksum-valid state holding values the API never accepts was taken,
     * and fmi2GetReal / fmi2GetRealStatus then returned NaN with fmi2OK */
    {
        const struct {
            size_t offset;
            double value;
            bool valid;
            const char *what;
        } crafted[] = {
            {STATE_REAL(VR_q2), NAN, false, "q2 = NaN"},           {STATE_REAL(VR_qd1), INFINITY, false, "qd1 = inf"},
            {STATE_REAL(VR_tau1), -INFINITY, false, "tau1 = -inf"}, {STATE_REAL(VR_E), NAN, false, "E = NaN"},
            {STATE_REAL(VR_der_qd2), NAN, false, "der(qd2) = NaN"}, {STATE_TIME(0), NAN, false, "time = NaN"},
            {STATE_TIME(1), INFINITY, false, "startTime = inf"},    {STATE_TIME(4), NAN, false, "last time = NaN"},
            {STATE_REAL(VR_q2), 0.25, true, "q2 = 0.25"},          {STATE_REAL(VR_m1), NAN, true, "m1 = NaN (a parameter)"},
            {STATE_TIME(2), NAN, true, "stopTime = NaN, undefined"}, {STATE_TIME(3), NAN, true, "tolerance NaN, undefined"},
        };
        for (size_t k = 0; k < sizeof crafted / sizeof crafted[0]; k++) {
            unsigned char changed[1024];
            char what[96];
            check(crafted[k].offset + 8 <= size - 4, "offset inside the state");
            crafted_state(bytes, size, crafted[k].offset, crafted[k].value, changed);
            snprintf(what, sizeof what, "a crafted state with %s", crafted[k].what);
            if (crafted[k].valid) {
                fmi2FMUstate accepted = NULL;
                check(api.DeSerializeFMUstate(fx.c, (fmi2Byte *)changed, size, &accepted) == fmi2OK,
                      "%s is a state the FMU could hold: accepted", what);
                if (accepted) api.FreeFMUstate(fx.c, &accepted);
            } else {
                REFUSED(&fx, api.DeSerializeFMUstate(fx.c, (fmi2Byte *)changed, size, &copy), "fmi2DeSerializeFMUstate",
                        what);
            }
        }
    }

    /* a round trip continues exactly as the original */
    OK(api.DeSerializeFMUstate(fx.c, (fmi2Byte *)bytes, size, &copy), "fmi2DeSerializeFMUstate");
    double a[N_STATES], b[N_STATES];
    OK(api.DoStep(fx.c, 0.1, 0.1, fmi2True), "a step");
    OK(api.GetReal(fx.c, STATE_VR, N_STATES, a), "states after it");
    OK(api.SetFMUstate(fx.c, copy), "fmi2SetFMUstate");
    OK(api.DoStep(fx.c, 0.1, 0.1, fmi2True), "the same step again");
    OK(api.GetReal(fx.c, STATE_VR, N_STATES, b), "states after it");
    check(memcmp(a, b, sizeof a) == 0, "restored state repeats the step bit for bit");
    OK(api.GetFMUstate(fx.c, &copy), "fmi2GetFMUstate into an existing state");
    OK(api.FreeFMUstate(fx.c, &copy), "fmi2FreeFMUstate");
    check(copy == NULL, "fmi2FreeFMUstate sets the pointer to NULL");
    OK(api.FreeFMUstate(fx.c, &copy), "fmi2FreeFMUstate of NULL is a no-op");
    OK(api.FreeFMUstate(fx.c, &state), "fmi2FreeFMUstate");
    fx_close(&fx);
    fx_close(&other);
}

static void group_inputs(void) {
    bad_instantiation();
    bad_values();
    bad_model_exchange();
    bad_parameters();
    bad_steps();
    bad_fmu_states();
    check(live() == 0, "every FMI allocation freed (%ld live)", live());
}

/* ---- group: 8 instances in 8 threads ---- */

#define N_THREADS 8

typedef struct {
    Scenario scenario;
    Trace trace;
    pthread_barrier_t *barrier;
    long churn;   /* extra instantiate/free cycles, concurrently with the others */
    long churn_failures;
} Job;

static void *thread_main(void *arg) {
    Job *job = arg;
    pthread_barrier_wait(job->barrier);
    for (long k = 0; k < job->churn; k++) {
        Fx fx;
        bool ok = fx_open(&fx, k % 2 ? fmi2ModelExchange : fmi2CoSimulation, "churn") &&
                  api.EnterInitializationMode(fx.c) == fmi2OK && api.ExitInitializationMode(fx.c) == fmi2OK;
        job->churn_failures += !ok;
        fx_close(&fx);
    }
    run_scenario(&job->scenario, &job->trace);
    return NULL;
}

static void group_threads(void) {
    Job jobs[N_THREADS];
    Trace single[N_THREADS];
    pthread_t threads[N_THREADS];
    pthread_barrier_t barrier;
    const long steps = quick ? 200 : 20000;
    for (int k = 0; k < N_THREADS; k++) {
        memset(&jobs[k], 0, sizeof jobs[k]);
        /* alternately Co-Simulation (the FMU's integrator) and Model Exchange (the driver's RK4) */
        Scenario s = {k % 2 == 1, 0.3 + 0.35 * k, 0.5 + 0.25 * k, 0.7 + 0.1 * k, 1e-3, 0.0, steps, 2};
        jobs[k].scenario = s;
        jobs[k].barrier = &barrier;
        jobs[k].churn = quick ? 10 : 200;
    }
    const double t0 = now();
    for (int k = 0; k < N_THREADS; k++) run_scenario(&jobs[k].scenario, &single[k]);
    const double t1 = now();
    pthread_barrier_init(&barrier, NULL, N_THREADS);
    int started = 0;
    for (int k = 0; k < N_THREADS; k++) started += pthread_create(&threads[k], NULL, thread_main, &jobs[k]) == 0;
    if (!check(started == N_THREADS, "started %d of %d threads", started, N_THREADS)) exit(1);  /* barrier would hang */
    for (int k = 0; k < N_THREADS; k++) pthread_join(threads[k], NULL);
    pthread_barrier_destroy(&barrier);
    const double t2 = now();
    for (int k = 0; k < N_THREADS; k++) {
        check(single[k].ok && jobs[k].trace.ok, "thread %d: %s %s", k, single[k].error, jobs[k].trace.error);
        check(same_trace(&single[k], &jobs[k].trace),
              "thread %d (%s): the threaded run differs from the single-threaded one", k,
              jobs[k].scenario.model_exchange ? "ME" : "CS");
        check(jobs[k].churn_failures == 0, "thread %d: %ld of %ld concurrent instantiations failed", k,
              jobs[k].churn_failures, jobs[k].churn);
    }
    printf("  threads: %d x %ld steps, single-threaded %.2f s, %d threads %.2f s\n", N_THREADS, steps, t1 - t0,
           N_THREADS, t2 - t1);
    check(live() == 0, "every FMI allocation freed (%ld live)", live());
}

/* ---- group: soak ---- */

/* E(t) <= max(E(0), E*) for |tau1| <= A, tau2 = 0 and fp, fa > 0:
 *   dE/dt = tau1 qd1 - fp qd1^2 - fa qd2^2 <= A^2/(2 fp) - (fp/2) qd1^2 - fa qd2^2
 *         <= A^2/(2 fp) - c |qd|^2,  c = min(fp/2, fa),
 * and T = 1/2 qd' M qd <= 1/2 lmax |qd|^2 with lmax <= trace M = m1 + m2 + m2 l^2, so
 *   dE/dt <= A^2/(2 fp) - k (E - V),  k = 2c/lmax,  V = m2 g l cos q2 <= m2 g l,
 * hence E stays below E* = A^2/(2 fp k) + m2 g l once below it; E >= V >= -m2 g l. */
static double energy_bound(const Params *p, double amplitude) {
    const double lmax = p->m1 + p->m2 + p->m2 * p->l * p->l;
    const double c = fmin(0.5 * p->fp, p->fa), k = 2.0 * c / lmax;
    return amplitude * amplitude / (2.0 * p->fp * k) + p->m2 * p->g * p->l;
}

static long soak_steps = 1000000;

static void group_soak(void) {
    const long steps = quick ? 2000 : soak_steps;
    const double h = 1e-3, amplitude = 2.0, omega = 2.0 * PI * 0.7;
    const Params *p = &DEFAULTS;
    Fx fx;
    if (!check(fx_open(&fx, fmi2CoSimulation, "soak"), "instantiate")) return;
    check(set1(&fx, VR_q2, 3.0) == fmi2OK && cs_start(&fx, 0.0, false, 0.0), "start");
    /* states, E and the accelerations at the end of each step */
    const fmi2ValueReference out_vr[7] = {VR_q1, VR_q2, VR_qd1, VR_qd2, VR_E, VR_der_qd1, VR_der_qd2};
    const fmi2ValueReference acc_vr[2] = {VR_der_qd1, VR_der_qd2};
    double y[7], a0[2], t = 0.0;
    OK(api.GetReal(fx.c, out_vr, 7, y), "initial values");
    const double e0 = y[4], upper = fmax(e0, energy_bound(p, amplitude)), lower = -p->m2 * p->g * p->l;
    double e_min = e0, e_max = e0, work = 0.0, dissipated = 0.0;
    long failures = 0, out_of_bounds = 0, first_bad = -1, rss_start = 0, anon_start = 0;
    const long warmup = steps / 100 > 1000 ? 1000 : steps / 100;
    const double start = now();
    for (long k = 0; k < steps; k++) {
        if (k == warmup) rss_start = rss_kib(), anon_start = rss_kib_of(true);
        const double tau1 = amplitude * sin(omega * t), q1 = y[0], qd1 = y[2], qd2 = y[3];
        /* the accelerations right after the input changed, then the step */
        if (set1(&fx, VR_tau1, tau1) != fmi2OK || api.GetReal(fx.c, acc_vr, 2, a0) != fmi2OK ||
            api.DoStep(fx.c, t, h, fmi2True) != fmi2OK || api.GetReal(fx.c, out_vr, 7, y) != fmi2OK) {
            first_bad = k;
            failures++;
            break;
        }
        t += h;
        /* energy balance over the step: the input's work exactly (tau1 is held, so it is
         * tau1 dq1), the friction's dissipation p = fp qd1^2 + fa qd2^2 by the trapezoid rule
         * with its end correction h^2/12 (p'(t0+) - p'(t1-)), p' = 2 (fp qd1 qdd1 + fa qd2 qdd2) */
        work += tau1 * (y[0] - q1);
        const double p0 = p->fp * qd1 * qd1 + p->fa * qd2 * qd2, p1 = p->fp * y[2] * y[2] + p->fa * y[3] * y[3];
        const double dp0 = 2.0 * (p->fp * qd1 * a0[0] + p->fa * qd2 * a0[1]);
        const double dp1 = 2.0 * (p->fp * y[2] * y[5] + p->fa * y[3] * y[6]);
        dissipated += 0.5 * h * (p0 + p1) + h * h / 12.0 * (dp0 - dp1);
        const double e = y[4];
        if (!(e >= lower - 1e-9 && e <= upper + 1e-9)) {
            if (first_bad < 0) first_bad = k;
            out_of_bounds++;
        }
        e_min = fmin(e_min, e);
        e_max = fmax(e_max, e);
    }
    const double elapsed = now() - start;
    const long rss_end = rss_kib(), anon_end = rss_kib_of(true);
    const double residual = y[4] - e0 - (work - dissipated);
    check(failures == 0, "soak: a call failed at step %ld: %s", first_bad, fx.log.last);
    check(out_of_bounds == 0, "soak: E left [%.4g, %.4g] J %ld times, first at step %ld", lower, upper, out_of_bounds,
          first_bad);
    check(fabs(residual) <= 1e-7 * (fabs(work) + dissipated) + 1e-9,
          "soak: energy balance E(T) - E(0) = W - D off by %.3g J (W = %.6g J, D = %.6g J)", residual, work,
          dissipated);
    printf("  soak: %ld steps of h = %g s (%.0f s simulated) in %.1f s (%.1f us/step), rtol %g, "
           "tau1 = %g sin(%.4g t)\n", steps, h, t, elapsed, 1e6 * elapsed / (double)steps, get1(&fx, VR_rtol),
           amplitude, omega);
    printf("  soak: E in [%.6f, %.6f] J, physical bound [%.4f, %.4f] J; W = %.6f J, D = %.6f J, "
           "E(T) - E(0) - (W - D) = %.2e J\n", e_min, e_max, lower, upper, work, dissipated, residual);
    printf("  soak: RSS %ld KiB at step %ld, %ld KiB at the end (%+ld KiB); anonymous %ld -> %ld KiB (%+ld KiB)\n",
           rss_start, warmup, rss_end, rss_end - rss_start, anon_start, anon_end, anon_end - anon_start);
    if (!quick && !SANITIZED)
        check(anon_end - anon_start <= 64 && rss_end - rss_start <= 256, "soak: RSS flat: grew by %ld KiB (%ld anonymous)",
              rss_end - rss_start, anon_end - anon_start);
    OK(api.Terminate(fx.c), "fmi2Terminate");
    fx_close(&fx);
    check(live() == 0, "every FMI allocation freed (%ld live)", live());
}

/* ---- main ---- */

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
