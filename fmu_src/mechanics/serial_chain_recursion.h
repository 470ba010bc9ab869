/* The recursive Newton-Euler algorithm (Luh-Walker-Paul form, link frames) and its
 * directional derivative, as inline code over a chain's shape S (which joints, which axes,
 * which terms vanish) and its numbers (the SerialChain). Names follow the textbook: R, p
 * (joint transform), w, dw (angular velocity and acceleration), a (origin acceleration),
 * f, nm (force and moment from the parent); a t in front is the tangent (tw = dw/ds along
 * the direction (dq, dqd, dqdd)).
 *
 * Each step of the recursion has its tangent twin right after it. Two facts make the twins:
 *   revolute joint:  dR = R [e]x dq,  so d(R^T x) = R^T dx + dq (R^T x) x e
 *                    and d(R x) = R (dx + dq e x x);
 *   prismatic joint: dp = R e dq (the joint slides its origin along the axis).
 *
 * serial_chain.c compiles it once for any chain, reading S at run time. A model whose
 * shape is fixed compiles it again with S a constant (SC_DEFINE_ALGORITHMS): the loops
 * then unroll, every test of S folds away and the unit axes become constant indices,
 * which is what a hand-written version would do, from the same source.
 *
 * Speed comes from the shape: a unit joint axis picks one component, a point mass has
 * no rotational terms, a centre of mass or a joint at the link origin drops its cross
 * products, and a revolute joint without a fixed rotation turns only two components.
 *
 * In order: the joint transforms, turning vectors between frames, the forward step (a
 * link's motion from its parent's), the link's force and moment, the backward step (its
 * load handed on to the parent) and projection, all of it put together in ne_recursion
 * (inverse dynamics, and its tangent); then the mass matrix, the recursion at rest with one
 * unit joint acceleration at a time (ne_mass_matrix, apart from the bias pass), and the
 * algorithms built on them. */
#ifndef SERIAL_CHAIN_RECURSION_H
#define SERIAL_CHAIN_RECURSION_H

#include <math.h>
#include <stddef.h>
#include <string.h>

#include "serial_chain.h"
#include "spd_solve.h"
#include "vec3.h"

/* everything here belongs inlined into its caller, and the loops over the links unrolled
 * where their count is a constant: that is what lets a constant S fold */
#if defined(__GNUC__)
#define SC_INLINE static inline __attribute__((always_inline))
#else
#define SC_INLINE static inline
#endif
#if defined(__GNUC__) && !defined(__clang__)
#define SC_UNROLL _Pragma("GCC unroll 8")   /* GCC's size limits would keep the loops of the rod's shape */
#else
#define SC_UNROLL                           /* clang unrolls them unasked, and warns where it cannot */
#endif

/* ---- the shape of joint i ---- */

/* the number of joints, which never exceeds SC_MAX_JOINTS (telling the compiler so keeps the
 * unrolled loops of a shape read at run time within the arrays) */
SC_INLINE int ne_joints(const ScShape *S) {
#if defined(__GNUC__)
    if (S->n > SC_MAX_JOINTS) __builtin_unreachable();
#endif
    return S->n;
}

SC_INLINE bool ne_revolute(const ScShape *S, int i) { return S->joint[i].type == SC_REVOLUTE; }

/* the axes orthogonal to joint i's: (axis, u, v) is a right-handed cyclic order */
static const int ne_next_axis[3] = {1, 2, 0};
SC_INLINE int ne_u(const ScShape *S, int i) { return ne_next_axis[S->joint[i].axis]; }
SC_INLINE int ne_v(const ScShape *S, int i) { return ne_next_axis[ne_next_axis[S->joint[i].axis]]; }

/* the link's origin is its parent's: a revolute joint without a fixed offset (p = 0) */
SC_INLINE bool ne_at_parent_origin(const ScShape *S, int i) {
    return ne_revolute(S, i) && !S->joint[i].offset;
}

/* ---- kinematics: the joint transforms ---- */

