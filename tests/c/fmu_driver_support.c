/* tests/c/fmu_driver.c's shared part (fmu_driver.h): the FMI functions from dlsym, the
 * bookkeeping of the checks, the counting allocator and the logger, an instance with its own
 * log, the closed-form physics and the simulation helpers every group uses. */
#include "fmu_driver.h"

/* ---- the FMI functions, from dlsym ---- */

FmiApi api;
void *library;

bool load(const char *path) {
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

int passed, failed, group_passed, group_failed;
const char *group = "";
bool verbose, quick;

bool check(bool ok, const char *format, ...) {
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

double now(void) {
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* resident set size in KiB from /proc/self/statm: all of it, or only the anonymous part
 * (heap and stacks; file-backed pages such as code come in as first used) */
long rss_kib_of(bool anonymous) {
    FILE *f = fopen("/proc/self/statm", "r");
    long size = 0, resident = 0, shared = 0;
    if (!f) return -1;
    if (fscanf(f, "%ld %ld %ld", &size, &resident, &shared) != 3) resident = -1;
    fclose(f);
    if (anonymous) resident -= shared;
    return resident < 0 ? -1 : resident * (sysconf(_SC_PAGESIZE) / 1024);
}

long rss_kib(void) { return rss_kib_of(false); }

const char *status_name(fmi2Status s) {
    static const char *const names[] = {"fmi2OK", "fmi2Warning", "fmi2Discard", "fmi2Error", "fmi2Fatal",
                                        "fmi2Pending"};
    return (unsigned)s < 6 ? names[s] : "(not a status)";
}

/* ---- memory and logging callbacks ---- */

long live_allocations;  /* through the FMI allocator, updated atomically */

void *counting_calloc(size_t n, size_t size) {
    void *p = calloc(n, size);
    if (p) __atomic_add_fetch(&live_allocations, 1, __ATOMIC_RELAXED);
    return p;
}

void counting_free(void *p) {
    if (p) __atomic_sub_fetch(&live_allocations, 1, __ATOMIC_RELAXED);
    free(p);
}

long live(void) { return __atomic_load_n(&live_allocations, __ATOMIC_RELAXED); }

void log_clear(Log *log) {
    log->count = log->errors = 0;
    log->status = fmi2OK;
    log->last[0] = log->all[0] = '\0';
}

void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status, fmi2String category,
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

bool fx_open(Fx *fx, fmi2Type type, const char *name) {
    memset(fx, 0, sizeof *fx);
    fmi2CallbackFunctions callbacks = {logger, counting_calloc, counting_free, NULL, &fx->log};
    fx->callbacks = callbacks;
    fx->type = type;
    fx->c = api.Instantiate(name, type, CARTPOLE_GUID, "file:///nonexistent", &fx->callbacks, fmi2False,
                            fmi2False);
    return fx->c != NULL;
}

void fx_close(Fx *fx) {
    if (fx->c) api.FreeInstance(fx->c);
    fx->c = NULL;
}

const fmi2ValueReference STATE_VR[N_STATES] = {VR_q1, VR_q2, VR_qd1, VR_qd2};
const fmi2ValueReference DERIVATIVE_VR[N_STATES] = {VR_der_q1, VR_der_q2, VR_der_qd1, VR_der_qd2};

fmi2Status set1(Fx *fx, fmi2ValueReference vr, double value) {
    return api.SetReal(fx->c, &vr, 1, &value);
}

double get1(Fx *fx, fmi2ValueReference vr) {
    double value = NAN;
    if (api.GetReal(fx->c, &vr, 1, &value) != fmi2OK) return NAN;
    return value;
}

/* the call returned fmi2Error and the logger got an error that names the function */
void refused(Fx *fx, fmi2Status status, const char *function, const char *what) {
    check(status == fmi2Error, "%s: %s returned %s, expected fmi2Error", what, function, status_name(status));
    check(fx->log.errors > 0 && strstr(fx->log.all, function) != NULL,
          "%s: %s logged no error naming it (log: \"%s\")", what, function, fx->log.all);
}

bool snapshot(Fx *fx, Snapshot *s) {
    fmi2FMUstate state = NULL;
    s->size = 0;
    bool ok = api.GetFMUstate(fx->c, &state) == fmi2OK &&
              api.SerializedFMUstateSize(fx->c, state, &s->size) == fmi2OK && s->size <= sizeof s->bytes &&
              api.SerializeFMUstate(fx->c, state, (fmi2Byte *)s->bytes, sizeof s->bytes) == fmi2OK;
    if (state) api.FreeFMUstate(fx->c, &state);
    return ok;
}

bool same_snapshot(const Snapshot *a, const Snapshot *b) {
    return a->size == b->size && memcmp(a->bytes, b->bytes, a->size) == 0;
}

/* ---- the independent physics: closed form of docs/model.md ---- */

const Params DEFAULTS = {1.0, 0.5, 0.5, 9.81, 0.1, 0.01};

void closed_form(const Params *p, const double x[N_STATES], double tau1, double tau2, double dx[N_STATES]) {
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

double closed_energy(const Params *p, const double x[N_STATES]) {
    const double c = cos(x[1]);
    return 0.5 * (p->m1 + p->m2) * x[2] * x[2] + p->m2 * p->l * c * x[2] * x[3] +
           0.5 * p->m2 * p->l * p->l * x[3] * x[3] + p->m2 * p->g * p->l * c;
}

bool close_to(double a, double b, double rel, double abs_tol) {
    return fabs(a - b) <= abs_tol + rel * fmax(fabs(a), fabs(b));
}

/* ---- simulation helpers (thread-safe: no shared state but the allocation counter) ---- */

uint64_t fnv1a(uint64_t hash, const double *values, size_t n) {
    const unsigned char *bytes = (const unsigned char *)values;
    for (size_t i = 0; i < n * sizeof *values; i++) hash = (hash ^ bytes[i]) * 1099511628211ull;
    return hash;
}

/* Model Exchange up to continuous-time mode: setup, initialization, event iteration */
bool me_start(Fx *fx, double start_time) {
    fmi2EventInfo info;
    memset(&info, 0, sizeof info);
    if (api.SetupExperiment(fx->c, fmi2False, 0.0, start_time, fmi2False, 0.0) != fmi2OK) return false;
    if (api.EnterInitializationMode(fx->c) != fmi2OK || api.ExitInitializationMode(fx->c) != fmi2OK) return false;
    do {
        if (api.NewDiscreteStates(fx->c, &info) != fmi2OK) return false;
    } while (info.newDiscreteStatesNeeded);
    return api.EnterContinuousTimeMode(fx->c) == fmi2OK;
}

bool cs_start(Fx *fx, double start_time, bool stop_defined, double stop_time) {
    return api.SetupExperiment(fx->c, fmi2False, 0.0, start_time, stop_defined, stop_time) == fmi2OK &&
           api.EnterInitializationMode(fx->c) == fmi2OK && api.ExitInitializationMode(fx->c) == fmi2OK;
}

bool me_derivatives(Fx *fx, double t, const double x[N_STATES], double dx[N_STATES]) {
    return api.SetTime(fx->c, t) == fmi2OK && api.SetContinuousStates(fx->c, x, N_STATES) == fmi2OK &&
           api.GetDerivatives(fx->c, dx, N_STATES) == fmi2OK;
}

/* one classical Runge-Kutta step of the FMU's derivatives, inputs held */
bool me_rk4(Fx *fx, double t, double x[N_STATES], double h) {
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

void fail_trace(Trace *trace, const char *what, long step, const Log *log) {
    trace->ok = false;
    snprintf(trace->error, sizeof trace->error, "%s failed at step %ld: %s", what, step, log->last);
}

/* Run a scenario on a fresh instance of its own: tau1 = amplitude sin(omega t), held
 * over each macro step; the trace hashes every state and E after every step. */
void run_scenario(const Scenario *s, Trace *trace) {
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

bool same_trace(const Trace *a, const Trace *b) {
    return a->ok && b->ok && a->hash == b->hash && memcmp(a->x, b->x, sizeof a->x) == 0 &&
           memcmp(&a->energy, &b->energy, sizeof a->energy) == 0;
}
