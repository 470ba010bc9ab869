/* CartPole: the model hooks of the FMU (see fmu_model.h). Parameters become a
 * Newton-Euler chain; derivatives and outputs come from it. */
#include <math.h>

#include "cartpole_chain.h"
#include "fmu_model.h"
#include "fmu_parameters.h"
#include "model_variables.h"

/* model_derivatives reads the inputs as one vector */
typedef char tau_value_references_are_consecutive[VR_tau2 == VR_tau1 + 1 ? 1 : -1];

typedef struct {
    SerialChain chain;
    SerialChainData data;
    const ScAlgorithms *algorithms;   /* those compiled for the chain's shape */
} CartPoleWorkspace;

const size_t model_workspace_size = sizeof(CartPoleWorkspace);

static const FmuParameterRule rules[] = {
    {"m1", VR_m1, FMU_POSITIVE, "the cart mass"},
    {"m2", VR_m2, FMU_NON_NEGATIVE, "the tip mass"},
    {"m_rod", VR_m_rod, FMU_NON_NEGATIVE, "the rod mass"},
    {"l", VR_l, FMU_POSITIVE, "the rod length"},
    {"fp", VR_fp, FMU_NON_NEGATIVE, "the rail friction"},
    {"fa", VR_fa, FMU_NON_NEGATIVE, "the hinge friction"},
    {"g", VR_g, FMU_FINITE, "gravity"},
    {"rtol", VR_rtol, FMU_OPEN_UNIT, "the relative tolerance"},
    /* the initial state (before initialization also the states themselves, see fmu_touch) */
    {"q1_start", VR_q1_start, FMU_FINITE, "the initial state"},
    {"q2_start", VR_q2_start, FMU_FINITE, "the initial state"},
    {"qd1_start", VR_qd1_start, FMU_FINITE, "the initial state"},
    {"qd2_start", VR_qd2_start, FMU_FINITE, "the initial state"},
};

bool model_apply_parameters(void *workspace, const FmuValues *values, FmuInstance *log) {
    CartPoleWorkspace *w = workspace;
    const double *r = values->real;
    bool ok = fmu_check_parameters(rules, sizeof rules / sizeof rules[0], r, log);
    ok = ok && fmu_check_body_has_mass("the pendulum", "m2", r[VR_m2], "m_rod", r[VR_m_rod], log);
    /* valid one by one, the masses and length can still overflow the inertia terms:
     * J = (m2 + m_rod/3) l^2 about the hinge, the rod's m_rod l^2 and the total mass */
    const double mp = r[VR_m2] + r[VR_m_rod];
    const double pole_inertia = (r[VR_m2] + r[VR_m_rod] / 3.0) * r[VR_l] * r[VR_l];
    const double rod_inertia = r[VR_m_rod] * r[VR_l] * r[VR_l];
    if (ok && !(isfinite(pole_inertia) && pole_inertia > 0.0 && isfinite(rod_inertia) && isfinite(mp) &&
                isfinite(r[VR_m1] + mp))) {
        fmu_log_error(log, "parameters m1 = %g, m2 = %g, m_rod = %g, l = %g are out of range: "
                           "(m2 + m_rod/3)*l^2 = %g, m_rod*l^2 = %g and m1 + m2 + m_rod = %g must be finite "
                           "and the first > 0",
                      r[VR_m1], r[VR_m2], r[VR_m_rod], r[VR_l], pole_inertia, rod_inertia, r[VR_m1] + mp);
        ok = false;
    }
    if (!ok) return false;

    const CartPoleParameters p = {r[VR_m1], r[VR_m2], r[VR_l], r[VR_g], r[VR_fp], r[VR_fa], r[VR_m_rod]};
    w->algorithms = cartpole_build_chain(&p, &w->chain);
    return true;
}