/* Joint transforms at configuration q into data->R, data->p (and cos, sin of q). */
SC_INLINE void ne_kinematics(const ScShape *S, const SerialChain *restrict chain, SerialChainData *restrict data,
                             const double *q) {
    const int n = ne_joints(S);
    SC_UNROLL
    for (int i = 0; i < n; i++) {
        const double (*R0)[3] = chain->R0[i];
        const double *p0 = chain->p0[i];
        double (*R)[3] = data->R[i];
        double *p = data->p[i];
        const int ax = S->joint[i].axis, u = ne_u(S, i), v = ne_v(S, i);
        if (!ne_revolute(S, i)) {
            /* translation along the joint axis, expressed in the parent frame */
            memcpy(R, R0, sizeof data->R[i]);
            p[0] = p0[0] + R0[0][ax] * q[i]; p[1] = p0[1] + R0[1][ax] * q[i]; p[2] = p0[2] + R0[2][ax] * q[i];
            continue;
        }
        /* R = R0 Rot(axis, q) only mixes the two columns orthogonal to the axis */
        const double c = cos(q[i]), s = sin(q[i]);
        data->cq[i] = c;
        data->sq[i] = s;
        if (!S->joint[i].rotated) {
            R[ax][ax] = 1.0; R[ax][u] = 0.0; R[ax][v] = 0.0;
            R[u][ax] = 0.0;  R[u][u] = c;    R[u][v] = -s;
            R[v][ax] = 0.0;  R[v][u] = s;    R[v][v] = c;
        } else {
            for (int r = 0; r < 3; r++) {
                R[r][ax] = R0[r][ax];
                R[r][u] = c * R0[r][u] + s * R0[r][v];
                R[r][v] = -s * R0[r][u] + c * R0[r][v];
            }
        }
        p[0] = p0[0]; p[1] = p0[1]; p[2] = p0[2];
    }
}

/* dp: how link i's origin p moves along dq (only a prismatic joint moves it) */
SC_INLINE void ne_origin_tangent(const ScShape *S, const SerialChainData *data, int i, const double *dq,
                                 double dp[3]) {
    const int ax = S->joint[i].axis;
    for (int r = 0; r < 3; r++) dp[r] = ne_revolute(S, i) ? 0.0 : data->R[i][r][ax] * dq[i];
}

/* ---- turning vectors between link i's frame and its parent's ---- */

/* out = R_i^T x: from the parent's frame into link i's. Without a fixed rotation, a revolute
 * joint turns only the components u, v orthogonal to its axis and a prismatic one none.
 * out may be x. */
SC_INLINE void ne_rotate_in(const ScShape *S, const SerialChainData *data, int i, const double x[3],
                            double out[3]) {
    if (S->joint[i].rotated) {
        m3_tmul(&data->R[i][0][0], x, out);
    } else if (ne_revolute(S, i)) {
        const int u = ne_u(S, i), v = ne_v(S, i);
        const double c = data->cq[i], s = data->sq[i];
        const double xu = c * x[u] + s * x[v], xv = c * x[v] - s * x[u];
        out[S->joint[i].axis] = x[S->joint[i].axis];
        out[u] = xu;
        out[v] = xv;
    } else {
        out[0] = x[0]; out[1] = x[1]; out[2] = x[2];
    }
}

/* tout, the tangent of out = R_i^T x (from ne_rotate_in) for x moving by tx (NULL: x does
 * not move): R^T tx + dq (out x e), where out x e has out[v] at u and -out[u] at v. */
SC_INLINE void ne_rotate_in_tangent(const ScShape *S, const SerialChainData *data, int i, const double *dq,
                                    const double out[3], const double *tx, double tout[3]) {
    if (tx) ne_rotate_in(S, data, i, tx, tout);
    else tout[0] = tout[1] = tout[2] = 0.0;
    if (ne_revolute(S, i)) {
        const int u = ne_u(S, i), v = ne_v(S, i);
        tout[u] += dq[i] * out[v];
        tout[v] -= dq[i] * out[u];
    }
}

/* out = R_i x: from link i's frame into the parent's. out may be x. */
SC_INLINE void ne_rotate_out(const ScShape *S, const SerialChainData *data, int i, const double x[3],
                             double out[3]) {
    if (S->joint[i].rotated) {
        m3_mul(&data->R[i][0][0], x, out);
    } else if (ne_revolute(S, i)) {
        const int u = ne_u(S, i), v = ne_v(S, i);
        const double c = data->cq[i], s = data->sq[i];
        const double xu = c * x[u] - s * x[v], xv = s * x[u] + c * x[v];
        out[S->joint[i].axis] = x[S->joint[i].axis];
        out[u] = xu;
        out[v] = xv;
    } else {
        out[0] = x[0]; out[1] = x[1]; out[2] = x[2];
    }
}

/* tout, the tangent of R_i x for x moving by tx: R (tx + dq e x x), where e x x has
 * -x[v] at u and x[u] at v. */
SC_INLINE void ne_rotate_out_tangent(const ScShape *S, const SerialChainData *data, int i, const double *dq,
                                     const double x[3], const double tx[3], double tout[3]) {
    double t[3] = {tx[0], tx[1], tx[2]};
    if (ne_revolute(S, i)) {
        const int u = ne_u(S, i), v = ne_v(S, i);
        t[u] -= dq[i] * x[v];
        t[v] += dq[i] * x[u];
    }
    ne_rotate_out(S, data, i, t, tout);
}

