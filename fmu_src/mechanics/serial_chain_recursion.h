/* The recursive Newton-Euler algorithm itself (Luh-Walker-Paul form, link frames),
 * as inline code over a chain's shape S (which joints, which axes, which terms vanish)
 * and its numbers (the SerialChain). Names follow the textbook: R, p (joint transform),
 * w, dw (angular velocity and acceleration), a (origin acceleration), f, nm (force and
 * moment from the parent).
 *
 * serial_chain.c compiles it once for any chain, reading S at run time. A model whose
 * shape is fixed compiles it again with S a constant (SC_DEFINE_ALGORITHMS):
 * the loops then unroll, every test of S folds away and the unit axes become constant
 * indices, which is what a hand-written version would do, from the same source.
 *
 * Speed comes from the shape: a unit joint axis picks one component, a point mass has
 * no rotational terms, a centre of mass or a joint at the link origin drops its cross
 * products, and a revolute joint without a fixed rotation turns only two components.
 * The bias and all columns of M share one sweep over the links. */
#ifndef SERIAL_CHAIN_RECURSION_H
#define SERIAL_CHAIN_RECURSION_H

#include <math.h>
#include <string.h>

#include "serial_chain.h"
#include "spd_solve.h"
#include "vec3.h"

/* everything here belongs inlined into its caller: that is what lets a constant S fold */
#if defined(__GNUC__)
#define SC_INLINE static inline __attribute__((always_inline))
#else
#define SC_INLINE static inline
#endif

/* Net force F and moment N (about the link origin) that give link i the motion
 * (w, dw, a): F = m (a + dw x c + w x (w x c)), N = c x F + I dw + w x I w.
 * w = NULL and dw = NULL stand for zero (they are literals where it is inlined). */