bool model_derivatives(void *workspace, const FmuValues *values, const double *x, double *dx, FmuInstance *log) {
    CartPoleWorkspace *w = workspace;
    const double *tau = values->real + VR_tau1;   /* (tau1, tau2): consecutive value references */
    double qdd[2];
    /* x = (q1, q2, qd1, qd2), the order of the states in the model description */
    if (!w->algorithms->forward_dynamics(&w->chain, &w->data, x, x + 2, tau, qdd)) {
        fmu_log_error(log, "the mass matrix is not positive definite at q2 = %g", x[1]);
        return false;
    }
    /* huge but finite states can still overflow: say so, and hand out nothing */
    if (!isfinite(qdd[0]) || !isfinite(qdd[1])) {
        fmu_log_error(log, "the result is not finite (q1 = %g, q2 = %g, qd1 = %g, qd2 = %g, tau1 = %g, tau2 = %g)",
                      x[0], x[1], x[2], x[3], tau[0], tau[1]);
        return false;
    }
    dx[0] = x[2];
    dx[1] = x[3];
    dx[2] = qdd[0];
    dx[3] = qdd[1];
    return true;
}

bool model_calculate(void *workspace, FmuValues *values, bool outputs, FmuInstance *log) {
    CartPoleWorkspace *w = workspace;
    double *r = values->real;
    const double x[4] = {r[VR_q1], r[VR_q2], r[VR_qd1], r[VR_qd2]};
    double dx[4], tip[3] = {0.0, 0.0, 0.0}, energy = 0.0;

    if (!model_derivatives(workspace, values, x, dx, log)) return false;
    if (outputs) {
        const double tip_in_pole[3] = {r[VR_l], 0.0, 0.0};
        w->algorithms->point_position(&w->chain, &w->data, 1, tip_in_pole, tip);
        energy = w->algorithms->energy(&w->chain, &w->data, x + 2);
        /* keep the last good values when an output overflows */
        if (!isfinite(energy) || !isfinite(tip[0]) || !isfinite(tip[2])) {
            fmu_log_error(log, "the result is not finite (q1 = %g, q2 = %g, qd1 = %g, qd2 = %g, tau1 = %g, "
                          "tau2 = %g)", x[0], x[1], x[2], x[3], r[VR_tau1], r[VR_tau2]);
            return false;
        }
    }
    r[VR_der_q1] = dx[0];
    r[VR_der_q2] = dx[1];
    r[VR_der_qd1] = dx[2];
    r[VR_der_qd2] = dx[3];
    if (outputs) {
        r[VR_E] = energy;
        r[VR_tip_x] = tip[2];   /* along the rail, z0 */
        r[VR_tip_y] = tip[0];   /* height above the pivot, x0 */
    }
    return true;
}

bool model_directional_derivative(void *workspace, const FmuValues *values, const double *seed,
                                  double *tangent, bool outputs, FmuInstance *log) {
    CartPoleWorkspace *w = workspace;
    const double *r = values->real;
    const double qd[2] = {r[VR_qd1], r[VR_qd2]};
    const double qdd[2] = {r[VR_der_qd1], r[VR_der_qd2]};
    const double dq[2] = {seed[VR_q1], seed[VR_q2]};
    const double dqd[2] = {seed[VR_qd1], seed[VR_qd2]};
    const double dtau[2] = {seed[VR_tau1], seed[VR_tau2]};
    double dqdd[2], tip[3], dtip[3];
    const double tip_in_pole[3] = {r[VR_l], 0.0, 0.0};
    (void)log;

    /* w->data holds kinematics and the factor of M at the current values (model_calculate) */
    w->algorithms->forward_dynamics_tangent(&w->chain, &w->data, qd, qdd, dq, dqd, dtau, dqdd);
    tangent[VR_der_q1] = dqd[0];
    tangent[VR_der_q2] = dqd[1];
    tangent[VR_der_qd1] = dqdd[0];
    tangent[VR_der_qd2] = dqdd[1];
    if (!outputs) return true;
    w->algorithms->point_position_tangent(&w->chain, &w->data, 1, tip_in_pole, dq, tip, dtip);
    tangent[VR_E] = w->algorithms->energy_tangent(&w->chain, &w->data, qd, dq, dqd);
    tangent[VR_tip_x] = dtip[2];
    tangent[VR_tip_y] = dtip[0];
    return true;
}

/* everything CartPole computes follows from its variables: no hidden state, and the
 * framework's model_step, model_state_count, model_get_state and model_set_state */
#define FMU_MODEL_HAS_DERIVATIVES
#define FMU_MODEL_HAS_DIRECTIONAL_DERIVATIVE
#include "fmu_model_defaults.h"
