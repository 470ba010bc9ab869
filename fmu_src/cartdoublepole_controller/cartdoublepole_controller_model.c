/* CartDoublePoleController: the model hooks (see fmu_model.h). A sampled LQR state
 * feedback: its outputs follow its inputs at once (direct feedthrough) and it has no
 * state of its own, so a Co-Simulation step has nothing to do. */
#include <math.h>

#include "balance_law.h"
#include "fmu_model.h"
#include "model_variables.h"

typedef struct {
    BalanceLaw law;
} ControllerWorkspace;

const size_t model_workspace_size = sizeof(ControllerWorkspace);

/* Measured states beyond this magnitude are treated as this magnitude: far outside any
 * physical motion, and small enough that K x cannot overflow, so the force stays defined
 * (and saturated) for every finite input. */
#define INPUT_LIMIT 1e6

static double saturate(double x) { return x > INPUT_LIMIT ? INPUT_LIMIT : x < -INPUT_LIMIT ? -INPUT_LIMIT : x; }

static bool at_least(FmuInstance *log, const char *name, double value, double bound, bool strict) {
    if (isfinite(value) && (strict ? value > bound : value >= bound)) return true;
    fmu_log_error(log, "parameter %s = %g is invalid: it must be finite and %s %g", name, value,
                  strict ? ">" : ">=", bound);
    return false;
}

/* each of a pole's two masses may be zero, not both: the pole needs inertia about its hinge */
static bool pole_has_mass(FmuInstance *log, const char *m, double m_value, const char *rod, double rod_value) {
    if (m_value + rod_value > 0.0) return true;
    fmu_log_error(log, "parameters %s = %g and %s = %g are invalid: the pole has no mass, %s + %s must be > 0 "
                       "(one of the point mass and the rod mass may be zero)", m, m_value, rod, rod_value, m, rod);
    return false;
}

bool model_apply_parameters(void *workspace, const FmuValues *values, FmuInstance *log) {
    ControllerWorkspace *w = workspace;
    const double *r = values->real;
    bool ok = at_least(log, "m1", r[VR_m1], 0.0, true);
    ok &= at_least(log, "m2", r[VR_m2], 0.0, false);
    ok &= at_least(log, "m3", r[VR_m3], 0.0, false);
    ok &= at_least(log, "m_rod2", r[VR_m_rod2], 0.0, false);
    ok &= at_least(log, "m_rod3", r[VR_m_rod3], 0.0, false);
    ok &= at_least(log, "l2", r[VR_l2], 0.0, true);
    ok &= at_least(log, "l3", r[VR_l3], 0.0, true);
    ok &= at_least(log, "fp", r[VR_fp], 0.0, false);
    ok &= at_least(log, "fa2", r[VR_fa2], 0.0, false);
    ok &= at_least(log, "fa3", r[VR_fa3], 0.0, false);
    if (!isfinite(r[VR_g])) {
        fmu_log_error(log, "parameter g = %g is invalid: gravity must be finite", r[VR_g]);
        ok = false;
    }
    ok &= at_least(log, "u_max", r[VR_u_max], 0.0, true);
    ok &= at_least(log, "Q_q1", r[VR_Q_q1], 0.0, false);
    ok &= at_least(log, "Q_q2", r[VR_Q_q2], 0.0, false);
    ok &= at_least(log, "Q_q3", r[VR_Q_q3], 0.0, false);
    ok &= at_least(log, "Q_qd1", r[VR_Q_qd1], 0.0, false);
    ok &= at_least(log, "Q_qd2", r[VR_Q_qd2], 0.0, false);
    ok &= at_least(log, "Q_qd3", r[VR_Q_qd3], 0.0, false);
    ok &= at_least(log, "R_tau1", r[VR_R_tau1], 0.0, true);
    /* only once the masses are known to be finite and >= 0 */
    if (ok) {
        ok &= pole_has_mass(log, "m2", r[VR_m2], "m_rod2", r[VR_m_rod2]);
        ok &= pole_has_mass(log, "m3", r[VR_m3], "m_rod3", r[VR_m_rod3]);
    }
    if (!ok) return false;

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
    const double x[BALANCE_N] = {saturate(r[VR_q1]), r[VR_q2], r[VR_q3],
                                 saturate(r[VR_qd1]), saturate(r[VR_qd2]), saturate(r[VR_qd3])};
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