/* ---- forward pass: the motion of link i from its parent's ---- */

/* w, dw, a of link i (into L) from its parent's (link i-1 of L, or the base accelerating by
 * base_acc), for the joint rate qd and acceleration qdd. `still`: no joint before i turns,
 * so the parent neither turns nor has turned (the base, or prismatic joints only). */
SC_INLINE void ne_forward_step(const ScShape *S, const SerialChainData *restrict data, ScLinks *restrict L, int i,
                               bool still, const double base_acc[3], double qd, double qdd) {
    const int ax = S->joint[i].axis, u = ne_u(S, i), v = ne_v(S, i);
    double *w = L->w[i], *dw = L->dw[i], *a = L->a[i];
    if (still) {
        /* the parent only accelerates */
        ne_rotate_in(S, data, i, i == 0 ? base_acc : L->a[i - 1], a);
        w[0] = w[1] = w[2] = 0.0;
        dw[0] = dw[1] = dw[2] = 0.0;
        if (ne_revolute(S, i)) {
            w[ax] = qd;
            dw[ax] = qdd;
        } else {
            a[ax] += qdd;
        }
        return;
    }
    /* the parent's motion at this link's origin, in this link's frame */
    const double *wp = L->w[i - 1], *dwp = L->dw[i - 1], *ap = L->a[i - 1];
    double t[3] = {ap[0], ap[1], ap[2]};
    if (!ne_at_parent_origin(S, i)) {
        /* t = ap + dwp x p + wp x (wp x p) */
        const double *p = data->p[i];
        double u1[3], u2[3];
        v3_cross(dwp, p, u1);
        v3_cross2(wp, p, u2);
        t[0] += u1[0] + u2[0]; t[1] += u1[1] + u2[1]; t[2] += u1[2] + u2[2];
    }
    ne_rotate_in(S, data, i, t, a);
    ne_rotate_in(S, data, i, wp, w);
    ne_rotate_in(S, data, i, dwp, dw);

    /* the joint's own motion along its unit axis e; w x e has w[v] at u and -w[u] at v */
    if (ne_revolute(S, i)) {
        /* dw += w x (qd e) + qdd e, then w += qd e */
        dw[u] += qd * w[v];
        dw[v] -= qd * w[u];
        dw[ax] += qdd;
        w[ax] += qd;
    } else {
        /* a += 2 w x (qd e) + qdd e: Coriolis and joint acceleration */
        a[u] += 2.0 * qd * w[v];
        a[v] -= 2.0 * qd * w[u];
        a[ax] += qdd;
    }
}

/* Its tangent twin: tw, tdw, ta of link i (into T) from the parent's tangents in T, along
 * (dq, dqd, dqdd), with L holding the primal values of the parent and of link i. */
SC_INLINE void ne_forward_step_tangent(const ScShape *S, const SerialChainData *restrict data,
                                       const ScLinks *restrict L, ScLinks *restrict T, int i, bool still,
                                       const double *dq, double qd, double dqd, double dqdd) {
    const int ax = S->joint[i].axis, u = ne_u(S, i), v = ne_v(S, i);
    double *tw = T->w[i], *tdw = T->dw[i], *ta = T->a[i];
    const double *w = L->w[i], *a = L->a[i];   /* a = R^T (...) as turned, for a revolute joint */
    if (still) {
        /* the base's acceleration (gravity) does not move */
        ne_rotate_in_tangent(S, data, i, dq, a, i == 0 ? NULL : T->a[i - 1], ta);
        tw[0] = tw[1] = tw[2] = 0.0;
        tdw[0] = tdw[1] = tdw[2] = 0.0;
        if (ne_revolute(S, i)) {
            tw[ax] = dqd;
            tdw[ax] = dqdd;
        } else {
            ta[ax] += dqdd;
        }
        return;
    }
    const double *wp = L->w[i - 1], *dwp = L->dw[i - 1];
    const double *twp = T->w[i - 1], *tdwp = T->dw[i - 1], *tap = T->a[i - 1];
    double dt[3] = {tap[0], tap[1], tap[2]};
    if (!ne_at_parent_origin(S, i)) {
        /* d(ap + dwp x p + wp x (wp x p)), p moving by dp */
        const double *p = data->p[i];
        double dp[3], x[3], y[3];
        ne_origin_tangent(S, data, i, dq, dp);
        v3_cross(tdwp, p, x); v3_add(dt, x, dt);
        v3_cross(dwp, dp, x); v3_add(dt, x, dt);
        v3_cross(wp, p, y);
        v3_cross(twp, y, x); v3_add(dt, x, dt);
        v3_cross(twp, p, y);
        v3_cross(wp, y, x); v3_add(dt, x, dt);
        v3_cross(wp, dp, y);
        v3_cross(wp, y, x); v3_add(dt, x, dt);
    }
    /* the turned parent's motion; for a revolute joint, a = R^T t and w = R^T wp off the axis */
    double dw_in[3];
    ne_rotate_in(S, data, i, dwp, dw_in);
    ne_rotate_in_tangent(S, data, i, dq, a, dt, ta);
    ne_rotate_in_tangent(S, data, i, dq, w, twp, tw);
    ne_rotate_in_tangent(S, data, i, dq, dw_in, tdwp, tdw);

    /* the joint's own motion: d(w x (qd e)) = dqd (w x e) + qd (tw x e), before tw += dqd e */
    if (ne_revolute(S, i)) {
        tdw[u] += dqd * w[v];
        tdw[v] -= dqd * w[u];
        tdw[u] += qd * tw[v];
        tdw[v] -= qd * tw[u];
        tdw[ax] += dqdd;
        tw[ax] += dqd;
    } else {
        ta[u] += 2.0 * dqd * w[v];
        ta[v] -= 2.0 * dqd * w[u];
        ta[u] += 2.0 * qd * tw[v];
        ta[v] -= 2.0 * qd * tw[u];
        ta[ax] += dqdd;
    }
}

