#include "balance_law.h"

#include <math.h>

#include "care.h"
#include "control_math.h"
#include "rod_body.h"

/* Inverse of the symmetric positive definite 3 x 3 matrix M by its cofactors. */
static void invert3(const double M[3][3], double Mi[3][3]) {
    const double c00 = M[1][1] * M[2][2] - M[1][2] * M[2][1];
    const double c01 = M[1][2] * M[2][0] - M[1][0] * M[2][2];
    const double c02 = M[1][0] * M[2][1] - M[1][1] * M[2][0];
    const double det = M[0][0] * c00 + M[0][1] * c01 + M[0][2] * c02;
    Mi[0][0] = c00 / det;
    Mi[1][0] = c01 / det;
    Mi[2][0] = c02 / det;
    Mi[0][1] = (M[0][2] * M[2][1] - M[0][1] * M[2][2]) / det;
    Mi[1][1] = (M[0][0] * M[2][2] - M[0][2] * M[2][0]) / det;
    Mi[2][1] = (M[0][1] * M[2][0] - M[0][0] * M[2][1]) / det;
    Mi[0][2] = (M[0][1] * M[1][2] - M[0][2] * M[1][1]) / det;
    Mi[1][2] = (M[0][2] * M[1][0] - M[0][0] * M[1][2]) / det;
    Mi[2][2] = (M[0][0] * M[1][1] - M[0][1] * M[1][0]) / det;
}

void double_pole_upright_linearization(const DoublePolePlant *p, double A[BALANCE_N * BALANCE_N],
                                       double B[BALANCE_N]) {
    /* Lagrangian in the absolute pole angles (q2, phi = q2 + q3), each pole summed up by its
     * mass, first moment and inertia about its own hinge (rod_body.h); the second pole's whole mass
     * rides on the end of the first:
     *   mp3 = m3 + m_rod3, s3 = (m3 + m_rod3/2) l3, J3 = (m3 + m_rod3/3) l3^2,
     *   a = (m2 + m_rod2/2) l2 + mp3 l2     (first moment of everything the first hinge carries),
     *   b = (m2 + m_rod2/3) l2^2 + mp3 l2^2 (its inertia, the second pole as a point at its end),
     *   c = l2 s3                           (coupling of the two poles).
     * At upright rest, in (q1, q2, phi): M = [[mt, a, s3], [a, b, c], [s3, c, J3]], potential
     * g (a cos q2 + s3 cos phi). With phi = q2 + q3 (q = T (q1, q2, q3)), the relative
     * coordinates have M_q = T'MT and the stiffness g T' diag(0, a, s3) T: */
    const double mp3 = p->m3 + p->m_rod3;
    const double mt = p->m1 + p->m2 + p->m_rod2 + mp3;
    const double s3 = rod_moment_mass(p->m3, p->m_rod3) * p->l3;
    const double J3 = rod_inertia_mass(p->m3, p->m_rod3) * p->l3 * p->l3;
    const double a = (rod_moment_mass(p->m2, p->m_rod2) + mp3) * p->l2;
    const double b = (rod_inertia_mass(p->m2, p->m_rod2) + mp3) * p->l2 * p->l2;
    const double c = p->l2 * s3;
    const double M[3][3] = {
        {mt, a + s3, s3},
        {a + s3, b + 2.0 * c + J3, c + J3},
        {s3, c + J3, J3},
    };
    const double S[3][3] = {                 /* generalized force per unit angle: M_q qdd = S q + ... */
        {0.0, 0.0, 0.0},
        {0.0, p->g * (a + s3), p->g * s3},
        {0.0, p->g * s3, p->g * s3},
    };
    const double f[3] = {p->fp, p->fa2, p->fa3};   /* joint friction: -f_i qd_i */
    double Mi[3][3];
    invert3(M, Mi);

    /* x' = (qd, Mi (S q - f qd + e1 tau1)) */
    for (int i = 0; i < BALANCE_N * BALANCE_N; i++) A[i] = 0.0;
    for (int i = 0; i < 3; i++) {
        A[i * BALANCE_N + 3 + i] = 1.0;
        for (int j = 0; j < 3; j++) {
            double stiffness = 0.0;
            for (int k = 0; k < 3; k++) stiffness += Mi[i][k] * S[k][j];
            A[(3 + i) * BALANCE_N + j] = stiffness;
            A[(3 + i) * BALANCE_N + 3 + j] = -Mi[i][j] * f[j];
        }
        B[i] = 0.0;
        B[3 + i] = Mi[i][0];
    }
}

bool balance_law_init(BalanceLaw *law, const BalanceSettings *s) {
    double A[BALANCE_N * BALANCE_N], B[BALANCE_N], Q[BALANCE_N * BALANCE_N], P[BALANCE_N * BALANCE_N];
    double_pole_upright_linearization(&s->plant, A, B);
    for (int i = 0; i < BALANCE_N * BALANCE_N; i++) Q[i] = 0.0;
    for (int i = 0; i < BALANCE_N; i++) Q[i * BALANCE_N + i] = s->Q[i];
    law->u_max = s->u_max;
    return care_solve(BALANCE_N, A, B, Q, s->r, P, law->K);
}

double balance_law_force(const BalanceLaw *law, const double x[BALANCE_N]) {
    const double e[BALANCE_N] = {x[0], wrap_angle(x[1]), wrap_angle(x[2]), x[3], x[4], x[5]};
    double u = 0.0;
    for (int i = 0; i < BALANCE_N; i++) u -= law->K[i] * e[i];
    return clamp(u, law->u_max);
}
