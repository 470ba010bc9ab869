/* CartDoublePoleController: the model hooks (see fmu_model.h). A sampled LQR state
 * feedback: its outputs follow its inputs at once (direct feedthrough) and it has no
 * state of its own, so a Co-Simulation step has nothing to do. */
#include <math.h>

#include "balance_law.h"
#include "cartdoublepole_rules.h"
#include "control_math.h"
#include "control_rules.h"
#include "fmu_model.h"
#include "model_variables.h"

typedef struct {
    BalanceLaw law;
} ControllerWorkspace;

const size_t model_workspace_size = sizeof(ControllerWorkspace);

/* the plant as the controller believes it (cartdoublepole_rules.h), then the law's own settings */
static const FmuParameterRule rules[] = {
    CARTDOUBLEPOLE_RULES, CONTROL_FORCE_LIMIT_RULE,
    LQR_STATE_WEIGHT_RULE(Q_q1), LQR_STATE_WEIGHT_RULE(Q_q2), LQR_STATE_WEIGHT_RULE(Q_q3),
    LQR_STATE_WEIGHT_RULE(Q_qd1), LQR_STATE_WEIGHT_RULE(Q_qd2), LQR_STATE_WEIGHT_RULE(Q_qd3),
    LQR_FORCE_WEIGHT_RULE,
};
/* a pole without mass has no inertia about its hinge: the linearization is singular */
static const FmuBodyRule bodies[] = {CARTDOUBLEPOLE_BODIES};

bool model_apply_parameters(void *workspace, const FmuValues *values, FmuInstance *log) {
    ControllerWorkspace *w = workspace;
    const double *r = values->real;
    if (!fmu_check_parameters(rules, sizeof rules / sizeof rules[0], r, log)) return false;
    if (!fmu_check_bodies(bodies, sizeof bodies / sizeof bodies[0], r, log)) return false;

    const BalanceSettings s = {
        .plant = {.m1 = r[VR_m1], .m2 = r[VR_m2], .m_rod2 = r[VR_m_rod2], .l2 = r[VR_l2],
                  .m3 = r[VR_m3], .m_rod3 = r[VR_m_rod3], .l3 = r[VR_l3], .g = r[VR_g],
                  .fp = r[VR_fp], .fa2 = r[VR_fa2], .fa3 = r[VR_fa3]},
        .Q = {r[VR_Q_q1], r[VR_Q_q2], r[VR_Q_q3], r[VR_Q_qd1], r[VR_Q_qd2], r[VR_Q_qd3]},
        .r = r[VR_R_tau1],
        .u_max = r[VR_u_max],
    };
    if (!balance_law_init(&w->law, &s)) {
        fmu_log_error(log, "no stabilizing LQR gain for these parameters and weights "
                           "(the Riccati equation has no stabilizing solution)");
        return false;
    }
    const unsigned gain_vr[BALANCE_N] = {VR_K_q1, VR_K_q2, VR_K_q3, VR_K_qd1, VR_K_qd2, VR_K_qd3};
    for (int i = 0; i < BALANCE_N; i++) values->real[gain_vr[i]] = w->law.K[i];
    return true;
}

bool model_calculate(void *workspace, FmuValues *values, bool outputs, FmuInstance *log) {
    ControllerWorkspace *w = workspace;
    (void)outputs;   /* no states: everything it computes is an output */
    double *r = values->real;
    /* angles are wrapped inside the law, so only the position and the rates saturate */
    const double x[BALANCE_N] = {saturate_input(r[VR_q1]), r[VR_q2], r[VR_q3],
                                 saturate_input(r[VR_qd1]), saturate_input(r[VR_qd2]), saturate_input(r[VR_qd3])};
    const double force = balance_law_force(&w->law, x);
    if (!isfinite(force)) {
        fmu_log_error(log, "the control law is not finite for q1 = %g, q2 = %g, q3 = %g, qd1 = %g, qd2 = %g, "
                           "qd3 = %g", x[0], x[1], x[2], x[3], x[4], x[5]);
        return false;
    }
    r[VR_tau1] = force;
    r[VR_tau2] = 0.0;
    r[VR_tau3] = 0.0;
    return true;
}

/* no continuous states, no directional derivatives, nothing but its variables to remember:
 * the framework's hooks for all of that */
#include "fmu_model_defaults.h"
