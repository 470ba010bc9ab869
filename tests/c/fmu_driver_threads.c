/* fmu_driver's group threads: 8 instances in 8 threads. */
#include "fmu_driver.h"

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

void group_threads(void) {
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