/* ---- the force and moment that give a link its motion ---- */

/* Net force F and moment N (about the link origin) that give link i the motion
 * (w, dw, a): F = m (a + dw x c + w x (w x c)), N = c x F + I dw + w x I w.
 * w = NULL and dw = NULL stand for zero (they are literals where it is inlined). */
SC_INLINE void ne_link_wrench(const ScShape *S, const SerialChain *chain, int i, const double *w,
                              const double *dw, const double a[3], double F[3], double N[3]) {
    const double m = chain->mass[i];
    if (!S->joint[i].com_offset) {
        v3_scale(m, a, F);
        N[0] = N[1] = N[2] = 0.0;
    } else {
        const double *c = chain->com[i];
        double ac[3] = {a[0], a[1], a[2]}, t[3];
        if (dw) {
            v3_cross(dw, c, t);
            v3_add(ac, t, ac);
        }
        if (w) {
            v3_cross2(w, c, t);
            v3_add(ac, t, ac);
        }
        v3_scale(m, ac, F);
        v3_cross(c, F, N);
    }
    if (S->joint[i].inertia) {
        const double *I = &chain->inertia[i][0][0];
        double Idw[3], Iw[3], wIw[3];
        if (dw) {
            m3_mul(I, dw, Idw);
            v3_add(N, Idw, N);
        }
        if (w) {
            m3_mul(I, w, Iw);
            v3_cross(w, Iw, wIw);
            v3_add(N, wIw, N);
        }
    }
}

/* Its tangent twin: tF, tN for the motion's tangent (tw, tdw, ta), at the motion (w, dw):
 * dF = m (ta + tdw x c + tw x (w x c) + w x (tw x c)), dN = c x dF + I tdw + tw x I w + w x I tw. */
SC_INLINE void ne_link_wrench_tangent(const ScShape *S, const SerialChain *chain, int i, const double w[3],
                                      const double tw[3], const double tdw[3], const double ta[3], double tF[3],
                                      double tN[3]) {
    const double m = chain->mass[i];
    if (!S->joint[i].com_offset) {
        v3_scale(m, ta, tF);
        tN[0] = tN[1] = tN[2] = 0.0;
    } else {
        const double *c = chain->com[i];
        double tac[3] = {ta[0], ta[1], ta[2]}, x[3], y[3];
        v3_cross(tdw, c, x); v3_add(tac, x, tac);
        v3_cross(w, c, y);
        v3_cross(tw, y, x); v3_add(tac, x, tac);
        v3_cross(tw, c, y);
        v3_cross(w, y, x); v3_add(tac, x, tac);
        v3_scale(m, tac, tF);
        v3_cross(c, tF, tN);
    }
    if (S->joint[i].inertia) {
        const double *I = &chain->inertia[i][0][0];
        double Iw[3], Itw[3], x[3];
        m3_mul(I, w, Iw);
        m3_mul(I, tw, Itw);
        m3_mul(I, tdw, x); v3_add(tN, x, tN);
        v3_cross(tw, Iw, x); v3_add(tN, x, tN);
        v3_cross(w, Itw, x); v3_add(tN, x, tN);
    }
}

/* ---- backward pass: loads handed on to the parent, projected on the joints ---- */

