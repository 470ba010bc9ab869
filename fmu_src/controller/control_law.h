/* Swing-up and balance of the cart-pole (docs/model.md conventions: q2 = 0 upright).
 *
 * Swing-up pumps the pendulum's energy toward slightly above the upright level
 * (Astrom-Furuta: pivot acceleration k*(E - E_target)*sign(qd2*cos q2), saturated),
 * with a spring-damper on the cart position so that the cart stays on a finite
 * track, and a kick when the pendulum rests exactly hanging down. The desired pivot
 * acceleration becomes a cart force through the closed-form inverse dynamics of the
 * controller's plant model (docs/model.md), with tau2 = 0.
 * Near upright an LQR state feedback, designed on the linearization, takes over;
 * hysteresis between the catch and release angles keeps the modes from chattering.
 * The force never exceeds u_max in magnitude. */
#ifndef CONTROL_LAW_H
#define CONTROL_LAW_H

#include <stdbool.h>

typedef enum { MODE_SWING_UP = 0, MODE_BALANCE = 1 } ControlMode;

typedef struct {
    double m1, m2, l, g, fp, fa;          /* the plant, as the controller believes it */
    double m_rod;                         /* its rod's mass (uniform, hinge to tip) */
    double u_max;                         /* actuator limit [N] */
    double k_energy;                      /* swing-up gain [m/s2/J] */
    double a_swing;                       /* largest swing-up pivot acceleration [m/s2] */
    double k_cart, d_cart;                /* cart spring [1/s2] and damper [1/s] during swing-up */
    double energy_margin;                 /* target energy above upright, in units of (m2 + m_rod/2)*g*l */
    double kick;                          /* pivot acceleration that starts a pendulum at rest [m/s2] */
    double theta_catch, theta_release;    /* balance is entered below, left above [rad] */
    double Q[4], r;                       /* LQR weights on (q1, q2, qd1, qd2) and on tau1 */
} ControlSettings;

typedef struct {
    ControlSettings s;
    double K[4];                          /* tau1 = -K (q1, wrap(q2), qd1, qd2) in balance */
} ControlLaw;

/* Design the balance gain. False when the Riccati equation has no stabilizing solution. */
bool control_law_init(ControlLaw *law, const ControlSettings *settings);

/* The mode for state x = (q1, q2, qd1, qd2), given the previous one (hysteresis). */
ControlMode control_law_mode(const ControlLaw *law, ControlMode previous, const double x[4]);

/* The cart force in that mode, within +-u_max; *energy_error is the pendulum energy
 * minus the upright rest energy [J]: 1/2 J qd2^2 + s g (cos q2 - 1), with the pendulum's
 * inertia about the hinge J = (m2 + m_rod/3) l^2 and first moment s = (m2 + m_rod/2) l. */
double control_law_force(const ControlLaw *law, ControlMode mode, const double x[4], double *energy_error);

#endif
