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
    const int i = chain->shape.n;
    if (i >= SC_MAX_JOINTS || axis < 0 || axis > 2) return -1;
    /* the numbers, and from them the joint's shape: which of its fixed data are not zero */
    ScJointShape *J = &chain->shape.joint[i];
    *J = (ScJointShape){.type = type, .axis = axis};
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++) {
            chain->R0[i][r][c] = R0 ? R0[3 * r + c] : (r == c);
            chain->inertia[i][r][c] = inertia ? inertia[3 * r + c] : 0.0;
            J->rotated = J->rotated || chain->R0[i][r][c] != (r == c);
            J->inertia = J->inertia || chain->inertia[i][r][c] != 0.0;
        }
    for (int k = 0; k < 3; k++) {
        chain->p0[i][k] = p0 ? p0[k] : 0.0;
        chain->com[i][k] = com ? com[k] : 0.0;
        J->offset = J->offset || chain->p0[i][k] != 0.0;
        J->com_offset = J->com_offset || chain->com[i][k] != 0.0;
    }
    chain->mass[i] = mass;
    chain->damping[i] = damping;
    chain->shape.n = i + 1;
    return i;
}

bool sc_same_shape(const ScShape *a, const ScShape *b) {
    if (a->n != b->n) return false;
    for (int i = 0; i < a->n; i++) {
        const ScJointShape *x = &a->joint[i], *y = &b->joint[i];
        if (x->type != y->type || x->axis != y->axis || x->rotated != y->rotated || x->offset != y->offset ||
            x->com_offset != y->com_offset || x->inertia != y->inertia)
            return false;
    }
    return true;
}

void sc_kinematics(const SerialChain *chain, SerialChainData *data, const double *q) {
    ne_kinematics(&chain->shape, chain, data, q);
}

void sc_inverse_dynamics(const SerialChain *chain, SerialChainData *data, const double *q,
                         const double *qd, const double *qdd, double *tau) {
    ne_kinematics(&chain->shape, chain, data, q);
    ne_inverse_dynamics(&chain->shape, chain, data, qd, qdd, &data->links, tau);
}

void sc_bias(const SerialChain *chain, SerialChainData *data, const double *qd) {
    static const double zero[SC_MAX_JOINTS] = {0};
    ne_inverse_dynamics(&chain->shape, chain, data, qd, zero, &data->links, data->bias);
}

void sc_mass_matrix(const SerialChain *chain, SerialChainData *data) {
    ne_mass_matrix(&chain->shape, chain, data);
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

const ScAlgorithms sc_any_shape = {sc_inverse_dynamics,         sc_forward_dynamics,         sc_point_position,
                                   sc_energy,                   sc_inverse_dynamics_tangent, sc_forward_dynamics_tangent,
                                   sc_point_position_tangent,   sc_energy_tangent};