/* The parent carries what link i needs: f_parent += R f, nm_parent += R nm + p x (R f). */
SC_INLINE void ne_pass_to_parent(const ScShape *S, const SerialChainData *data, int i, const double f[3],
                                 const double nm[3], double f_parent[3], double nm_parent[3]) {
    double fc[3], nc[3];
    ne_rotate_out(S, data, i, f, fc);
    ne_rotate_out(S, data, i, nm, nc);
    v3_add(f_parent, fc, f_parent);
    v3_add(nm_parent, nc, nm_parent);
    if (!ne_at_parent_origin(S, i)) {
        double pxf[3];
        v3_cross(data->p[i], fc, pxf);
        v3_add(nm_parent, pxf, nm_parent);
    }
}

/* Its tangent twin, at the load (f, nm) of link i moving by (tf, tn):
 * tf_parent += d(R f), tn_parent += d(R nm) + dp x (R f) + p x d(R f). */
SC_INLINE void ne_pass_to_parent_tangent(const ScShape *S, const SerialChainData *data, int i, const double *dq,
                                         const double f[3], const double nm[3], const double tf[3],
                                         const double tn[3], double tf_parent[3], double tn_parent[3]) {
    double tfc[3], tnc[3];
    ne_rotate_out_tangent(S, data, i, dq, f, tf, tfc);
    ne_rotate_out_tangent(S, data, i, dq, nm, tn, tnc);
    v3_add(tf_parent, tfc, tf_parent);
    v3_add(tn_parent, tnc, tn_parent);
    if (!ne_at_parent_origin(S, i)) {
        double fc[3], dp[3], x[3];
        ne_rotate_out(S, data, i, f, fc);
        ne_origin_tangent(S, data, i, dq, dp);
        v3_cross(dp, fc, x); v3_add(tn_parent, x, tn_parent);
        v3_cross(data->p[i], tfc, x); v3_add(tn_parent, x, tn_parent);
    }
}

/* The component of a force f or moment nm (link i's frame) that the joint of link i
 * takes up: the moment about a revolute axis, the force along a prismatic one. Linear,
 * so it is its own tangent twin. */
SC_INLINE double ne_joint_component(const ScShape *S, int i, const double f[3], const double nm[3]) {
    return ne_revolute(S, i) ? nm[S->joint[i].axis] : f[S->joint[i].axis];
}

/* ---- the recursion ---- */

/* tau = ID(q, qd, qdd) at the kinematics in data: the base accelerates by base_acc (-gravity,
 * or zero), the joints' damping counts if `damping`; the per-link quantities go to L.
 * With T (NULL: none; a literal where it is inlined, so the twins fold away) also the
 * directional derivative dtau along (dq, dqd, dqdd), its per-link tangents into T. */
SC_INLINE void ne_recursion(const ScShape *S, const SerialChain *restrict chain, const SerialChainData *restrict data,
                            const double *qd, const double *qdd, const double base_acc[3], bool damping,
                            ScLinks *restrict L, double *tau, const double *dq, const double *dqd,
                            const double *dqdd, ScLinks *restrict T, double *dtau) {
    const int n = ne_joints(S);
    /* forward pass: velocities and accelerations from the base outwards, and the force and
     * moment that give each link its motion */
    bool still = true;
    SC_UNROLL
    for (int i = 0; i < n; i++) {
        ne_forward_step(S, data, L, i, still, base_acc, qd[i], qdd[i]);
        ne_link_wrench(S, chain, i, L->w[i], L->dw[i], L->a[i], L->f[i], L->nm[i]);
        if (T) {
            ne_forward_step_tangent(S, data, L, T, i, still, dq, qd[i], dqd[i], dqdd[i]);
            ne_link_wrench_tangent(S, chain, i, L->w[i], T->w[i], T->dw[i], T->a[i], T->f[i], T->nm[i]);
        }
        still = still && !ne_revolute(S, i);
    }
    /* backward pass: each link's load, its children's included, projected on its joint and
     * handed on to its parent */
    SC_UNROLL
    for (int i = n - 1; i >= 0; i--) {
        tau[i] = ne_joint_component(S, i, L->f[i], L->nm[i]);
        if (damping) tau[i] += chain->damping[i] * qd[i];
        if (T) {
            dtau[i] = ne_joint_component(S, i, T->f[i], T->nm[i]);
            if (damping) dtau[i] += chain->damping[i] * dqd[i];
        }
        if (i == 0) break;
        ne_pass_to_parent(S, data, i, L->f[i], L->nm[i], L->f[i - 1], L->nm[i - 1]);
        if (T) ne_pass_to_parent_tangent(S, data, i, dq, L->f[i], L->nm[i], T->f[i], T->nm[i], T->f[i - 1],
                                         T->nm[i - 1]);
    }
}

/* ---- the mass matrix: the recursion at rest, one unit acceleration at a time ---- */

