/* The serial chain's entry points for any shape: building a chain, and the
 * Newton-Euler algorithms of serial_chain_recursion.h with the shape read at run time. */
#include "serial_chain.h"

#include <string.h>

#include "serial_chain_recursion.h"

void sc_init(SerialChain *chain, const double gravity[3]) {
    memset(chain, 0, sizeof *chain);
    if (!gravity) return;
    for (int k = 0; k < 3; k++) {
        chain->gravity[k] = gravity[k];
        chain->base_acc[k] = -gravity[k];
    }
}

int sc_add_joint(SerialChain *chain, ScJointType type, int axis, const double *R0,
                 const double p0[3], double mass, const double com[3],
                 const double *inertia, double damping) {
    ScShape *S = &chain->shape;
    const int i = S->n;
    if (i >= SC_MAX_JOINTS || axis < 0 || axis > 2) return -1;
    S->type[i] = type;
    S->axis[i] = axis;
    S->ortho[i][0] = (axis + 1) % 3;
    S->ortho[i][1] = (axis + 2) % 3;
    bool identity = true;
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++) {
            chain->R0[i][r][c] = R0 ? R0[3 * r + c] : (r == c);
            identity = identity && chain->R0[i][r][c] == (r == c);
        }
    bool zero_offset = true;
    S->com_at_origin[i] = true;
    for (int k = 0; k < 3; k++) {
        chain->p0[i][k] = p0 ? p0[k] : 0.0;
        chain->com[i][k] = com ? com[k] : 0.0;
        zero_offset = zero_offset && chain->p0[i][k] == 0.0;
        S->com_at_origin[i] = S->com_at_origin[i] && chain->com[i][k] == 0.0;
    }
    S->aligned[i] = type == SC_REVOLUTE && identity;
    S->still[i] = i == 0 || (S->still[i - 1] && S->type[i - 1] == SC_PRISMATIC);
    S->at_origin[i] = type == SC_REVOLUTE && zero_offset;
    S->point_mass[i] = true;
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++) {
            chain->inertia[i][r][c] = inertia ? inertia[3 * r + c] : 0.0;
            if (chain->inertia[i][r][c] != 0.0) S->point_mass[i] = false;
        }
    chain->mass[i] = mass;
    chain->damping[i] = damping;
    /* a unit acceleration of the joint, the link at rest: the start of column i of M */
    const double zero[3] = {0, 0, 0};
    double e[3] = {0, 0, 0};
    e[axis] = 1.0;
    ne_link_wrench(S, chain, i, NULL, type == SC_REVOLUTE ? e : zero, type == SC_REVOLUTE ? zero : e,
                   chain->unit_f[i], chain->unit_nm[i]);
    S->n = i + 1;
    return i;
}

bool sc_same_shape(const ScShape *a, const ScShape *b) {
    if (a->n != b->n) return false;
    for (int i = 0; i < a->n; i++)
        if (a->type[i] != b->type[i] || a->axis[i] != b->axis[i] || a->ortho[i][0] != b->ortho[i][0] ||
            a->ortho[i][1] != b->ortho[i][1] || a->point_mass[i] != b->point_mass[i] ||
            a->com_at_origin[i] != b->com_at_origin[i] || a->aligned[i] != b->aligned[i] ||
            a->at_origin[i] != b->at_origin[i] || a->still[i] != b->still[i])
            return false;
    return true;
}

void sc_kinematics(const SerialChain *chain, SerialChainData *data, const double *q) {
    ne_kinematics(&chain->shape, chain, data, q);
}

void sc_inverse_dynamics(const SerialChain *chain, SerialChainData *data, const double *q,
                         const double *qd, const double *qdd, double *tau) {
    ne_kinematics(&chain->shape, chain, data, q);
    ne_sweep(&chain->shape, chain, data, qd, qdd, chain->base_acc, tau, false);
}

void sc_bias(const SerialChain *chain, SerialChainData *data, const double *qd) {
    static const double zero[SC_MAX_JOINTS] = {0};
    ne_sweep(&chain->shape, chain, data, qd, zero, chain->base_acc, data->bias, false);
}

void sc_mass_matrix(const SerialChain *chain, SerialChainData *data) {
    static const double zero[SC_MAX_JOINTS] = {0}, no_gravity[3] = {0, 0, 0};
    double tau[SC_MAX_JOINTS];
    ne_sweep(&chain->shape, chain, data, zero, zero, no_gravity, tau, true);
}

bool sc_forward_dynamics(const SerialChain *chain, SerialChainData *data, const double *q,
                         const double *qd, const double *tau, double *qdd) {
    return ne_forward_dynamics(&chain->shape, chain, data, q, qd, tau, qdd);
}

void sc_point_position(const SerialChain *chain, const SerialChainData *data, int link,
                       const double point[3], double out[3]) {
    ne_point_position(&chain->shape, data, link, point, out);
}

double sc_energy(const SerialChain *chain, const SerialChainData *data, const double *qd) {
    return ne_energy(&chain->shape, chain, data, qd);
}

const ScAlgorithms sc_any_shape = {sc_forward_dynamics, sc_point_position, sc_energy};
