/* Forward-mode derivatives of the Newton-Euler recursion: every quantity of
 * ne_sweep (serial_chain_recursion.h) carries a tangent t*, its derivative along a direction
 * (dq, dqd, dqdd) of the joint coordinates. Two facts do the work:
 *   revolute joint:  dR = R [e]x dq,  so d(R^T v) = R^T dv + dq (R^T v) x e
 *                    and d(R v) = R (dv + dq e x v);
 *   prismatic joint: dp = R e dq (the joint slides its origin along the axis). */
#include <string.h>

#include "serial_chain.h"
#include "spd_solve.h"
#include "vec3.h"

/* out = v x e_axis */
static void cross_axis(const double v[3], int axis, double out[3]) {
    out[axis] = 0.0;
    out[(axis + 1) % 3] = v[(axis + 2) % 3];
    out[(axis + 2) % 3] = -v[(axis + 1) % 3];
}

/* out += s * v */
static void v3_axpy(double s, const double v[3], double out[3]) {
    out[0] += s * v[0]; out[1] += s * v[1]; out[2] += s * v[2];
}

/* value and tangent of R^T v for joint i */
static void rotate_in(const SerialChain *chain, const SerialChainData *data, int i, const double *dq,
                      const double v[3], const double tv[3], double out[3], double tout[3]) {
    const double *R = &data->R[i][0][0];
    m3_tmul(R, v, out);
    m3_tmul(R, tv, tout);
    if (chain->shape.type[i] == SC_REVOLUTE) {
        double x[3];
        cross_axis(out, chain->shape.axis[i], x);
        v3_axpy(dq[i], x, tout);
    }
}

/* value and tangent of R v for joint i */
static void rotate_out(const SerialChain *chain, const SerialChainData *data, int i, const double *dq,
                       const double v[3], const double tv[3], double out[3], double tout[3]) {
    const double *R = &data->R[i][0][0];
    double t[3] = {tv[0], tv[1], tv[2]};
    if (chain->shape.type[i] == SC_REVOLUTE) {
        double x[3];
        cross_axis(v, chain->shape.axis[i], x);   /* v x e = -(e x v) */
        v3_axpy(-dq[i], x, t);
    }
    m3_mul(R, v, out);
    m3_mul(R, t, tout);
}

/* tangent of the joint origin p_i in the parent frame */
static void origin_tangent(const SerialChain *chain, const SerialChainData *data, int i, const double *dq,
                           double dp[3]) {
    const int ax = chain->shape.axis[i];
    for (int r = 0; r < 3; r++)
        dp[r] = chain->shape.type[i] == SC_PRISMATIC ? data->R[i][r][ax] * dq[i] : 0.0;
}