/* The force F and moment N that give link i, at rest, a unit acceleration of its own
 * joint (ne_link_wrench with dw = e for a revolute joint, a = e for a prismatic one):
 * a revolute joint's e x c has -c[v] at u and c[u] at v, and I e is column `axis` of I. */
SC_INLINE void ne_unit_wrench(const ScShape *S, const SerialChain *chain, int i, double F[3], double N[3]) {
    const int ax = S->joint[i].axis, u = ne_u(S, i), v = ne_v(S, i);
    const double m = chain->mass[i], *c = chain->com[i];
    F[0] = F[1] = F[2] = 0.0;
    N[0] = N[1] = N[2] = 0.0;
    if (!ne_revolute(S, i)) F[ax] = m;
    else if (S->joint[i].com_offset) {
        F[u] = m * -c[v];
        F[v] = m * c[u];
    }
    if (S->joint[i].com_offset) v3_cross(c, F, N);
    if (S->joint[i].inertia && ne_revolute(S, i))
        for (int k = 0; k < 3; k++) N[k] += chain->inertia[i][k][ax];
}

/* M(q) into data->M, column j being ID(q, 0, e_j) without gravity and damping: the recursion
 * at rest with joint j alone accelerating. The links before j then stay at rest and load
 * nothing; with no velocity, the links after j only carry j's accelerations outward (no
 * Coriolis, no centripetal terms, no turning at all when joint j is prismatic). Of the
 * backward pass only the joints i >= j count: the lower triangle, mirrored. */
SC_INLINE void ne_mass_matrix(const ScShape *S, const SerialChain *restrict chain, SerialChainData *restrict data) {
    const int n = ne_joints(S);
    SC_UNROLL
    for (int j = 0; j < n; j++) {
        double dw[SC_MAX_JOINTS][3], a[SC_MAX_JOINTS][3], f[SC_MAX_JOINTS][3], nm[SC_MAX_JOINTS][3];
        const bool turning = ne_revolute(S, j);
        /* forward pass from link j: its unit acceleration, then carried rigidly outward */
        ne_unit_wrench(S, chain, j, f[j], nm[j]);
        dw[j][0] = dw[j][1] = dw[j][2] = 0.0;
        a[j][0] = a[j][1] = a[j][2] = 0.0;
        if (turning) dw[j][S->joint[j].axis] = 1.0;
        else a[j][S->joint[j].axis] = 1.0;
        SC_UNROLL
        for (int i = j + 1; i < n; i++) {
            memcpy(a[i], a[i - 1], sizeof a[i]);
            if (turning && !ne_at_parent_origin(S, i)) {
                /* a += dw x p */
                double t[3];
                v3_cross(dw[i - 1], data->p[i], t);
                v3_add(a[i], t, a[i]);
            }
            ne_rotate_in(S, data, i, a[i], a[i]);
            if (turning) ne_rotate_in(S, data, i, dw[i - 1], dw[i]);
            ne_link_wrench(S, chain, i, NULL, turning ? dw[i] : NULL, a[i], f[i], nm[i]);
        }
        /* backward pass down to joint j */
        SC_UNROLL
        for (int i = n - 1; i >= j; i--) {
            data->M[i][j] = ne_joint_component(S, i, f[i], nm[i]);
            data->M[j][i] = data->M[i][j];
            if (i > j) ne_pass_to_parent(S, data, i, f[i], nm[i], f[i - 1], nm[i - 1]);
        }
    }
}

/* ---- the algorithms ---- */

/* tau = ID(q, qd, qdd), with gravity and damping, at the kinematics in data. */
SC_INLINE void ne_inverse_dynamics(const ScShape *S, const SerialChain *restrict chain,
                                   const SerialChainData *restrict data, const double *qd, const double *qdd,
                                   ScLinks *restrict L, double *tau) {
    ne_recursion(S, chain, data, qd, qdd, chain->base_acc, true, L, tau, NULL, NULL, NULL, NULL, NULL);
}

/* qdd = M^-1 (tau - bias), with kinematics, bias, M and its factor left in data;
 * false when M is not numerically positive definite. */
SC_INLINE bool ne_forward_dynamics(const ScShape *S, const SerialChain *restrict chain,
                                   SerialChainData *restrict data, const double *q, const double *qd,
                                   const double *tau, double *qdd) {
    static const double zero[SC_MAX_JOINTS] = {0};
    double rhs[SC_MAX_JOINTS];
    ne_kinematics(S, chain, data, q);
    /* the bias C(q, qd) + damping qd = ID(q, qd, 0), and M */
    ne_inverse_dynamics(S, chain, data, qd, zero, &data->links, data->bias);
    ne_mass_matrix(S, chain, data);
    if (!spd_factor(S->n, SC_MAX_JOINTS, &data->M[0][0], &data->L[0][0])) return false;
    for (int i = 0; i < S->n; i++) rhs[i] = tau[i] - data->bias[i];
    spd_solve(S->n, SC_MAX_JOINTS, &data->L[0][0], rhs, qdd);
    return true;
}

