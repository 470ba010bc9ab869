/* Benchmark of the CartPole FMU, linked from the model's own sources (no .so, no FMPy):
 *
 *   derivatives   ns per call of the closed form of docs/model.md (closed_form.c), of the bare
 *                 Newton-Euler forward dynamics, compiled for the cart-pole's shape as the FMU
 *                 uses it (cartpole_forward_dynamics), for its shape with a rod that has mass
 *                 (cartpole_rod_forward_dynamics, m_rod = 0.1 kg: the pole has rotational
 *                 inertia) and for any shape (sc_forward_dynamics), and of the FMI path
 *                 (fmi2SetContinuousStates of a fresh state, then fmi2GetDerivatives); and
 *                 the same chain with a third joint, the double pendulum of the CartDoublePole
 *                 FMU (cartdoublepole_chain.c, its defaults: both poles rods with end masses),
 *                 compiled for its shape (cartdoublepole_forward_dynamics) and for any shape;
 *                 each call's result feeds the next state (semi-implicit Euler, 1 ms), so
 *                 the calls form one serial dependency chain, as in an ODE solver
 *   co-simulation simulated seconds per wall-clock second of a 10 s swing from the default
 *                 start (q2 = 0.1), with 1 ms and 10 ms communication steps, for each
 *                 integrator (explicit, cvode), the integrator's counters per simulated
 *                 second and its error against a tight reference; and the stiff case
 *                 (fp = 1e5, m1 = 0.05) for both integrators
 *   rk4           a fixed-step RK4 on the same FMI derivatives, at (about) the largest step
 *                 10 s / n whose error is no larger than the explicit integrator's, and its speed
 *
 *   bench [--json] [--repeats N]   everything, as a table or as JSON
 *   bench --calls VARIANT N        only N chained calls of one variant (closed_form,
 *                                  newton_euler, newton_euler_rod, newton_euler_any_shape, fmi2,
 *                                  double_pole, double_pole_any_shape), or N default 1 ms
 *                                  fmi2DoStep calls (cs_step), for callgrind's --toggle-collect
 *
 * Every figure comes from the same run, and the variants of one measurement are
 * interleaved repeat by repeat, so their ratios hold on a noisy machine. */
#define _POSIX_C_SOURCE 199309L

#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "cartdoublepole_chain.h"
#include "cartpole_chain.h"
#include "closed_form.h"
#include "fmi2Functions.h"
#include "fmu_instance.h"
#include "model_variables.h"

#define N_STATES 4
#define MAX_CHAIN_STATES (2 * SC_MAX_JOINTS)
#define CHAIN_STEP 1e-3          /* s: the semi-implicit Euler step of the dependency chain */
#define CHAIN_CALLS 10000        /* calls per timed repeat: a 10 s swing */
#define STOP_TIME 10.0
#define REFERENCE_STEP 1e-5      /* s: RK4 step of the reference solution */
#define MAX_REPEATS 101

/* ---- FMI plumbing ---- */

static void logger(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category,
                   fmi2String message, ...) {
    (void)env;
    if (status < fmi2Warning) return;
    va_list args;
    va_start(args, message);
    fprintf(stderr, "[%s %s] ", name, category);
    vfprintf(stderr, message, args);
    fputc('\n', stderr);
    va_end(args);
}

static const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};

static void check(fmi2Status status, const char *what) {
    if (status == fmi2OK) return;
    fprintf(stderr, "bench: %s returned status %d\n", what, (int)status);
    exit(2);
}

/* An instance at t = 0 with default parameters and start values, ready to evaluate
 * (Model Exchange: continuous-time mode) or to step (Co-Simulation). */
static fmi2Component new_instance(fmi2Type type) {
    fmi2Component c = fmi2Instantiate("bench", type, fmu_model_info.guid, "", &callbacks, fmi2False, fmi2False);
    if (!c) {
        fprintf(stderr, "bench: fmi2Instantiate failed\n");
        exit(2);
    }
    return c;
}

