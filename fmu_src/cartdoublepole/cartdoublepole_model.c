/* CartDoublePole: the model hooks of the FMU (see fmu_model.h). The parameters become a
 * three-joint Newton-Euler chain (cartdoublepole_chain.c); derivatives, energy and the ends of
 * both poles come from it, their directional derivatives from its tangents. */
#include <math.h>

#include "cartdoublepole_chain.h"
#include "fmu_model.h"
#include "fmu_parameters.h"
#include "model_variables.h"

enum { N_JOINTS = 3, N_STATES = 2 * N_JOINTS };

/* model_derivatives reads the inputs as one vector, model_calculate the states */
typedef char inputs_are_consecutive[VR_tau2 == VR_tau1 + 1 && VR_tau3 == VR_tau1 + 2 ? 1 : -1];
typedef char states_are_consecutive[VR_qd3 == VR_q1 + N_STATES - 1 ? 1 : -1];
typedef char derivatives_are_consecutive[VR_der_qd3 == VR_der_q1 + N_STATES - 1 ? 1 : -1];

typedef struct {
    SerialChain chain;
    SerialChainData data;
    const ScAlgorithms *algorithms;   /* those compiled for the chain's shape */
} CartDoublePoleWorkspace;

const size_t model_workspace_size = sizeof(CartDoublePoleWorkspace);

static const FmuParameterRule rules[] = {
    {"m1", VR_m1, FMU_POSITIVE, "the cart mass"},
    {"m2", VR_m2, FMU_NON_NEGATIVE, "the point mass at the end of pole 1"},
    {"m3", VR_m3, FMU_NON_NEGATIVE, "the point mass at the end of pole 2"},
    {"m_rod2", VR_m_rod2, FMU_NON_NEGATIVE, "the rod mass of pole 1"},
    {"m_rod3", VR_m_rod3, FMU_NON_NEGATIVE, "the rod mass of pole 2"},
    {"l2", VR_l2, FMU_POSITIVE, "the length of pole 1"},
    {"l3", VR_l3, FMU_POSITIVE, "the length of pole 2"},
    {"fp", VR_fp, FMU_NON_NEGATIVE, "the rail friction"},
    {"fa2", VR_fa2, FMU_NON_NEGATIVE, "the friction of the hinge of pole 1"},
    {"fa3", VR_fa3, FMU_NON_NEGATIVE, "the friction of the hinge between the poles"},
    {"g", VR_g, FMU_FINITE, "gravity"},
    {"rtol", VR_rtol, FMU_OPEN_UNIT, "the relative tolerance"},
    /* the initial state (before initialization also the states themselves) */
    {"q1_start", VR_q1_start, FMU_FINITE, "the initial state"},
    {"q2_start", VR_q2_start, FMU_FINITE, "the initial state"},
    {"q3_start", VR_q3_start, FMU_FINITE, "the initial state"},
    {"qd1_start", VR_qd1_start, FMU_FINITE, "the initial state"},
    {"qd2_start", VR_qd2_start, FMU_FINITE, "the initial state"},
    {"qd3_start", VR_qd3_start, FMU_FINITE, "the initial state"},
};

