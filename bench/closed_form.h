/* The cart-pole's forward dynamics typed out from docs/model.md's closed form: the baseline
 * that the Newton-Euler path is measured against (bench only, not part of any FMU). */
#ifndef CLOSED_FORM_H
#define CLOSED_FORM_H

typedef struct {
    double m1, m2, l, g, fp, fa;
} CfParameters;

/* qdd = M^-1 (tau - f - C) with M, C, f as docs/model.md writes them. */
void cf_forward_dynamics(const CfParameters *p, const double q[2], const double qd[2],
                         const double tau[2], double qdd[2]);

#endif
