/* fmu_driver's group lifecycle: life cycles. */
#include "fmu_driver.h"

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

void group_lifecycle(void) {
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