void sc_inverse_dynamics_tangent(const SerialChain *chain, const SerialChainData *data, const double *qd,
                                 const double *qdd, const double *dq, const double *dqd, const double *dqdd,
                                 bool with_gravity, double *tau, double *dtau) {
    const int n = chain->shape.n;
    double f[SC_MAX_JOINTS][3], nm[SC_MAX_JOINTS][3], tf[SC_MAX_JOINTS][3], tn[SC_MAX_JOINTS][3];
    double wp[3] = {0, 0, 0}, dwp[3] = {0, 0, 0}, ap[3] = {0, 0, 0};
    double twp[3] = {0, 0, 0}, tdwp[3] = {0, 0, 0}, tap[3] = {0, 0, 0};
    if (with_gravity)
        for (int k = 0; k < 3; k++) ap[k] = -chain->gravity[k];

    /* forward pass */
    for (int i = 0; i < n; i++) {
        const int ax = chain->shape.axis[i];
        const bool revolute = chain->shape.type[i] == SC_REVOLUTE;
        const double *p = data->p[i];
        double dp[3], t[3], dt[3], u[3], a[3], ta[3], w[3], tw[3], dw[3], tdw[3];
        origin_tangent(chain, data, i, dq, dp);

        /* t = ap + dwp x p + wp x (wp x p) and its tangent */
        v3_cross(dwp, p, t);
        v3_cross2(wp, p, u);
        for (int k = 0; k < 3; k++) t[k] += ap[k] + u[k];
        memcpy(dt, tap, sizeof dt);
        v3_cross(tdwp, p, u); v3_axpy(1.0, u, dt);
        v3_cross(dwp, dp, u); v3_axpy(1.0, u, dt);
        {
            double wxp[3], twxp[3], wxdp[3];
            v3_cross(wp, p, wxp);
            v3_cross(twp, wxp, u); v3_axpy(1.0, u, dt);
            v3_cross(twp, p, twxp);
            v3_cross(wp, twxp, u); v3_axpy(1.0, u, dt);
            v3_cross(wp, dp, wxdp);
            v3_cross(wp, wxdp, u); v3_axpy(1.0, u, dt);
        }
        rotate_in(chain, data, i, dq, t, dt, a, ta);
        rotate_in(chain, data, i, dq, wp, twp, w, tw);
        rotate_in(chain, data, i, dq, dwp, tdwp, dw, tdw);

        /* joint motion: w x e terms with the parent's velocity, before the joint rate */
        double wxe[3], twxe[3];
        cross_axis(w, ax, wxe);
        cross_axis(tw, ax, twxe);
        if (revolute) {
            v3_axpy(qd[i], wxe, dw);
            v3_axpy(dqd[i], wxe, tdw);
            v3_axpy(qd[i], twxe, tdw);
            dw[ax] += qdd[i];
            tdw[ax] += dqdd[i];
            w[ax] += qd[i];
            tw[ax] += dqd[i];
        } else {
            v3_axpy(2.0 * qd[i], wxe, a);
            v3_axpy(2.0 * dqd[i], wxe, ta);
            v3_axpy(2.0 * qd[i], twxe, ta);
            a[ax] += qdd[i];
            ta[ax] += dqdd[i];
        }

        /* F = m (a + dw x c + w x (w x c)), moments about the link origin */
        const double *c = chain->com[i];
        double ac[3], tac[3];
        memcpy(ac, a, sizeof ac);
        memcpy(tac, ta, sizeof tac);
        v3_cross(dw, c, u); v3_axpy(1.0, u, ac);
        v3_cross2(w, c, u); v3_axpy(1.0, u, ac);
        v3_cross(tdw, c, u); v3_axpy(1.0, u, tac);
        {
            double wxc[3], twxc[3];
            v3_cross(w, c, wxc);
            v3_cross(tw, wxc, u); v3_axpy(1.0, u, tac);
            v3_cross(tw, c, twxc);
            v3_cross(w, twxc, u); v3_axpy(1.0, u, tac);
        }
        v3_scale(chain->mass[i], ac, f[i]);
        v3_scale(chain->mass[i], tac, tf[i]);
        v3_cross(c, f[i], nm[i]);
        v3_cross(c, tf[i], tn[i]);
        if (!chain->shape.point_mass[i]) {
            const double *I = &chain->inertia[i][0][0];
            double Iw[3], Itw[3];
            m3_mul(I, w, Iw);
            m3_mul(I, tw, Itw);
            m3_mul(I, dw, u); v3_axpy(1.0, u, nm[i]);
            m3_mul(I, tdw, u); v3_axpy(1.0, u, tn[i]);
            v3_cross(w, Iw, u); v3_axpy(1.0, u, nm[i]);
            v3_cross(tw, Iw, u); v3_axpy(1.0, u, tn[i]);
            v3_cross(w, Itw, u); v3_axpy(1.0, u, tn[i]);
        }
        memcpy(wp, w, sizeof wp); memcpy(twp, tw, sizeof twp);
        memcpy(dwp, dw, sizeof dwp); memcpy(tdwp, tdw, sizeof tdwp);
        memcpy(ap, a, sizeof ap); memcpy(tap, ta, sizeof tap);
    }

    /* backward pass */
    for (int i = n - 1; i >= 0; i--) {
        if (i + 1 < n) {
            const int j = i + 1;
            double fc[3], tfc[3], nc[3], tnc[3], dp[3], u[3];
            rotate_out(chain, data, j, dq, f[j], tf[j], fc, tfc);
            rotate_out(chain, data, j, dq, nm[j], tn[j], nc, tnc);
            origin_tangent(chain, data, j, dq, dp);
            v3_axpy(1.0, fc, f[i]);
            v3_axpy(1.0, tfc, tf[i]);
            v3_axpy(1.0, nc, nm[i]);
            v3_axpy(1.0, tnc, tn[i]);
            v3_cross(data->p[j], fc, u); v3_axpy(1.0, u, nm[i]);
            v3_cross(dp, fc, u); v3_axpy(1.0, u, tn[i]);
            v3_cross(data->p[j], tfc, u); v3_axpy(1.0, u, tn[i]);
        }
        const int ax = chain->shape.axis[i];
        const bool revolute = chain->shape.type[i] == SC_REVOLUTE;
        tau[i] = (revolute ? nm[i][ax] : f[i][ax]) + chain->damping[i] * qd[i];
        dtau[i] = (revolute ? tn[i][ax] : tf[i][ax]) + chain->damping[i] * dqd[i];
    }
}

