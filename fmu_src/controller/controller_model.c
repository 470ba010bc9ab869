/* CartPoleController: the model hooks (see fmu_model.h). A sampled controller: its
 * outputs follow its inputs at once (direct feedthrough), and the mode that the
 * hysteresis remembers is committed at each communication step. */
#include <math.h>

#include "cartpole_rules.h"
#include "control_law.h"
#include "control_math.h"
#include "control_rules.h"
#include "fmu_model.h"
#include "model_variables.h"

typedef struct {
    ControlLaw law;
    ControlMode committed_mode;   /* the mode at the end of the last step */
    ControlMode mode;             /* the mode for the current inputs */
} ControllerWorkspace;

const size_t model_workspace_size = sizeof(ControllerWorkspace);

/* the plant as the controller believes it (cartpole_rules.h), then the law's own settings */
static const FmuParameterRule rules[] = {
    CARTPOLE_RULES,
    CONTROL_FORCE_LIMIT_RULE,
    FMU_RULE(k_energy, FMU_NON_NEGATIVE, "the swing-up gain"),
    FMU_RULE(a_swing, FMU_NON_NEGATIVE, "the largest swing-up acceleration"),
    FMU_RULE(k_cart, FMU_NON_NEGATIVE, "the cart spring"),
    FMU_RULE(d_cart, FMU_NON_NEGATIVE, "the cart damper"),
    FMU_RULE(energy_margin, FMU_NON_NEGATIVE, "the energy margin"),
    FMU_RULE(kick, FMU_NON_NEGATIVE, "the kick"),
    FMU_RULE(theta_catch, FMU_POSITIVE, "the catch angle"),
    LQR_STATE_WEIGHT_RULE(Q_q1), LQR_STATE_WEIGHT_RULE(Q_q2), LQR_STATE_WEIGHT_RULE(Q_qd1),
    LQR_STATE_WEIGHT_RULE(Q_qd2), LQR_FORCE_WEIGHT_RULE,
};
static const FmuBodyRule bodies[] = {CARTPOLE_BODIES};

bool model_apply_parameters(void *workspace, const FmuValues *values, FmuInstance *log) {
    ControllerWorkspace *w = workspace;
    const double *r = values->real;
    bool ok = fmu_check_parameters(rules, sizeof rules / sizeof rules[0], r, log);
    if (!(r[VR_theta_release] > r[VR_theta_catch] && r[VR_theta_release] <= CONTROL_PI)) {
        fmu_log_error(log, "parameter theta_release = %g is invalid: it must lie in (theta_catch = %g, pi]",
                      r[VR_theta_release], r[VR_theta_catch]);
        ok = false;
    }
    ok = ok && fmu_check_bodies(bodies, sizeof bodies / sizeof bodies[0], r, log);
    if (!ok) return false;

    const ControlSettings s = {
        r[VR_m1], r[VR_m2], r[VR_l], r[VR_g], r[VR_fp], r[VR_fa], r[VR_m_rod],
        r[VR_u_max], r[VR_k_energy], r[VR_a_swing], r[VR_k_cart], r[VR_d_cart],
        r[VR_energy_margin], r[VR_kick], r[VR_theta_catch], r[VR_theta_release],
        {r[VR_Q_q1], r[VR_Q_q2], r[VR_Q_qd1], r[VR_Q_qd2]}, r[VR_R_tau1],
    };
    if (!control_law_init(&w->law, &s)) {
        fmu_log_error(log, "no stabilizing LQR gain for these parameters and weights "
                           "(the Riccati equation has no stabilizing solution)");
        return false;
    }
    values->real[VR_K_q1] = w->law.K[0];
    values->real[VR_K_q2] = w->law.K[1];
    values->real[VR_K_qd1] = w->law.K[2];
    values->real[VR_K_qd2] = w->law.K[3];
    return true;
}

bool model_calculate(void *workspace, FmuValues *values, bool outputs, FmuInstance *log) {
    ControllerWorkspace *w = workspace;
    (void)outputs;   /* no states: everything it computes is an output */
    double *r = values->real;
    /* angles are wrapped inside the law, so only the rates and position saturate */
    const double x[4] = {saturate_input(r[VR_q1]), r[VR_q2], saturate_input(r[VR_qd1]), saturate_input(r[VR_qd2])};
    double energy_error;
    const ControlMode mode = control_law_mode(&w->law, w->committed_mode, x);
    const double force = control_law_force(&w->law, mode, x, &energy_error);
    if (!isfinite(force) || !isfinite(energy_error)) {
        fmu_log_error(log, "the control law is not finite for q1 = %g, q2 = %g, qd1 = %g, qd2 = %g",
                      x[0], x[1], x[2], x[3]);
        return false;
    }
    w->mode = mode;
    r[VR_tau1] = force;
    r[VR_tau2] = 0.0;
    r[VR_energy_error] = energy_error;
    values->integer[VR_mode] = (int)w->mode;
    return true;
}

bool model_step(void *workspace, FmuValues *values, double t, double h, FmuInstance *log) {
    ControllerWorkspace *w = workspace;
    (void)values;
    (void)t;
    (void)h;
    (void)log;
    w->committed_mode = w->mode;
    return true;
}

/* the hysteresis remembers the mode committed at the last step */
const size_t model_state_count = 1;

void model_get_state(const void *workspace, double *state) {
    const ControllerWorkspace *w = workspace;
    state[0] = (double)w->committed_mode;
}

bool model_set_state(void *workspace, const double *state, FmuInstance *log) {
    ControllerWorkspace *w = workspace;
    if (state[0] != (double)MODE_SWING_UP && state[0] != (double)MODE_BALANCE) {
        fmu_log_error(log, "the state holds mode %g, which is neither swing-up (0) nor balance (1)", state[0]);
        return false;
    }
    w->committed_mode = (ControlMode)(int)state[0];
    return true;
}

/* no continuous states, no directional derivatives: the framework's model_derivatives and
 * model_directional_derivative */
#define FMU_MODEL_HAS_HIDDEN_STATE
#include "fmu_model_defaults.h"