/* tau = ID(q, qd, qdd) and dtau, its directional derivative along (dq, dqd, dqdd), damping
 * included, gravity if with_gravity, at the kinematics in data. */
SC_INLINE void ne_inverse_dynamics_tangent(const ScShape *S, const SerialChain *restrict chain,
                                           const SerialChainData *restrict data, const double *qd,
                                           const double *qdd, const double *dq, const double *dqd,
                                           const double *dqdd, bool with_gravity, double *tau, double *dtau) {
    static const double no_gravity[3] = {0.0, 0.0, 0.0};
    ScLinks L, T;
    ne_recursion(S, chain, data, qd, qdd, with_gravity ? chain->base_acc : no_gravity, true, &L, tau, dq, dqd, dqdd,
                 &T, dtau);
}

/* dqdd, the directional derivative of forward dynamics along (dq, dqd, dtau), at the q, qd
 * and result qdd of the last forward dynamics (whose factor of M it uses):
 * M dqdd + dID(q, qd, qdd; dq, dqd, 0) = dtau. */
SC_INLINE void ne_forward_dynamics_tangent(const ScShape *S, const SerialChain *restrict chain,
                                           const SerialChainData *restrict data, const double *qd,
                                           const double *qdd, const double *dq, const double *dqd,
                                           const double *dtau, double *dqdd) {
    static const double zero[SC_MAX_JOINTS] = {0};
    double tau[SC_MAX_JOINTS], did[SC_MAX_JOINTS], rhs[SC_MAX_JOINTS];
    ScLinks L, T;
    ne_recursion(S, chain, data, qd, qdd, chain->base_acc, true, &L, tau, dq, dqd, zero, &T, did);
    for (int i = 0; i < S->n; i++) rhs[i] = dtau[i] - did[i];
    spd_solve(S->n, SC_MAX_JOINTS, &data->L[0][0], rhs, dqdd);
}

/* Position of a point given in link `link`'s frame, in the base frame. */
SC_INLINE void ne_point_position(const ScShape *S, const SerialChainData *data, int link, const double point[3],
                                 double out[3]) {
    double x[3] = {point[0], point[1], point[2]};
    for (int k = link; k >= 0; k--) {
        ne_rotate_out(S, data, k, x, x);
        v3_add(x, data->p[k], x);
    }
    out[0] = x[0]; out[1] = x[1]; out[2] = x[2];
}

/* Its tangent twin: the point's position and its directional derivative along dq. */
SC_INLINE void ne_point_position_tangent(const ScShape *S, const SerialChainData *data, int link,
                                         const double point[3], const double *dq, double out[3], double tout[3]) {
    double x[3] = {point[0], point[1], point[2]}, tx[3] = {0.0, 0.0, 0.0};
    for (int k = link; k >= 0; k--) {
        double dp[3];
        ne_rotate_out_tangent(S, data, k, dq, x, tx, tx);
        ne_rotate_out(S, data, k, x, x);
        v3_add(x, data->p[k], x);
        if (!ne_revolute(S, k)) {
            ne_origin_tangent(S, data, k, dq, dp);
            v3_add(tx, dp, tx);
        }
    }
    out[0] = x[0]; out[1] = x[1]; out[2] = x[2];
    tout[0] = tx[0]; tout[1] = tx[1]; tout[2] = tx[2];
}

/* Kinetic plus potential energy (zero at the base origin), from data->M and the kinematics. */
SC_INLINE double ne_energy(const ScShape *S, const SerialChain *chain, const SerialChainData *data,
                           const double *qd) {
    double kinetic = 0.0, potential = 0.0;
    for (int i = 0; i < S->n; i++)
        for (int j = 0; j < S->n; j++) kinetic += 0.5 * qd[i] * data->M[i][j] * qd[j];
    for (int i = 0; i < S->n; i++) {
        double c[3];
        ne_point_position(S, data, i, chain->com[i], c);
        potential -= chain->mass[i] * v3_dot(chain->gravity, c);
    }
    return kinetic + potential;
}

/* Its directional derivative along (dq, dqd), from data->M at q:
 * dE = qd' M dqd + 1/2 qd' (dM qd) + G' dq, where dM qd is the tangent of M(q) a at a = qd
 * (inverse dynamics without gravity, velocity or damping) and G = ID(q, 0, 0) without damping,
 * the gradient of the potential energy. */
