/* LQR balance of the double inverted pendulum on a cart about upright rest.
 *
 * Coordinates as the CartDoublePole plant's: q1 the cart on the rail, q2 the first pole's
 * angle from upright (positive toward +q1), q3 the second pole's angle relative to the
 * first; tau1 the force on the cart. Each pole is a uniform rod with a point mass at its
 * end. The gain is designed at initialization on the plant's linearization about
 * upright rest (double_pole_upright_linearization) by the Riccati solver of
 * fmu_src/lqr/care.h; the force is tau1 = -K (q1, wrap(q2), wrap(q3), qd1, qd2, qd3),
 * limited to +-u_max. */
#ifndef BALANCE_LAW_H
#define BALANCE_LAW_H

#include <stdbool.h>

#define BALANCE_N 6   /* states (q1, q2, q3, qd1, qd2, qd3) */

typedef struct {
    double m1;                 /* cart mass */
    double m2, m_rod2, l2;     /* first pole: point mass at its end, rod mass, length */
    double m3, m_rod3, l3;     /* second pole, hinged at the end of the first */
    double g;                  /* gravity */
    double fp, fa2, fa3;       /* viscous friction: rail, first hinge, second hinge */
} DoublePolePlant;

typedef struct {
    DoublePolePlant plant;     /* the plant, as the controller believes it */
    double Q[BALANCE_N], r;    /* LQR weights on the states and on tau1 */
    double u_max;              /* actuator limit [N] */
} BalanceSettings;

typedef struct {
    double K[BALANCE_N];
    double u_max;
} BalanceLaw;

/* The linearization about upright rest, x' = A x + B tau1 for x = (q, qd): A is 6 x 6
 * row-major, B has 6 entries. The plant must be valid (m1, l2, l3 > 0; each pole with
 * mass): its mass matrix is then positive definite. */
void double_pole_upright_linearization(const DoublePolePlant *plant, double A[BALANCE_N * BALANCE_N],
                                       double B[BALANCE_N]);

/* Design the gain. False when the Riccati equation has no stabilizing solution. */
bool balance_law_init(BalanceLaw *law, const BalanceSettings *settings);

/* The cart force for state x, within +-u_max; angles are wrapped into (-pi, pi] first. */
double balance_law_force(const BalanceLaw *law, const double x[BALANCE_N]);

#endif
