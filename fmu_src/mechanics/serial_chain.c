/* Recursive Newton-Euler (Luh-Walker-Paul form, link frames) for a serial chain.
 * Names follow the textbook: R, p (joint transform), w, dw (angular velocity and
 * acceleration), a (origin acceleration), f, nm (force and moment from the parent). */
#include "serial_chain.h"

#include <math.h>
#include <string.h>

#include "spd_solve.h"
#include "vec3.h"

void sc_init(SerialChain *chain, const double gravity[3]) {
    memset(chain, 0, sizeof *chain);
    if (gravity) memcpy(chain->gravity, gravity, sizeof chain->gravity);
}

int sc_add_joint(SerialChain *chain, ScJointType type, int axis, const double *R0,
                 const double p0[3], double mass, const double com[3],
                 const double *inertia, double damping) {
    int i = chain->n;
    if (i >= SC_MAX_JOINTS || axis < 0 || axis > 2) return -1;
    chain->type[i] = type;
    chain->axis[i] = axis;
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++) chain->R0[i][r][c] = R0 ? R0[3 * r + c] : (r == c);
    for (int k = 0; k < 3; k++) {
        chain->p0[i][k] = p0 ? p0[k] : 0.0;
        chain->com[i][k] = com ? com[k] : 0.0;
    }
    chain->point_mass[i] = true;
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++) {
            chain->inertia[i][r][c] = inertia ? inertia[3 * r + c] : 0.0;
            if (chain->inertia[i][r][c] != 0.0) chain->point_mass[i] = false;
        }
    chain->mass[i] = mass;
    chain->damping[i] = damping;
    chain->n = i + 1;
    return i;
}

void sc_kinematics(const SerialChain *chain, SerialChainData *data, const double *q) {
    for (int i = 0; i < chain->n; i++) {
        const int ax = chain->axis[i];
        memcpy(data->R[i], chain->R0[i], sizeof data->R[i]);
        memcpy(data->p[i], chain->p0[i], sizeof data->p[i]);
        if (chain->type[i] == SC_REVOLUTE) {
            /* R = R0 Rot(axis, q) only mixes the two columns orthogonal to the axis */
            const int u = (ax + 1) % 3, v = (ax + 2) % 3;
            const double c = cos(q[i]), s = sin(q[i]);
            for (int r = 0; r < 3; r++) {
                const double ru = chain->R0[i][r][u], rv = chain->R0[i][r][v];
                data->R[i][r][u] = c * ru + s * rv;
                data->R[i][r][v] = -s * ru + c * rv;
            }
        } else {
            /* translation along the joint axis, expressed in the parent frame */
            for (int r = 0; r < 3; r++) data->p[i][r] += chain->R0[i][r][ax] * q[i];
        }
    }
}

/* One Newton-Euler pass. Links before `first` are at rest and unaccelerated, which
 * holds for the mass-matrix columns (no velocity, no gravity, qdd = e_first); the
 * backward pass stops at joint `last` and writes tau[last .. n-1]. qd and qdd may be
 * NULL for zero. */