bool model_apply_parameters(void *workspace, const FmuValues *values, FmuInstance *log) {
    CartDoublePoleWorkspace *w = workspace;
    const double *r = values->real;
    if (!fmu_check_parameters(rules, sizeof rules / sizeof rules[0], r, log)) return false;
    /* a pole without mass has no inertia about its hinge: M is singular */
    bool ok = fmu_check_body_has_mass("pole 1", "m2", r[VR_m2], "m_rod2", r[VR_m_rod2], log);
    ok &= fmu_check_body_has_mass("pole 2", "m3", r[VR_m3], "m_rod3", r[VR_m_rod3], log);
    if (!ok) return false;

    /* valid one by one, masses and lengths can still overflow (or underflow) the terms of M:
     * the inertias about the hinges, the rods' m_rod l^2, the coupling of the poles, the total mass */
    const double pole2 = r[VR_m3] + r[VR_m_rod3];
    const double J2 = (r[VR_m2] + r[VR_m_rod2] / 3.0) * r[VR_l2] * r[VR_l2];   /* pole 1's own, about its hinge */
    const double J3 = (r[VR_m3] + r[VR_m_rod3] / 3.0) * r[VR_l3] * r[VR_l3];
    const double carried = pole2 * r[VR_l2] * r[VR_l2];                        /* pole 2's mass on pole 1's end */
    const double rods = r[VR_m_rod2] * r[VR_l2] * r[VR_l2] + r[VR_m_rod3] * r[VR_l3] * r[VR_l3];
    const double coupling = (r[VR_m3] + r[VR_m_rod3] / 2.0) * r[VR_l2] * r[VR_l3];
    const double total = r[VR_m1] + r[VR_m2] + r[VR_m_rod2] + pole2;
    if (!(isfinite(J2) && J2 > 0.0 && isfinite(J3) && J3 > 0.0 && isfinite(carried) && isfinite(rods) &&
          isfinite(coupling) && isfinite(total))) {
        fmu_log_error(log, "parameters m1 = %g, m2 = %g, m3 = %g, m_rod2 = %g, m_rod3 = %g, l2 = %g, l3 = %g are "
                           "out of range: the poles' inertias about their hinges (m2 + m_rod2/3)*l2^2 = %g and "
                           "(m3 + m_rod3/3)*l3^2 = %g must be finite and > 0, and (m3 + m_rod3)*l2^2 = %g, "
                           "m_rod2*l2^2 + m_rod3*l3^2 = %g, (m3 + m_rod3/2)*l2*l3 = %g and the total mass %g finite",
                      r[VR_m1], r[VR_m2], r[VR_m3], r[VR_m_rod2], r[VR_m_rod3], r[VR_l2], r[VR_l3], J2, J3, carried,
                      rods, coupling, total);
        return false;
    }

    const CartDoublePoleParameters p = {
        .m1 = r[VR_m1], .m2 = r[VR_m2], .m_rod2 = r[VR_m_rod2], .l2 = r[VR_l2],
        .m3 = r[VR_m3], .m_rod3 = r[VR_m_rod3], .l3 = r[VR_l3],
        .g = r[VR_g], .fp = r[VR_fp], .fa2 = r[VR_fa2], .fa3 = r[VR_fa3]};
    w->algorithms = cartdoublepole_build_chain(&p, &w->chain);
    return true;
}

static void log_not_finite(FmuInstance *log, const double *x, const double *tau) {
    fmu_log_error(log, "the result is not finite (q1 = %g, q2 = %g, q3 = %g, qd1 = %g, qd2 = %g, qd3 = %g, "
                       "tau1 = %g, tau2 = %g, tau3 = %g)",
                  x[0], x[1], x[2], x[3], x[4], x[5], tau[0], tau[1], tau[2]);
}

bool model_derivatives(void *workspace, const FmuValues *values, const double *x, double *dx, FmuInstance *log) {
    CartDoublePoleWorkspace *w = workspace;
    const double *tau = values->real + VR_tau1;
    double qdd[N_JOINTS];
    /* x = (q1, q2, q3, qd1, qd2, qd3), the order of the states in the model description */
    if (!w->algorithms->forward_dynamics(&w->chain, &w->data, x, x + N_JOINTS, tau, qdd)) {
        fmu_log_error(log, "the mass matrix is not positive definite at q2 = %g, q3 = %g", x[1], x[2]);
        return false;
    }
    /* huge but finite states can still overflow: say so, and hand out nothing */
    if (!(isfinite(qdd[0]) && isfinite(qdd[1]) && isfinite(qdd[2]))) {
        log_not_finite(log, x, tau);
        return false;
    }
    for (int i = 0; i < N_JOINTS; i++) {
        dx[i] = x[N_JOINTS + i];
        dx[N_JOINTS + i] = qdd[i];
    }
    return true;
}

