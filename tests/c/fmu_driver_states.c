/* fmu_driver's group states: every call in every state where FMI 2.0 forbids it. */
#include "fmu_driver.h"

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

void group_states(void) {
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