static void initialize(fmi2Component c, fmi2Type type) {
    check(fmi2SetupExperiment(c, fmi2False, 0.0, 0.0, fmi2True, STOP_TIME), "fmi2SetupExperiment");
    check(fmi2EnterInitializationMode(c), "fmi2EnterInitializationMode");
    check(fmi2ExitInitializationMode(c), "fmi2ExitInitializationMode");
    if (type == fmi2ModelExchange) {
        fmi2EventInfo events;
        check(fmi2NewDiscreteStates(c, &events), "fmi2NewDiscreteStates");
        check(fmi2EnterContinuousTimeMode(c), "fmi2EnterContinuousTimeMode");
    }
}

static void start_state(double x[N_STATES]) {
    static const fmi2ValueReference vr[N_STATES] = {VR_q1, VR_q2, VR_qd1, VR_qd2};
    fmi2Component c = new_instance(fmi2ModelExchange);
    initialize(c, fmi2ModelExchange);
    check(fmi2GetReal(c, vr, N_STATES, x), "fmi2GetReal");
    fmi2FreeInstance(c);
}

static double now(void) {
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return (double)t.tv_sec + 1e-9 * (double)t.tv_nsec;
}

static int by_value(const void *a, const void *b) {
    const double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double median(double *v, int n) {
    qsort(v, (size_t)n, sizeof *v, by_value);
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

/* ---- the derivative evaluations: qdd at state x = (q, qd), tau = 0 ---- */

typedef struct {
    CfParameters parameters;
    SerialChain chain;
    SerialChain rod_chain;          /* the same with m_rod = 0.1 kg */
    SerialChain double_chain;       /* the double pendulum on a cart, CartDoublePole's defaults */
    SerialChainData data;
    fmi2Component me;
} Context;

typedef void (*Derivative)(Context *ctx, const double *x, double *qdd);

static const double no_force[SC_MAX_JOINTS] = {0.0};

static void eval_closed_form(Context *ctx, const double *x, double *qdd) {
    cf_forward_dynamics(&ctx->parameters, &x[0], &x[2], no_force, qdd);
}

static void eval_newton_euler(Context *ctx, const double *x, double *qdd) {
    if (!cartpole_algorithms.forward_dynamics(&ctx->chain, &ctx->data, &x[0], &x[2], no_force, qdd)) exit(3);
}

static void eval_newton_euler_rod(Context *ctx, const double *x, double *qdd) {
    if (!cartpole_rod_algorithms.forward_dynamics(&ctx->rod_chain, &ctx->data, &x[0], &x[2], no_force, qdd)) exit(3);
}

static void eval_newton_euler_any_shape(Context *ctx, const double *x, double *qdd) {
    if (!sc_forward_dynamics(&ctx->chain, &ctx->data, &x[0], &x[2], no_force, qdd)) exit(3);
}

static void eval_fmi2(Context *ctx, const double *x, double *qdd) {
    double dx[N_STATES];
    check(fmi2SetContinuousStates(ctx->me, x, N_STATES), "fmi2SetContinuousStates");
    check(fmi2GetDerivatives(ctx->me, dx, N_STATES), "fmi2GetDerivatives");
    qdd[0] = dx[2];
    qdd[1] = dx[3];
}

static void eval_double_pole(Context *ctx, const double *x, double *qdd) {
    if (!cartdoublepole_algorithms.forward_dynamics(&ctx->double_chain, &ctx->data, &x[0], &x[3], no_force, qdd))
        exit(3);
}

static void eval_double_pole_any_shape(Context *ctx, const double *x, double *qdd) {
    if (!sc_forward_dynamics(&ctx->double_chain, &ctx->data, &x[0], &x[3], no_force, qdd)) exit(3);
}

/* the double pendulum's default start (its model description): pole 1 at 0.05 rad */
static const double double_pole_start[6] = {0.0, 0.05, 0.0, 0.0, 0.0, 0.0};

typedef struct {
    const char *name;
    Derivative eval;
    int joints;
    const double *start;   /* NULL: the cart-pole FMU's start state */
} Variant;

static const Variant variants[] = {
    {"closed_form", eval_closed_form, 2, NULL},
    {"newton_euler", eval_newton_euler, 2, NULL},
    {"newton_euler_rod", eval_newton_euler_rod, 2, NULL},
    {"newton_euler_any_shape", eval_newton_euler_any_shape, 2, NULL},
    {"fmi2", eval_fmi2, 2, NULL},
    {"double_pole", eval_double_pole, 3, double_pole_start},
    {"double_pole_any_shape", eval_double_pole_any_shape, 3, double_pole_start},
};
#define N_VARIANTS ((int)(sizeof variants / sizeof variants[0]))

static void context_init(Context *ctx) {
    /* the slots of CARTPOLE_PARAMETERS: m1 m2 l g fp fa m_rod, the defaults of docs/model.md */
    const double p[7] = {1.0, 0.5, 0.5, 9.81, 0.1, 0.01, 0.0};
    ctx->parameters = (CfParameters){p[0], p[1], p[2], p[3], p[4], p[5]};
    if (chain_build(&cartpole_joints, p, &ctx->chain) != &cartpole_algorithms) {
        fprintf(stderr, "bench: the cart-pole chain does not have the cart-pole's shape\n");
        exit(2);
    }
    const double rod[7] = {1.0, 0.5, 0.5, 9.81, 0.1, 0.01, 0.1};   /* the defaults and a 0.1 kg rod */
    if (chain_build(&cartpole_joints, rod, &ctx->rod_chain) != &cartpole_rod_algorithms) {
        fprintf(stderr, "bench: the cart-pole chain with a rod does not have the cart-pole's rod shape\n");
        exit(2);
    }
    /* the slots of CARTDOUBLEPOLE_PARAMETERS: m1 m2 m3 m_rod2 m_rod3 l2 l3 g fp fa2 fa3, its defaults */
    const double dp[11] = {1.0, 0.1, 0.1, 0.2, 0.2, 0.5, 0.5, 9.81, 0.1, 0.005, 0.005};
    if (chain_build(&cartdoublepole_joints, dp, &ctx->double_chain) != &cartdoublepole_algorithms) {
        fprintf(stderr, "bench: the double pendulum's chain does not have its compiled shape\n");
        exit(2);
    }
    ctx->me = new_instance(fmi2ModelExchange);
    initialize(ctx->me, fmi2ModelExchange);
}

/* n chained calls from x0 (or the variant's own start): each result moves the state
 * (semi-implicit Euler), so no call can start before the previous one has finished.
 * Returns the final q2, so that nothing can be optimized away. */
static double chain_calls(const Variant *v, Context *ctx, const double x0[N_STATES], long n) {
    const int nj = v->joints;
    const double *start = v->start ? v->start : x0;
    double x[MAX_CHAIN_STATES], qdd[SC_MAX_JOINTS];
    memcpy(x, start, (size_t)(2 * nj) * sizeof *x);
    for (long k = 0; k < n; k++) {
        v->eval(ctx, x, qdd);
        for (int i = 0; i < nj; i++) x[nj + i] += CHAIN_STEP * qdd[i];
        for (int i = 0; i < nj; i++) x[i] += CHAIN_STEP * x[nj + i];
    }
    return x[1];
}

/* ---- co-simulation and the RK4 comparison ---- */

typedef struct {
    const char *name;               /* the parameter set */
    double m1, fp;                  /* what it changes from the defaults */
    double stop;                    /* s simulated */
} CsCase;

static const CsCase swing = {"swing", 1.0, 0.1, STOP_TIME};
static const CsCase stiff = {"stiff", 0.05, 1e5, 1.0};   /* a stiff rail friction on a light cart */

typedef struct {
    const CsCase *cs_case;
    int integrator;                 /* the `integrator` parameter */
    double h;                       /* communication step */
    double speed;                   /* simulated s per wall s (median of repeats) */
    double steps, rejected, rhs, jacobians;   /* integrator counters per simulated second */
    double error;                   /* max |x(10) - x_ref(10)| over the four states (swing only) */
    double x[N_STATES];
} CsResult;

static double max_error(const double x[N_STATES], const double ref[N_STATES]) {
    double e = 0.0;
    for (int i = 0; i < N_STATES; i++) e = fmax(e, fabs(x[i] - ref[i]));
    return e;
}

static OdeStats integrator_stats(fmi2Component cs, int integrator) {
    const FmuInstance *inst = cs;
    return integrator == FMU_INTEGRATOR_CVODE ? ode_cvode_stats(inst->cvode) : ode_explicit_stats(inst->explicit_ode);
}

/* reset and initialize a Co-Simulation instance for one case and integrator */
static void cs_start(fmi2Component cs, const CsCase *c, int integrator) {
    static const fmi2ValueReference parameters[2] = {VR_m1, VR_fp}, choice[1] = {VR_integrator};
    const double values[2] = {c->m1, c->fp};
    check(fmi2Reset(cs), "fmi2Reset");
    check(fmi2SetReal(cs, parameters, 2, values), "fmi2SetReal");
    check(fmi2SetInteger(cs, choice, 1, &integrator), "fmi2SetInteger");
    initialize(cs, fmi2CoSimulation);
}

/* one run with communication step h; returns its wall time */
static double cs_run(fmi2Component cs, CsResult *r) {
    static const fmi2ValueReference vr[N_STATES] = {VR_q1, VR_q2, VR_qd1, VR_qd2};
    const long n = lround(r->cs_case->stop / r->h);
    cs_start(cs, r->cs_case, r->integrator);
    const OdeStats before = integrator_stats(cs, r->integrator);
    const double t0 = now();
    for (long k = 0; k < n; k++) {
        const fmi2Status status = fmi2DoStep(cs, (double)k * r->h, r->h, fmi2True);
        if (status != fmi2OK && status != fmi2Warning) check(status, "fmi2DoStep");   /* the stiff warning */
    }
    const double wall = now() - t0;
    const OdeStats after = integrator_stats(cs, r->integrator);
    const double stop = r->cs_case->stop;
    r->steps = (double)(after.steps - before.steps) / stop;
    r->rejected = (double)(after.rejected_steps - before.rejected_steps) / stop;
    r->rhs = (double)(after.rhs_evaluations - before.rhs_evaluations) / stop;
    r->jacobians = (double)(after.jacobian_evaluations - before.jacobian_evaluations) / stop;
    check(fmi2GetReal(cs, vr, N_STATES, r->x), "fmi2GetReal");
    return wall;
}

/* n default 1 ms steps of the swing, for callgrind (--toggle-collect=fmi2DoStep) */
static double cs_steps(long n) {
    static const fmi2ValueReference vr[1] = {VR_q2};
    fmi2Component cs = new_instance(fmi2CoSimulation);
    cs_start(cs, &swing, FMU_INTEGRATOR_EXPLICIT);
    for (long k = 0; k < n; k++) check(fmi2DoStep(cs, (double)k * 1e-3, 1e-3, fmi2True), "fmi2DoStep");
    double q2;
    check(fmi2GetReal(cs, vr, 1, &q2), "fmi2GetReal");
    fmi2FreeInstance(cs);
    return q2;
}

static void rhs(fmi2Component me, const double x[N_STATES], double dx[N_STATES]) {
    check(fmi2SetContinuousStates(me, x, N_STATES), "fmi2SetContinuousStates");
    check(fmi2GetDerivatives(me, dx, N_STATES), "fmi2GetDerivatives");
}

/* classic RK4 over [0, 10] with n equal steps, on the FMU's own derivatives; returns wall time */
static double rk4_run(fmi2Component me, const double x0[N_STATES], long n, double x[N_STATES]) {
    const double h = STOP_TIME / (double)n;
    double k1[N_STATES], k2[N_STATES], k3[N_STATES], k4[N_STATES], y[N_STATES];
    memcpy(x, x0, N_STATES * sizeof *x);
    const double t0 = now();
    for (long s = 0; s < n; s++) {
        rhs(me, x, k1);
        for (int i = 0; i < N_STATES; i++) y[i] = x[i] + 0.5 * h * k1[i];
        rhs(me, y, k2);
        for (int i = 0; i < N_STATES; i++) y[i] = x[i] + 0.5 * h * k2[i];
        rhs(me, y, k3);
        for (int i = 0; i < N_STATES; i++) y[i] = x[i] + h * k3[i];
        rhs(me, y, k4);
        for (int i = 0; i < N_STATES; i++) x[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
    }
    return now() - t0;
}

typedef struct {
    double target;        /* the error to match */
    long steps;           /* RK4 steps over 10 s */
    double h, error, speed, rhs_per_second;
} Rk4Result;

static double rk4_error(fmi2Component me, const double x0[N_STATES], const double ref[N_STATES], long n) {
    double x[N_STATES];
    rk4_run(me, x0, n, x);
    return max_error(x, ref);
}

/* (about) the fewest RK4 steps over 10 s whose error is at most target: doubling from
 * 100 steps, then bisection to 1% of the step count */
static Rk4Result rk4_match(fmi2Component me, const double x0[N_STATES], const double ref[N_STATES],
                           double target, int repeats) {
    Rk4Result r = {.target = target};
    long lo = 50, hi = 100;
    while (rk4_error(me, x0, ref, hi) > target) {
        lo = hi;
        hi *= 2;
        if (hi > 10000000L) break;   /* h < 1 us: give up, report what that step gives */
    }
    while (hi - lo > 1 && hi - lo > hi / 100) {
        const long mid = (lo + hi) / 2;
        if (rk4_error(me, x0, ref, mid) > target) lo = mid;
        else hi = mid;
    }
    double x[N_STATES], walls[MAX_REPEATS];
    r.steps = hi;
    r.h = STOP_TIME / (double)r.steps;
    for (int k = 0; k < repeats; k++) walls[k] = rk4_run(me, x0, r.steps, x);
    r.error = max_error(x, ref);
    r.speed = STOP_TIME / median(walls, repeats);
    r.rhs_per_second = 4.0 * (double)r.steps / STOP_TIME;
    return r;
}

/* ---- output ---- */

static void print_state(const char *key, const double x[N_STATES], const char *end) {
    printf("    \"%s\": [%.17g, %.17g, %.17g, %.17g]%s\n", key, x[0], x[1], x[2], x[3], end);
}

int main(int argc, char **argv) {
    int json = 0, repeats = 21;
    for (int a = 1; a < argc; a++) {
        if (strcmp(argv[a], "--json") == 0) {
            json = 1;
        } else if (strcmp(argv[a], "--repeats") == 0 && a + 1 < argc) {
            repeats = atoi(argv[++a]);
            if (repeats < 1 || repeats > MAX_REPEATS) repeats = 21;
        } else if (strcmp(argv[a], "--calls") == 0 && a + 2 < argc) {
            /* one variant only, for callgrind */
            Context ctx;
            double x0[N_STATES];
            context_init(&ctx);
            start_state(x0);
            if (strcmp(argv[a + 1], "cs_step") == 0) {
                printf("%.17g\n", cs_steps(atol(argv[a + 2])));
                return 0;
            }
            for (int v = 0; v < N_VARIANTS; v++) {
                if (strcmp(variants[v].name, argv[a + 1]) == 0) {
                    printf("%.17g\n", chain_calls(&variants[v], &ctx, x0, atol(argv[a + 2])));
                    return 0;
                }
            }
            fprintf(stderr, "bench: unknown variant %s\n", argv[a + 1]);
            return 1;
        } else {
            fprintf(stderr, "usage: bench [--json] [--repeats N] | bench --calls closed_form|newton_euler|newton_euler_rod|newton_euler_any_shape|fmi2|double_pole|double_pole_any_shape|cs_step N\n");
            return 1;
        }
    }

    Context ctx;
    double x0[N_STATES];
    context_init(&ctx);
    start_state(x0);

    /* derivatives: variants interleaved within each repeat, median ns per call */
    double ns[N_VARIANTS][MAX_REPEATS], ns_median[N_VARIANTS];
    volatile double sink = 0.0;
    for (int v = 0; v < N_VARIANTS; v++) sink += chain_calls(&variants[v], &ctx, x0, CHAIN_CALLS);  /* warm up */
    for (int k = 0; k < repeats; k++) {
        for (int v = 0; v < N_VARIANTS; v++) {
            const double t0 = now();
            sink += chain_calls(&variants[v], &ctx, x0, CHAIN_CALLS);
            ns[v][k] = (now() - t0) * 1e9 / CHAIN_CALLS;
        }
    }
    for (int v = 0; v < N_VARIANTS; v++) ns_median[v] = median(ns[v], repeats);

    /* reference: RK4 at 10 us, and at 20 us for an estimate of its own error (RK4: /15) */
    double ref[N_STATES], coarse[N_STATES];
    const long ref_steps = lround(STOP_TIME / REFERENCE_STEP);
    rk4_run(ctx.me, x0, ref_steps, ref);
    rk4_run(ctx.me, x0, ref_steps / 2, coarse);
    const double ref_error = max_error(coarse, ref) / 15.0;

    /* co-simulation: both integrators at 1 ms and 10 ms, and the stiff case; interleaved repeats */
    const int cs_repeats = repeats < 5 ? repeats : 5;
    CsResult cs[] = {
        {.cs_case = &swing, .integrator = FMU_INTEGRATOR_EXPLICIT, .h = 1e-3},
        {.cs_case = &swing, .integrator = FMU_INTEGRATOR_EXPLICIT, .h = 1e-2},
        {.cs_case = &swing, .integrator = FMU_INTEGRATOR_CVODE, .h = 1e-3},
        {.cs_case = &swing, .integrator = FMU_INTEGRATOR_CVODE, .h = 1e-2},
        {.cs_case = &stiff, .integrator = FMU_INTEGRATOR_EXPLICIT, .h = 1e-2},
        {.cs_case = &stiff, .integrator = FMU_INTEGRATOR_CVODE, .h = 1e-2},
    };
    enum { N_CS = sizeof cs / sizeof cs[0], N_RK4 = 2 };   /* RK4 beside the first two */
    fmi2Component slave = new_instance(fmi2CoSimulation);
    double walls[N_CS][MAX_REPEATS];
    for (int k = 0; k < cs_repeats; k++)
        for (int j = 0; j < N_CS; j++) walls[j][k] = cs_run(slave, &cs[j]);
    Rk4Result rk4[N_RK4];
    for (int j = 0; j < N_CS; j++) {
        cs[j].speed = cs[j].cs_case->stop / median(walls[j], cs_repeats);
        cs[j].error = cs[j].cs_case == &swing ? max_error(cs[j].x, ref) : NAN;
        if (j < N_RK4) rk4[j] = rk4_match(ctx.me, x0, ref, cs[j].error, cs_repeats);
    }
    /* the stiff case has no reference: how far the two integrators' results lie apart */
    const double stiff_difference = max_error(cs[N_CS - 2].x, cs[N_CS - 1].x);
    const double rtol = fmu_relative_tolerance((FmuInstance *)slave);
    fmi2FreeInstance(slave);
    fmi2FreeInstance(ctx.me);

    if (json) {
        printf("{\n  \"derivatives_ns_per_call\": {");
        for (int v = 0; v < N_VARIANTS; v++)
            printf("%s\"%s\": %.4g", v ? ", " : "", variants[v].name, ns_median[v]);
        printf("},\n  \"chain_calls\": %d,\n  \"repeats\": %d,\n", CHAIN_CALLS, repeats);
        printf("  \"reference\": {\"method\": \"RK4\", \"h\": %g, \"error_estimate\": %.3g},\n",
               REFERENCE_STEP, ref_error);
        printf("  \"rtol\": %g,\n  \"stiff_difference\": %.3g,\n  \"cosimulation\": [\n", rtol, stiff_difference);
        for (int j = 0; j < N_CS; j++) {
            printf("    {\"case\": \"%s\", \"m1\": %g, \"fp\": %g, \"stop\": %g, \"integrator\": \"%s\", "
                   "\"h\": %g, \"sim_s_per_wall_s\": %.5g, \"steps_per_s\": %.6g, \"rejected_per_s\": %.6g, "
                   "\"rhs_per_s\": %.6g, \"jacobians_per_s\": %.6g",
                   cs[j].cs_case->name, cs[j].cs_case->m1, cs[j].cs_case->fp, cs[j].cs_case->stop,
                   cs[j].integrator == FMU_INTEGRATOR_CVODE ? "cvode" : "explicit", cs[j].h, cs[j].speed,
                   cs[j].steps, cs[j].rejected, cs[j].rhs, cs[j].jacobians);
            if (isfinite(cs[j].error)) printf(", \"error\": %.3g", cs[j].error);
            if (j < N_RK4)
                printf(",\n     \"rk4\": {\"steps\": %ld, \"h\": %.6g, \"error\": %.3g, \"sim_s_per_wall_s\": %.5g, "
                       "\"rhs_per_s\": %.6g}",
                       rk4[j].steps, rk4[j].h, rk4[j].error, rk4[j].speed, rk4[j].rhs_per_second);
            printf("}%s\n", j + 1 < N_CS ? "," : "");
        }
        printf("  ],\n  \"final_state\": {\n");
        print_state("reference", ref, ",");
        print_state("cs_1ms", cs[0].x, ",");
        print_state("cs_10ms", cs[1].x, "");
        printf("  },\n  \"sink\": %.17g\n}\n", (double)sink);
        return 0;
    }

    printf("derivative evaluation (median of %d x %d chained calls)\n", repeats, CHAIN_CALLS);
    for (int v = 0; v < N_VARIANTS; v++)
        printf("  %-22s %8.1f ns/call  %5.2fx closed form\n", variants[v].name, ns_median[v],
               ns_median[v] / ns_median[0]);
    printf("co-simulation, rtol %g (swing: 10 s from the default start, reference RK4 h = %g s, its error "
           "~%.1e; stiff: fp = %g, m1 = %g, %g s)\n", rtol, REFERENCE_STEP, ref_error, stiff.fp, stiff.m1, stiff.stop);
    printf("  %-6s %-9s %-6s %12s %10s %10s %10s %10s\n", "case", "integr.", "h", "sim s/wall s", "steps/s",
           "rhs/s", "jac/s", "error");
    for (int j = 0; j < N_CS; j++) {
        printf("  %-6s %-9s %-6g %12.4g %10.0f %10.0f %10.0f %10.2e\n", cs[j].cs_case->name,
               cs[j].integrator == FMU_INTEGRATOR_CVODE ? "cvode" : "explicit", cs[j].h, cs[j].speed, cs[j].steps,
               cs[j].rhs, cs[j].jacobians, cs[j].error);
        if (j < N_RK4)
            printf("  %-6s %-9s %-6.3g %12.4g %10.0f %10.0f %10s %10.2e  (RK4 at the same error)\n", "", "RK4",
                   rk4[j].h, rk4[j].speed, 1.0 / rk4[j].h, rk4[j].rhs_per_second, "-", rk4[j].error);
    }
    printf("  stiff case: the two integrators' final states differ by %.2e\n", stiff_difference);
    return 0;
}