void sc_point_position_tangent(const SerialChain *chain, const SerialChainData *data, int link,
                               const double point[3], const double *dq, double out[3], double tout[3]) {
    double x[3] = {point[0], point[1], point[2]}, tx[3] = {0, 0, 0};
    for (int k = link; k >= 0; k--) {
        double y[3], ty[3], dp[3];
        rotate_out(chain, data, k, dq, x, tx, y, ty);
        origin_tangent(chain, data, k, dq, dp);
        v3_add(y, data->p[k], x);
        v3_add(ty, dp, tx);
    }
    memcpy(out, x, sizeof x);
    memcpy(tout, tx, sizeof tx);
}

void sc_forward_dynamics_tangent(const SerialChain *chain, const SerialChainData *data, const double *qd,
                                 const double *qdd, const double *dq, const double *dqd, const double *dtau,
                                 double *dqdd) {
    /* M dqdd + dID(q, qd, qdd; dq, dqd, 0) = dtau, with M factored by sc_forward_dynamics */
    const int n = chain->shape.n;
    const double zero[SC_MAX_JOINTS] = {0};
    double tau[SC_MAX_JOINTS], did[SC_MAX_JOINTS], rhs[SC_MAX_JOINTS];
    sc_inverse_dynamics_tangent(chain, data, qd, qdd, dq, dqd, zero, true, tau, did);
    for (int i = 0; i < n; i++) rhs[i] = dtau[i] - did[i];
    spd_solve(n, SC_MAX_JOINTS, &data->L[0][0], rhs, dqdd);
}

double sc_energy_tangent(const SerialChain *chain, const SerialChainData *data, const double *qd,
                         const double *dq, const double *dqd) {
    /* dE = qd' M dqd + 1/2 qd' (dM qd) + G' dq: dM qd is the tangent of M(q) a at a = qd,
     * and G = ID(q, 0, 0), the gradient of the potential energy */
    const int n = chain->shape.n;
    const double zero[SC_MAX_JOINTS] = {0};
    double Ma[SC_MAX_JOINTS], dMa[SC_MAX_JOINTS], G[SC_MAX_JOINTS], dG[SC_MAX_JOINTS];
    SerialChain no_damping = *chain;
    for (int i = 0; i < n; i++) no_damping.damping[i] = 0.0;
    sc_inverse_dynamics_tangent(&no_damping, data, zero, qd, dq, zero, zero, false, Ma, dMa);
    sc_inverse_dynamics_tangent(&no_damping, data, zero, zero, dq, zero, zero, true, G, dG);
    double dE = 0.0;
    for (int i = 0; i < n; i++) {
        double Mdqd = 0.0;
        for (int j = 0; j < n; j++) Mdqd += data->M[i][j] * dqd[j];
        dE += qd[i] * Mdqd + 0.5 * qd[i] * dMa[i] + G[i] * dq[i];
    }
    return dE;
}