bool model_calculate(void *workspace, FmuValues *values, bool outputs, FmuInstance *log) {
    CartDoublePoleWorkspace *w = workspace;
    double *r = values->real;
    const double *x = r + VR_q1;
    const double end2[3] = {r[VR_l2], 0.0, 0.0}, end3[3] = {r[VR_l3], 0.0, 0.0};
    double dx[N_STATES], tip2[3] = {0.0, 0.0, 0.0}, tip3[3] = {0.0, 0.0, 0.0}, energy = 0.0;

    if (!model_derivatives(workspace, values, x, dx, log)) return false;
    if (outputs) {
        w->algorithms->point_position(&w->chain, &w->data, CARTDOUBLEPOLE_POLE1, end2, tip2);
        w->algorithms->point_position(&w->chain, &w->data, CARTDOUBLEPOLE_POLE2, end3, tip3);
        energy = w->algorithms->energy(&w->chain, &w->data, x + N_JOINTS);
        /* keep the last good values when an output overflows */
        if (!(isfinite(energy) && isfinite(tip2[0]) && isfinite(tip2[2]) && isfinite(tip3[0]) &&
              isfinite(tip3[2]))) {
            log_not_finite(log, x, r + VR_tau1);
            return false;
        }
    }
    for (int k = 0; k < N_STATES; k++) r[VR_der_q1 + k] = dx[k];
    if (outputs) {
        r[VR_E] = energy;
        /* base frame: the rail is z0, up is x0 */
        r[VR_tip2_x] = tip2[2];
        r[VR_tip2_y] = tip2[0];
        r[VR_tip3_x] = tip3[2];
        r[VR_tip3_y] = tip3[0];
    }
    return true;
}

bool model_directional_derivative(void *workspace, const FmuValues *values, const double *seed,
                                  double *tangent, bool outputs, FmuInstance *log) {
    CartDoublePoleWorkspace *w = workspace;
    const double *r = values->real;
    const double *qd = r + VR_qd1, *qdd = r + VR_der_qd1;
    const double *dq = seed + VR_q1, *dqd = seed + VR_qd1, *dtau = seed + VR_tau1;
    const double end2[3] = {r[VR_l2], 0.0, 0.0}, end3[3] = {r[VR_l3], 0.0, 0.0};
    double dqdd[N_JOINTS], tip[3], dtip2[3], dtip3[3];
    (void)log;

    /* w->data holds the kinematics and the factor of M at the current values (model_calculate) */
    w->algorithms->forward_dynamics_tangent(&w->chain, &w->data, qd, qdd, dq, dqd, dtau, dqdd);
    for (int i = 0; i < N_JOINTS; i++) {
        tangent[VR_der_q1 + i] = dqd[i];
        tangent[VR_der_qd1 + i] = dqdd[i];
    }
    if (!outputs) return true;
    w->algorithms->point_position_tangent(&w->chain, &w->data, CARTDOUBLEPOLE_POLE1, end2, dq, tip, dtip2);
    w->algorithms->point_position_tangent(&w->chain, &w->data, CARTDOUBLEPOLE_POLE2, end3, dq, tip, dtip3);
    tangent[VR_E] = w->algorithms->energy_tangent(&w->chain, &w->data, qd, dq, dqd);
    tangent[VR_tip2_x] = dtip2[2];
    tangent[VR_tip2_y] = dtip2[0];
    tangent[VR_tip3_x] = dtip3[2];
    tangent[VR_tip3_y] = dtip3[0];
    return true;
}

/* everything CartDoublePole computes follows from its variables: no hidden state, and the
 * framework's model_step, model_state_count, model_get_state and model_set_state */
#define FMU_MODEL_HAS_DERIVATIVES
#define FMU_MODEL_HAS_DIRECTIONAL_DERIVATIVE
#include "fmu_model_defaults.h"
