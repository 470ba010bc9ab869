/* fmu_driver's group inputs: bad arguments. */
#include "fmu_driver.h"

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

void group_inputs(void) {
    bad_instantiation();
    bad_values();
    bad_model_exchange();
    bad_parameters();
    bad_steps();
    bad_fmu_states();
    check(live() == 0, "every FMI allocation freed (%ld live)", live());
}