static void ne_pass(const SerialChain *chain, SerialChainData *data, int first, int last,
                    const double *qd, const double *qdd, const double base_acc[3], double *tau) {
    const int n = chain->n;
    double wp[3] = {0, 0, 0}, dwp[3] = {0, 0, 0}, ap[3] = {0, 0, 0};
    if (first == 0) memcpy(ap, base_acc, sizeof ap);

    /* forward pass: velocities and accelerations from the base outwards */
    for (int i = first; i < n; i++) {
        const int ax = chain->axis[i];
        const double *R = &data->R[i][0][0];
        const double *p = data->p[i];
        const double qdi = qd ? qd[i] : 0.0, qddi = qdd ? qdd[i] : 0.0;
        double *w = data->w[i], *dw = data->dw[i], *a = data->a[i];
        double t[3], u[3];

        /* origin acceleration carried over from the parent */
        v3_cross(dwp, p, t);
        v3_cross2(wp, p, u);
        t[0] += ap[0] + u[0]; t[1] += ap[1] + u[1]; t[2] += ap[2] + u[2];
        m3_tmul(R, t, a);
        m3_tmul(R, wp, w);
        m3_tmul(R, dwp, dw);

        if (chain->type[i] == SC_REVOLUTE) {
            /* dw += w x (qd e) + qdd e, then w += qd e  (e: the unit joint axis) */
            double wxe[3] = {0, 0, 0};
            wxe[(ax + 1) % 3] = w[(ax + 2) % 3];
            wxe[(ax + 2) % 3] = -w[(ax + 1) % 3];
            for (int k = 0; k < 3; k++) dw[k] += qdi * wxe[k];
            dw[ax] += qddi;
            w[ax] += qdi;
        } else {
            /* a += 2 w x (qd e) + qdd e: Coriolis and joint acceleration */
            double wxe[3] = {0, 0, 0};
            wxe[(ax + 1) % 3] = w[(ax + 2) % 3];
            wxe[(ax + 2) % 3] = -w[(ax + 1) % 3];
            for (int k = 0; k < 3; k++) a[k] += 2.0 * qdi * wxe[k];
            a[ax] += qddi;
        }

        /* net force and moment on the link: F = m ac, N = I dw + w x I w */
        const double *c = chain->com[i];
        double ac[3];
        v3_cross(dw, c, t);
        v3_cross2(w, c, u);
        v3_add(a, t, ac);
        v3_add(ac, u, ac);
        v3_scale(chain->mass[i], ac, data->f[i]);
        v3_cross(c, data->f[i], data->nm[i]);
        if (!chain->point_mass[i]) {
            double Iw[3], Idw[3], wIw[3];
            m3_mul(&chain->inertia[i][0][0], w, Iw);
            m3_mul(&chain->inertia[i][0][0], dw, Idw);
            v3_cross(w, Iw, wIw);
            for (int k = 0; k < 3; k++) data->nm[i][k] += Idw[k] + wIw[k];
        }
        memcpy(wp, w, sizeof wp);
        memcpy(dwp, dw, sizeof dwp);
        memcpy(ap, a, sizeof ap);
    }

    /* backward pass: accumulate forces and moments from each child into its parent */
    for (int i = n - 1; i >= last; i--) {
        if (i + 1 < n) {
            double fc[3], nc[3], pxf[3];
            m3_mul(&data->R[i + 1][0][0], data->f[i + 1], fc);
            m3_mul(&data->R[i + 1][0][0], data->nm[i + 1], nc);
            v3_cross(data->p[i + 1], fc, pxf);
            for (int k = 0; k < 3; k++) {
                data->nm[i][k] += nc[k] + pxf[k];
                data->f[i][k] += fc[k];
            }
        }
        const int ax = chain->axis[i];
        const double joint_force = chain->type[i] == SC_REVOLUTE ? data->nm[i][ax] : data->f[i][ax];
        tau[i] = joint_force + chain->damping[i] * (qd ? qd[i] : 0.0);
    }
}

void sc_inverse_dynamics(const SerialChain *chain, SerialChainData *data, const double *q,
                         const double *qd, const double *qdd, double *tau) {
    const double base_acc[3] = {-chain->gravity[0], -chain->gravity[1], -chain->gravity[2]};
    sc_kinematics(chain, data, q);
    ne_pass(chain, data, 0, 0, qd, qdd, base_acc, tau);
}

void sc_bias(const SerialChain *chain, SerialChainData *data, const double *qd) {
    const double base_acc[3] = {-chain->gravity[0], -chain->gravity[1], -chain->gravity[2]};
    ne_pass(chain, data, 0, 0, qd, NULL, base_acc, data->bias);
}

void sc_mass_matrix(const SerialChain *chain, SerialChainData *data) {
    const int n = chain->n;
    const double no_gravity[3] = {0, 0, 0};
    double unit[SC_MAX_JOINTS] = {0};
    double column[SC_MAX_JOINTS];
    for (int j = 0; j < n; j++) {
        /* column j from qdd = e_j; only rows i >= j are computed, M is symmetric */
        unit[j] = 1.0;
        ne_pass(chain, data, j, j, NULL, unit, no_gravity, column);
        unit[j] = 0.0;
        for (int i = j; i < n; i++) {
            data->M[i][j] = column[i];
            data->M[j][i] = column[i];
        }
    }
}

bool sc_forward_dynamics(const SerialChain *chain, SerialChainData *data, const double *q,
                         const double *qd, const double *tau, double *qdd) {
    const int n = chain->n;
    double rhs[SC_MAX_JOINTS];
    sc_kinematics(chain, data, q);
    sc_bias(chain, data, qd);
    sc_mass_matrix(chain, data);
    if (!spd_factor(n, SC_MAX_JOINTS, &data->M[0][0], &data->L[0][0])) return false;
    for (int i = 0; i < n; i++) rhs[i] = tau[i] - data->bias[i];
    spd_solve(n, SC_MAX_JOINTS, &data->L[0][0], rhs, qdd);
    return true;
}

void sc_point_position(const SerialChain *chain, const SerialChainData *data, int link,
                       const double point[3], double out[3]) {
    (void)chain;
    double x[3] = {point[0], point[1], point[2]};
    for (int k = link; k >= 0; k--) {
        double y[3];
        m3_mul(&data->R[k][0][0], x, y);
        v3_add(y, data->p[k], x);
    }
    memcpy(out, x, sizeof x);
}

double sc_energy(const SerialChain *chain, const SerialChainData *data, const double *qd) {
    const int n = chain->n;
    double kinetic = 0.0, potential = 0.0;
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) kinetic += 0.5 * qd[i] * data->M[i][j] * qd[j];
    for (int i = 0; i < n; i++) {
        double c[3];
        sc_point_position(chain, data, i, chain->com[i], c);
        potential -= chain->mass[i] * v3_dot(chain->gravity, c);
    }
    return kinetic + potential;
}
