/* CartPoleController: the model hooks (see fmu_model.h). A sampled controller: its
 * outputs follow its inputs at once (direct feedthrough), and the mode that the
 * hysteresis remembers is committed at each communication step. */
#include <math.h>

#include "control_law.h"
#include "fmu_model.h"
#include "model_variables.h"

typedef struct {
    ControlLaw law;
    ControlMode committed_mode;   /* the mode at the end of the last step */
    ControlMode mode;             /* the mode for the current inputs */
} ControllerWorkspace;

const size_t model_workspace_size = sizeof(ControllerWorkspace);

#define PI 3.14159265358979323846
/* Measured states beyond this magnitude are treated as this magnitude: far outside any
 * physical motion of the cart-pole, and small enough that no term of the law overflows,
 * so the force stays defined (and saturated) for every finite input. */
#define INPUT_LIMIT 1e6

static double saturate(double x) { return x > INPUT_LIMIT ? INPUT_LIMIT : x < -INPUT_LIMIT ? -INPUT_LIMIT : x; }

static bool at_least(FmuInstance *log, const char *name, double value, double bound, bool strict) {
    if (isfinite(value) && (strict ? value > bound : value >= bound)) return true;
    fmu_log_error(log, "parameter %s = %g is invalid: it must be finite and %s %g", name, value,
                  strict ? ">" : ">=", bound);
    return false;
}

bool model_apply_parameters(void *workspace, const FmuValues *values, FmuInstance *log) {
    ControllerWorkspace *w = workspace;
    const double *r = values->real;
    bool ok = at_least(log, "m1", r[VR_m1], 0.0, true);
    ok &= at_least(log, "m2", r[VR_m2], 0.0, false);
    ok &= at_least(log, "m_rod", r[VR_m_rod], 0.0, false);
    ok &= at_least(log, "l", r[VR_l], 0.0, true);
    ok &= at_least(log, "fp", r[VR_fp], 0.0, false);
    ok &= at_least(log, "fa", r[VR_fa], 0.0, false);
    if (!isfinite(r[VR_g])) {
        fmu_log_error(log, "parameter g = %g is invalid: gravity must be finite", r[VR_g]);
        ok = false;
    }
    ok &= at_least(log, "u_max", r[VR_u_max], 0.0, true);
    ok &= at_least(log, "k_energy", r[VR_k_energy], 0.0, false);
    ok &= at_least(log, "a_swing", r[VR_a_swing], 0.0, false);
    ok &= at_least(log, "k_cart", r[VR_k_cart], 0.0, false);
    ok &= at_least(log, "d_cart", r[VR_d_cart], 0.0, false);
    ok &= at_least(log, "energy_margin", r[VR_energy_margin], 0.0, false);
    ok &= at_least(log, "kick", r[VR_kick], 0.0, false);
    ok &= at_least(log, "theta_catch", r[VR_theta_catch], 0.0, true);
    ok &= at_least(log, "Q_q1", r[VR_Q_q1], 0.0, false);
    ok &= at_least(log, "Q_q2", r[VR_Q_q2], 0.0, false);
    ok &= at_least(log, "Q_qd1", r[VR_Q_qd1], 0.0, false);
    ok &= at_least(log, "Q_qd2", r[VR_Q_qd2], 0.0, false);
    ok &= at_least(log, "R_tau1", r[VR_R_tau1], 0.0, true);
    if (!(r[VR_theta_release] > r[VR_theta_catch] && r[VR_theta_release] <= PI)) {
        fmu_log_error(log, "parameter theta_release = %g is invalid: it must lie in (theta_catch = %g, pi]",
                      r[VR_theta_release], r[VR_theta_catch]);
        ok = false;
    }
    /* each mass may be zero, not both: the pendulum needs inertia about the hinge */
    if (ok && !(r[VR_m2] + r[VR_m_rod] > 0.0)) {
        fmu_log_error(log, "parameters m2 = %g and m_rod = %g are invalid: the pendulum has no mass, "
                           "m2 + m_rod must be > 0 (one of the tip mass and the rod mass may be zero)",
                      r[VR_m2], r[VR_m_rod]);
        ok = false;
    }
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
    const double x[4] = {saturate(r[VR_q1]), r[VR_q2], saturate(r[VR_qd1]), saturate(r[VR_qd2])};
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