SC_INLINE double ne_energy_tangent(const ScShape *S, const SerialChain *restrict chain,
                                   const SerialChainData *restrict data, const double *qd, const double *dq,
                                   const double *dqd) {
    static const double zero[SC_MAX_JOINTS] = {0}, no_gravity[3] = {0.0, 0.0, 0.0};
    double Ma[SC_MAX_JOINTS], dMa[SC_MAX_JOINTS], G[SC_MAX_JOINTS];
    ScLinks L, T;
    ne_recursion(S, chain, data, zero, qd, no_gravity, false, &L, Ma, dq, zero, zero, &T, dMa);
    ne_recursion(S, chain, data, zero, zero, chain->base_acc, false, &L, G, NULL, NULL, NULL, NULL, NULL);
    double dE = 0.0;
    for (int i = 0; i < S->n; i++) {
        double Mdqd = 0.0;
        for (int j = 0; j < S->n; j++) Mdqd += data->M[i][j] * dqd[j];
        dE += qd[i] * Mdqd + 0.5 * qd[i] * dMa[i] + G[i] * dq[i];
    }
    return dE;
}

/* Defines the functions PREFIX_inverse_dynamics, PREFIX_forward_dynamics, PREFIX_point_position,
 * PREFIX_energy and their tangents, compiled for the constant shape SHAPE (a static const
 * ScShape), and the set `const ScAlgorithms PREFIX_algorithms` of them. Use it only for
 * chains of that shape (sc_same_shape); for them it gives the numbers of sc_any_shape, bit
 * for bit. */
#define SC_DEFINE_ALGORITHMS(PREFIX, SHAPE)                                                                   \
    static void PREFIX##_inverse_dynamics(const SerialChain *chain, SerialChainData *data, const double *q,   \
                                          const double *qd, const double *qdd, double *tau) {             \
        ne_kinematics(&(SHAPE), chain, data, q);                                                          \
        ne_inverse_dynamics(&(SHAPE), chain, data, qd, qdd, &data->links, tau);                           \
    }                                                                                                     \
    static bool PREFIX##_forward_dynamics(const SerialChain *chain, SerialChainData *data, const double *q,  \
                                          const double *qd, const double *tau, double *qdd) {             \
        return ne_forward_dynamics(&(SHAPE), chain, data, q, qd, tau, qdd);                               \
    }                                                                                                     \
    static void PREFIX##_point_position(const SerialChain *chain, const SerialChainData *data, int link,   \
                                        const double point[3], double out[3]) {                           \
        (void)chain;                                                                                      \
        ne_point_position(&(SHAPE), data, link, point, out);                                              \
    }                                                                                                     \
    static double PREFIX##_energy(const SerialChain *chain, const SerialChainData *data, const double *qd) { \
        return ne_energy(&(SHAPE), chain, data, qd);                                                      \
    }                                                                                                     \
    static void PREFIX##_inverse_dynamics_tangent(const SerialChain *chain, const SerialChainData *data,   \
                                                  const double *qd, const double *qdd, const double *dq,  \
                                                  const double *dqd, const double *dqdd, bool with_gravity, \
                                                  double *tau, double *dtau) {                            \
        ne_inverse_dynamics_tangent(&(SHAPE), chain, data, qd, qdd, dq, dqd, dqdd, with_gravity, tau, dtau); \
    }                                                                                                     \
    static void PREFIX##_forward_dynamics_tangent(const SerialChain *chain, const SerialChainData *data,   \
                                                  const double *qd, const double *qdd, const double *dq,  \
                                                  const double *dqd, const double *dtau, double *dqdd) {  \
        ne_forward_dynamics_tangent(&(SHAPE), chain, data, qd, qdd, dq, dqd, dtau, dqdd);                 \
    }                                                                                                     \
    static void PREFIX##_point_position_tangent(const SerialChain *chain, const SerialChainData *data,     \
                                                int link, const double point[3], const double *dq,        \
                                                double out[3], double tout[3]) {                          \
        (void)chain;                                                                                      \
        ne_point_position_tangent(&(SHAPE), data, link, point, dq, out, tout);                            \
    }                                                                                                     \
    static double PREFIX##_energy_tangent(const SerialChain *chain, const SerialChainData *data,           \
                                          const double *qd, const double *dq, const double *dqd) {        \
        return ne_energy_tangent(&(SHAPE), chain, data, qd, dq, dqd);                                     \
    }                                                                                                     \
    const ScAlgorithms PREFIX##_algorithms = {                                                            \
        PREFIX##_inverse_dynamics,         PREFIX##_forward_dynamics,         PREFIX##_point_position,    \
        PREFIX##_energy,                   PREFIX##_inverse_dynamics_tangent, PREFIX##_forward_dynamics_tangent, \
        PREFIX##_point_position_tangent,   PREFIX##_energy_tangent}

#endif
