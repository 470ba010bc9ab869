#include "control_law.h"

#include <math.h>

#include "care.h"
#include "control_math.h"
#include "rod_body.h"

/* |qd2 cos q2| below this counts as resting: the energy law has no direction there */
#define REST_RATE 1e-9

/* The pendulum (tip mass and rod, rod_body.h) as the law sees it: mass mp = m2 + m_rod,
 * first moment s = (m2 + m_rod/2) l and inertia J = (m2 + m_rod/3) l^2 about the hinge, s g
 * its potential energy upright, above the pivot. m_rod = 0 gives the point-mass numbers m2,
 * m2 l, m2 l^2, m2 g l bit for bit. */
static double pendulum_mass(const ControlSettings *s) { return s->m2 + s->m_rod; }
static double moment_mass(const ControlSettings *s) { return rod_moment_mass(s->m2, s->m_rod); }
static double inertia_mass(const ControlSettings *s) { return rod_inertia_mass(s->m2, s->m_rod); }
static double first_moment(const ControlSettings *s) { return moment_mass(s) * s->l; }
static double hinge_inertia(const ControlSettings *s) { return inertia_mass(s) * s->l * s->l; }
static double upright_energy(const ControlSettings *s) { return moment_mass(s) * s->g * s->l; }
/* J / s: the length of the simple pendulum that swings as this one does */
static double equivalent_length(const ControlSettings *s) { return s->l * (inertia_mass(s) / moment_mass(s)); }

bool control_law_init(ControlLaw *law, const ControlSettings *s) {
    law->s = *s;
    /* linearization about upright: M0 qdd = (tau1 - fp qd1, s g q2 - fa qd2),
     * M0 = [[m1 + mp, s], [s, J]] */
    const double a = s->m1 + pendulum_mass(s), b = first_moment(s), d = hinge_inertia(s);
    const double det = a * d - b * b;                      /* >= m1 J > 0 */
    const double Mi[2][2] = {{d / det, -b / det}, {-b / det, a / det}};
    const double stiffness = upright_energy(s);
    const double A[16] = {
        0, 0, 1, 0,
        0, 0, 0, 1,
        0, Mi[0][1] * stiffness, -Mi[0][0] * s->fp, -Mi[0][1] * s->fa,
        0, Mi[1][1] * stiffness, -Mi[1][0] * s->fp, -Mi[1][1] * s->fa,
    };
    const double B[4] = {0, 0, Mi[0][0], Mi[1][0]};
    const double Q[16] = {s->Q[0], 0, 0, 0, 0, s->Q[1], 0, 0, 0, 0, s->Q[2], 0, 0, 0, 0, s->Q[3]};
    double P[16];
    return care_solve(4, A, B, Q, s->r, P, law->K);
}

ControlMode control_law_mode(const ControlLaw *law, ControlMode previous, const double x[4]) {
    const double theta = fabs(wrap_angle(x[1]));
    if (previous == MODE_SWING_UP && theta < law->s.theta_catch) return MODE_BALANCE;
    if (previous == MODE_BALANCE && theta > law->s.theta_release) return MODE_SWING_UP;
    return previous;
}

double control_law_force(const ControlLaw *law, ControlMode mode, const double x[4], double *energy_error) {
    const ControlSettings *s = &law->s;
    const double q1 = x[0], theta = wrap_angle(x[1]), qd1 = x[2], qd2 = x[3];
    const double c = cos(theta), sn = sin(theta);
    const double upright = upright_energy(s), J = hinge_inertia(s), moment = first_moment(s);
    const double energy = 0.5 * J * qd2 * qd2 + upright * (c - 1.0);
    *energy_error = energy;

    if (mode == MODE_BALANCE) {
        const double u = -(law->K[0] * q1 + law->K[1] * theta + law->K[2] * qd1 + law->K[3] * qd2);
        return clamp(u, s->u_max);
    }

    /* swing-up: pivot acceleration that pumps energy toward the target */
    const double direction = qd2 * c;
    double accel = fabs(direction) < REST_RATE
                       ? s->kick
                       : s->k_energy * (energy - s->energy_margin * upright) * (direction > 0 ? 1.0 : -1.0);
    accel = clamp(accel, s->a_swing) - s->k_cart * q1 - s->d_cart * qd1;

    /* the force that gives the cart this acceleration (closed-form inverse dynamics, tau2 = 0):
     * J qdd2 = s (g sin q2 - cos q2 accel) - fa qd2, then the cart's row of M qdd + C + f = tau */
    const double qdd2 = (s->g * sn - c * accel) / equivalent_length(s) - s->fa * qd2 / J;
    const double u = (s->m1 + pendulum_mass(s)) * accel + moment * c * qdd2 - moment * sn * qd2 * qd2 +
                     s->fp * qd1;
    return clamp(u, s->u_max);
}