SC_INLINE void ne_link_wrench(const ScShape *S, const SerialChain *chain, int i, const double *w,
                              const double *dw, const double a[3], double F[3], double N[3]) {
    const double m = chain->mass[i];
    if (S->com_at_origin[i]) {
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
    if (!S->point_mass[i]) {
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

/* Joint transforms at configuration q into data->R, data->p (and cos, sin of q). */
SC_INLINE void ne_kinematics(const ScShape *S, const SerialChain *restrict chain, SerialChainData *restrict data,
                             const double *q) {
    for (int i = 0; i < S->n; i++) {
        const double (*R0)[3] = chain->R0[i];
        const double *p0 = chain->p0[i];
        double (*R)[3] = data->R[i];
        double *p = data->p[i];
        const int ax = S->axis[i], u = S->ortho[i][0], v = S->ortho[i][1];
        if (S->type[i] == SC_PRISMATIC) {
            /* translation along the joint axis, expressed in the parent frame */
            memcpy(R, R0, sizeof data->R[i]);
            p[0] = p0[0] + R0[0][ax] * q[i]; p[1] = p0[1] + R0[1][ax] * q[i]; p[2] = p0[2] + R0[2][ax] * q[i];
            continue;
        }
        /* R = R0 Rot(axis, q) only mixes the two columns orthogonal to the axis */
        const double c = cos(q[i]), s = sin(q[i]);
        data->cq[i] = c;
        data->sq[i] = s;
        if (S->aligned[i]) {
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

/* out = R_i^T x: from the parent's frame into link i's. An aligned joint turns only
 * the components u, v orthogonal to its axis. out may be x. */
SC_INLINE void ne_rotate_in(const ScShape *S, const SerialChainData *data, int i, const double x[3],
                            double out[3]) {
    if (S->aligned[i]) {
        const int ax = S->axis[i], u = S->ortho[i][0], v = S->ortho[i][1];
        const double c = data->cq[i], s = data->sq[i];
        const double xu = c * x[u] + s * x[v], xv = c * x[v] - s * x[u];
        out[ax] = x[ax];
        out[u] = xu;
        out[v] = xv;
    } else {
        m3_tmul(&data->R[i][0][0], x, out);
    }
}

/* out = R_i x: from link i's frame into the parent's. out may be x. */
SC_INLINE void ne_rotate_out(const ScShape *S, const SerialChainData *data, int i, const double x[3],
                             double out[3]) {
    if (S->aligned[i]) {
        const int ax = S->axis[i], u = S->ortho[i][0], v = S->ortho[i][1];
        const double c = data->cq[i], s = data->sq[i];
        const double xu = c * x[u] - s * x[v], xv = s * x[u] + c * x[v];
        out[ax] = x[ax];
        out[u] = xu;
        out[v] = xv;
    } else {
        m3_mul(&data->R[i][0][0], x, out);
    }
}

/* (R_i x)[k]: one component of ne_rotate_out. */
SC_INLINE double ne_rotated_component(const ScShape *S, const SerialChainData *data, int i, const double x[3],
                                      int k) {
    if (S->aligned[i]) {
        const int u = S->ortho[i][0], v = S->ortho[i][1];
        if (k == u) return data->cq[i] * x[u] - data->sq[i] * x[v];
        if (k == v) return data->sq[i] * x[u] + data->cq[i] * x[v];
        return x[k];
    }
    return v3_dot(data->R[i][k], x);
}

/* The component of a force f or moment nm (link i's frame) that the joint of link i
 * takes up: the moment about a revolute axis, the force along a prismatic one. */
SC_INLINE double ne_joint_component(const ScShape *S, int i, const double f[3], const double nm[3]) {
    return S->type[i] == SC_REVOLUTE ? nm[S->axis[i]] : f[S->axis[i]];
}

/* The parent carries what link i needs: f_parent += R f, nm_parent += R nm + p x (R f). */
SC_INLINE void ne_pass_to_parent(const ScShape *S, const SerialChainData *data, int i, const double f[3],
                                 const double nm[3], double f_parent[3], double nm_parent[3]) {
    double fc[3], nc[3];
    ne_rotate_out(S, data, i, f, fc);
    ne_rotate_out(S, data, i, nm, nc);
    v3_add(f_parent, fc, f_parent);
    v3_add(nm_parent, nc, nm_parent);
    if (!S->at_origin[i]) {
        double pxf[3];
        v3_cross(data->p[i], fc, pxf);
        v3_add(nm_parent, pxf, nm_parent);
    }
}

/* ne_joint_component of the parent of link i for what link i hands on to it: only this
 * part of ne_pass_to_parent, for a load whose backward pass ends at the parent */
SC_INLINE double ne_parent_component(const ScShape *S, const SerialChainData *data, int i, const double f[3],
                                     const double nm[3]) {
    const int parent = i - 1, k = S->axis[parent];
    if (S->type[parent] == SC_PRISMATIC) return ne_rotated_component(S, data, i, f, k);
    double load = ne_rotated_component(S, data, i, nm, k);
    if (!S->at_origin[i]) {
        /* + (p x R f)[k] */
        const int u = S->ortho[parent][0], v = S->ortho[parent][1];
        const double *p = data->p[i];
        double fc[3];
        ne_rotate_out(S, data, i, f, fc);
        load += p[u] * fc[v] - p[v] * fc[u];
    }
    return load;
}

/* One Newton-Euler sweep over the chain at the kinematics in data: tau = ID(q, qd, qdd)
 * with gravity base_acc; with_mass_matrix, the same sweep also gives the columns of
 * M, column j being ID(q, 0, e_j) without gravity and damping: it starts at link j
 * (the links before are at rest, link j's load is chain->unit_f, unit_nm), has no
 * velocity terms and ends at joint j, where only the joint's component counts. */
SC_INLINE void ne_sweep(const ScShape *S, const SerialChain *restrict chain, SerialChainData *restrict data,
                        const double *qd, const double *qdd, const double base_acc[3], double *tau,
                        bool with_mass_matrix) {
    const int n = S->n;
    /* column j: dw, a of the current link; force and moment on each link after j */
    double dwM[SC_MAX_JOINTS][3], aM[SC_MAX_JOINTS][3];
    double fM[SC_MAX_JOINTS][SC_MAX_JOINTS][3], nM[SC_MAX_JOINTS][SC_MAX_JOINTS][3];
    double diagonal[SC_MAX_JOINTS];   /* the links after j's share of M[j][j] */

    /* forward pass: velocities and accelerations from the base outwards */
    for (int i = 0; i < n; i++) {
        const int ax = S->axis[i], u = S->ortho[i][0], v = S->ortho[i][1];
        const bool revolute = S->type[i] == SC_REVOLUTE;
        double *w = data->w[i], *dw = data->dw[i], *a = data->a[i];

        if (S->still[i]) {
            /* the parent does not turn (the base, or prismatic joints only): it only accelerates */
            ne_rotate_in(S, data, i, i == 0 ? base_acc : data->a[i - 1], a);
            w[0] = w[1] = w[2] = 0.0;
            dw[0] = dw[1] = dw[2] = 0.0;
            if (revolute) {
                w[ax] = qd[i];
                dw[ax] = qdd[i];
            } else {
                a[ax] += qdd[i];
            }
        } else {
            /* the parent's motion at this link's origin, in this link's frame */
            const double *wp = data->w[i - 1], *dwp = data->dw[i - 1], *ap = data->a[i - 1];
            double t[3] = {ap[0], ap[1], ap[2]};
            if (!S->at_origin[i]) {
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

            /* joint motion along the unit axis e; w x e has w[v] at u and -w[u] at v */
            if (revolute) {
                /* dw += w x (qd e) + qdd e, then w += qd e */
                dw[u] += qd[i] * w[v];
                dw[v] -= qd[i] * w[u];
                dw[ax] += qdd[i];
                w[ax] += qd[i];
            } else {
                /* a += 2 w x (qd e) + qdd e: Coriolis and joint acceleration */
                a[u] += 2.0 * qd[i] * w[v];
                a[v] -= 2.0 * qd[i] * w[u];
                a[ax] += qdd[i];
            }
        }
        ne_link_wrench(S, chain, i, w, dw, a, data->f[i], data->nm[i]);

        if (!with_mass_matrix) continue;
        /* columns j < i: carry dw and a over from link i-1 (dw = 0 while nothing turns) */
        for (int j = 0; j < i; j++) {
            if (S->still[i]) {
                ne_rotate_in(S, data, i, aM[j], aM[j]);
                ne_link_wrench(S, chain, i, NULL, NULL, aM[j], fM[i][j], nM[i][j]);
                continue;
            }
            if (!S->at_origin[i]) {
                /* a += dw x p */
                double t[3];
                v3_cross(dwM[j], data->p[i], t);
                v3_add(aM[j], t, aM[j]);
            }
            ne_rotate_in(S, data, i, aM[j], aM[j]);
            ne_rotate_in(S, data, i, dwM[j], dwM[j]);
            ne_link_wrench(S, chain, i, NULL, dwM[j], aM[j], fM[i][j], nM[i][j]);
        }
        /* column i starts with a unit acceleration of joint i (its load there is unit_f, unit_nm) */
        if (i + 1 == n) continue;
        dwM[i][0] = dwM[i][1] = dwM[i][2] = 0.0;
        aM[i][0] = aM[i][1] = aM[i][2] = 0.0;
        if (revolute) dwM[i][ax] = 1.0;
        else aM[i][ax] = 1.0;
    }

    /* backward pass: project on the joint axis, then hand the load on to the parent */
    double root_share = 0.0;   /* the links after the root: their load on the root's joint */
    for (int i = n - 1; i >= 0; i--) {
        tau[i] = ne_joint_component(S, i, data->f[i], data->nm[i]) + (i == 0 ? root_share : 0.0) +
                 chain->damping[i] * qd[i];
        if (with_mass_matrix) {
            for (int j = 0; j < i; j++) {
                data->M[i][j] = ne_joint_component(S, i, fM[i][j], nM[i][j]);
                data->M[j][i] = data->M[i][j];
            }
            data->M[i][i] = ne_joint_component(S, i, chain->unit_f[i], chain->unit_nm[i]) +
                            (i + 1 < n ? diagonal[i] : 0.0);
        }
        if (i == 0) break;
        /* nothing is left to carry the root's load: only its joint component counts */
        if (i == 1) root_share = ne_parent_component(S, data, 1, data->f[1], data->nm[1]);
        else ne_pass_to_parent(S, data, i, data->f[i], data->nm[i], data->f[i - 1], data->nm[i - 1]);
        if (with_mass_matrix) {
            for (int j = 0; j < i - 1; j++)
                ne_pass_to_parent(S, data, i, fM[i][j], nM[i][j], fM[i - 1][j], nM[i - 1][j]);
            /* column i-1 ends at its own joint */
            diagonal[i - 1] = ne_parent_component(S, data, i, fM[i][i - 1], nM[i][i - 1]);
        }
    }
}

/* qdd = M^-1 (tau - bias), with kinematics, bias, M and its factor left in data;
 * false when M is not numerically positive definite. */
SC_INLINE bool ne_forward_dynamics(const ScShape *S, const SerialChain *restrict chain,
                                   SerialChainData *restrict data, const double *q, const double *qd,
                                   const double *tau, double *qdd) {
    static const double zero[SC_MAX_JOINTS] = {0};
    double rhs[SC_MAX_JOINTS];
    ne_kinematics(S, chain, data, q);
    /* one sweep: the bias ID(q, qd, 0) and the columns ID(q, 0, e_j) of M */
    ne_sweep(S, chain, data, qd, zero, chain->base_acc, data->bias, true);
    if (!spd_factor(S->n, SC_MAX_JOINTS, &data->M[0][0], &data->L[0][0])) return false;
    for (int i = 0; i < S->n; i++) rhs[i] = tau[i] - data->bias[i];
    spd_solve(S->n, SC_MAX_JOINTS, &data->L[0][0], rhs, qdd);
    return true;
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

/* Defines the functions PREFIX_forward_dynamics, PREFIX_point_position, PREFIX_energy,
 * compiled for the constant shape SHAPE (a static const ScShape), and the set
 * `const ScAlgorithms PREFIX_algorithms` of them. Use it only for chains of that shape
 * (sc_same_shape); for them it gives the numbers of sc_any_shape, bit for bit. */
#define SC_DEFINE_ALGORITHMS(PREFIX, SHAPE)                                                                   \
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
    const ScAlgorithms PREFIX##_algorithms = {PREFIX##_forward_dynamics, PREFIX##_point_position,         \
                                              PREFIX##_energy}

#endif
