/* What the files of tests/c/fmu_driver.c share: the FMI functions (loaded from the binary
 * under test), the bookkeeping of the checks, the logger and the counting allocator, an
 * instance with its own log, the closed-form physics and the simulation helpers
 * (fmu_driver_support.c), and the groups, one file each (fmu_driver_<group>.c). */
#ifndef FMU_DRIVER_H
#define FMU_DRIVER_H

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

/* ---- the FMI functions, from dlsym (load) ---- */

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
typedef struct { FMI2_FUNCTIONS(DECLARE) } FmiApi;
#undef DECLARE
extern FmiApi api;
extern void *library;
bool load(const char *path);

/* ---- bookkeeping of the checks ---- */

extern int passed, failed, group_passed, group_failed;
extern const char *group;
extern bool verbose, quick;
extern long soak_steps;   /* the soak group's length (--soak-steps) */

bool check(bool ok, const char *format, ...) __attribute__((format(printf, 2, 3)));
double now(void);
long rss_kib_of(bool anonymous);
long rss_kib(void);
const char *status_name(fmi2Status s);

/* ---- memory and logging callbacks ---- */

extern long live_allocations;
void *counting_calloc(size_t n, size_t size);
void counting_free(void *p);
long live(void);

/* what the logger of one instance has received since log_clear */
typedef struct {
    int count, errors;
    fmi2Status status;   /* of the last message */
    char last[1024];
    char all[4096];      /* the messages, one per line, truncated when full */
} Log;

void log_clear(Log *log);
void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status, fmi2String category,
            fmi2String message, ...);

/* ---- an instance with its own log ---- */

typedef struct {
    fmi2Component c;
    fmi2Type type;
    Log log;
    fmi2CallbackFunctions callbacks;
} Fx;

bool fx_open(Fx *fx, fmi2Type type, const char *name);
void fx_close(Fx *fx);
extern const fmi2ValueReference STATE_VR[N_STATES];
extern const fmi2ValueReference DERIVATIVE_VR[N_STATES];
fmi2Status set1(Fx *fx, fmi2ValueReference vr, double value);
double get1(Fx *fx, fmi2ValueReference vr);
void refused(Fx *fx, fmi2Status status, const char *function, const char *what);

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

bool snapshot(Fx *fx, Snapshot *s);
bool same_snapshot(const Snapshot *a, const Snapshot *b);

/* ---- the independent physics: closed form of docs/model.md ---- */

typedef struct {
    double m1, m2, l, g, fp, fa;
} Params;

extern const Params DEFAULTS;
void closed_form(const Params *p, const double x[N_STATES], double tau1, double tau2, double dx[N_STATES]);
double closed_energy(const Params *p, const double x[N_STATES]);
bool close_to(double a, double b, double rel, double abs_tol);

/* ---- simulation helpers (thread-safe: no shared state but the allocation counter) ---- */

uint64_t fnv1a(uint64_t hash, const double *values, size_t n);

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

bool me_start(Fx *fx, double start_time);
bool cs_start(Fx *fx, double start_time, bool stop_defined, double stop_time);
bool me_derivatives(Fx *fx, double t, const double x[N_STATES], double dx[N_STATES]);
bool me_rk4(Fx *fx, double t, double x[N_STATES], double h);
void fail_trace(Trace *trace, const char *what, long step, const Log *log);
void run_scenario(const Scenario *s, Trace *trace);
bool same_trace(const Trace *a, const Trace *b);

/* ---- the groups (fmu_driver_<group>.c) ---- */

void group_lifecycle(void);
void group_instances(void);
void group_cycles(void);
void group_states(void);
void group_inputs(void);
void group_threads(void);
void group_soak(void);

#endif
