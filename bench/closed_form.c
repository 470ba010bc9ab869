#include "closed_form.h"

#include <math.h>

void cf_forward_dynamics(const CfParameters *p, const double q[2], const double qd[2],
                         const double tau[2], double qdd[2]) {
    const double s = sin(q[1]), c = cos(q[1]);
    const double m2l = p->m2 * p->l;
    /* M = [m1 + m2, m2 l cos q2; m2 l cos q2, m2 l^2] */
    const double M11 = p->m1 + p->m2, M12 = m2l * c, M22 = m2l * p->l;
    /* r = tau - f - C */
    const double r1 = tau[0] - p->fp * qd[0] + m2l * s * qd[1] * qd[1];
    const double r2 = tau[1] - p->fa * qd[1] + m2l * p->g * s;
    /* 2x2 solve by Cramer's rule: det M = m2 l^2 (m1 + m2 sin^2 q2) > 0 */
    const double det = M11 * M22 - M12 * M12;
    qdd[0] = (M22 * r1 - M12 * r2) / det;
    qdd[1] = (M11 * r2 - M12 * r1) / det;
}
