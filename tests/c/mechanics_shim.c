/* Flat entry points into the Newton-Euler unit for the ctypes tests (tests/mechanics.py): the
 * cart-pole's chain by the shared ones of chain_shim.h, and a general chain. Not part of any FMU. */
#include "cartpole_chain.h"
#include "chain_shim.h"
#include "serial_chain_recursion.h"

#include <string.h>

/* params: m1 m2 l g fp fa m_rod, the slots of CARTPOLE_PARAMETERS */
static const ScAlgorithms *cartpole(const double *params, SerialChain *chain) {
    return chain_build(&cartpole_joints, params, chain);
}

/* 1 when the chain of these parameters runs the version compiled for the cart-pole's shape
 * with a point-mass pole (cartpole_algorithms), 2 for the one with a rod that has mass
 * (cartpole_rod_algorithms), 0 for sc_any_shape */
EXPORT int shim_cartpole_has_compiled_shape(const double *params) {
    return shim_compiled_shape(cartpole, params, &cartpole_algorithms, &cartpole_rod_algorithms);
}

EXPORT void shim_cartpole_inverse_dynamics(const double *params, const double *q, const double *qd,
                                           const double *qdd, double *tau) {
    shim_inverse_dynamics(cartpole, params, q, qd, qdd, tau);
}

/* M is row-major 2x2 */
EXPORT int shim_cartpole_forward_dynamics(const double *params, const double *q, const double *qd,
                                          const double *tau, double *M, double *bias, double *qdd,
                                          double *energy, int any_shape) {
    return shim_forward_dynamics(cartpole, params, q, qd, tau, M, bias, qdd, energy, any_shape);
}

/* A general chain from flat arrays (see shim_chain_dynamics); false on a bad chain. */
static bool build_chain(int n, const int *type, const int *axis, const double *R0, const double *p0,
                        const double *mass, const double *com, const double *inertia, const double *damping,
                        const double *gravity, SerialChain *chain) {
    sc_init(chain, gravity);
    for (int i = 0; i < n; i++)
        if (sc_add_joint(chain, type[i] ? SC_REVOLUTE : SC_PRISMATIC, axis[i], R0 + 9 * i, p0 + 3 * i, mass[i],
                         com + 3 * i, inertia + 9 * i, damping[i]) < 0)
            return false;
    return true;
}

/* Three-joint shapes compiled as a model would compile its own (SC_DEFINE_ALGORITHMS), so that
 * the tests can hold the compiled code of branches the cart-pole does not take against the
 * general code: a cart with two poles in series (the second hinge off the first pole's
 * origin), with point masses or with rods, and a chain with every fixed datum there
 * (rotated, offset joints, a prismatic joint behind a revolute one). */
#define JOINT SC_JOINT_SHAPE
static const ScShape double_pole_shape = {3, {JOINT(SC_PRISMATIC, 1, .rotated = true), JOINT(SC_REVOLUTE, 2, .com_offset = true),
                                              JOINT(SC_REVOLUTE, 2, .offset = true, .com_offset = true)}};
static const ScShape double_pole_rods_shape = {
    3, {JOINT(SC_PRISMATIC, 1, .rotated = true), JOINT(SC_REVOLUTE, 2, .com_offset = true, .inertia = true),
        JOINT(SC_REVOLUTE, 2, .offset = true, .com_offset = true, .inertia = true)}};
static const ScShape everything_shape = {
    3, {JOINT(SC_REVOLUTE, 0, .rotated = true, .offset = true, .com_offset = true, .inertia = true),
        JOINT(SC_PRISMATIC, 1, .rotated = true, .offset = true, .com_offset = true, .inertia = true),
        JOINT(SC_REVOLUTE, 2, .rotated = true, .offset = true, .com_offset = true, .inertia = true)}};
SC_DEFINE_ALGORITHMS(double_pole, double_pole_shape);
SC_DEFINE_ALGORITHMS(double_pole_rods, double_pole_rods_shape);
SC_DEFINE_ALGORITHMS(everything, everything_shape);

/* The shape sc_add_joint derives for a general chain: per joint type, axis, rotated, offset,
 * com_offset, inertia (0 or 1) into shape[6 * n]; returns n, or 0 on a bad chain. */
EXPORT int shim_chain_shape(int n, const int *type, const int *axis, const double *R0, const double *p0,
                            const double *mass, const double *com, const double *inertia, const double *damping,
                            const double *gravity, int *shape) {
    SerialChain chain;
    if (!build_chain(n, type, axis, R0, p0, mass, com, inertia, damping, gravity, &chain)) return 0;
    for (int i = 0; i < n; i++) {
        const ScJointShape *J = &chain.shape.joint[i];
        const int flags[6] = {J->type == SC_REVOLUTE, J->axis, J->rotated, J->offset, J->com_offset, J->inertia};
        for (int k = 0; k < 6; k++) shape[6 * i + k] = flags[k];
    }
    return n;
}

/* The algorithms of a chain and their tangents, by sc_any_shape (compiled = 0) or by a set
 * compiled for its shape (compiled = 1: the cart-pole's, for a chain built by
 * chain_build from params when n = 0; else one of the three-joint shapes above).
 * Writes, n = the chain's joints:
 *   out[0 n)   tau = ID(q, qd, qdd)         out[n 2n)  dtau along (dq, dqd, dqdd)
 *   out[2n 3n) the same without gravity     out[3n 4n) its tangent
 *   out[4n 5n) qdd_fd = FD(q, qd, tau_in)   out[5n 6n) its tangent along (dq, dqd, dtau_in)
 *   out[6n] E at (q, qd)                    out[6n+1] its tangent along (dq, dqd)
 *   out[6n+2 .. +5) the point `point` of link `link` in the base frame, then its tangent along dq.
 * Returns n, or 0 on a bad chain, a shape with no compiled set, or M not positive definite. */
EXPORT int shim_chain_tangents(int n, const int *type, const int *axis, const double *R0, const double *p0,
                               const double *mass, const double *com, const double *inertia, const double *damping,
                               const double *gravity, const double *params, int compiled, const double *q,
                               const double *qd, const double *qdd, const double *tau_in, const double *dq,
                               const double *dqd, const double *dqdd, const double *dtau_in, int link,
                               const double *point, double *out) {
    SerialChain chain;
    SerialChainData data;
    const ScAlgorithms *algorithms = &sc_any_shape;
    if (n == 0) {
        const ScAlgorithms *for_its_shape = cartpole(params, &chain);
        if (compiled) algorithms = for_its_shape;
        n = chain.shape.n;
    } else {
        if (!build_chain(n, type, axis, R0, p0, mass, com, inertia, damping, gravity, &chain)) return 0;
        if (compiled) {
            const ScShape *shapes[3] = {&double_pole_shape, &double_pole_rods_shape, &everything_shape};
            const ScAlgorithms *sets[3] = {&double_pole_algorithms, &double_pole_rods_algorithms,
                                           &everything_algorithms};
            algorithms = NULL;
            for (int k = 0; k < 3; k++)
                if (sc_same_shape(&chain.shape, shapes[k])) algorithms = sets[k];
        }
    }
    if (!algorithms || link < 0 || link >= n) return 0;
    double *tau = out, *dtau = out + n, *tau0 = out + 2 * n, *dtau0 = out + 3 * n, *qdd_fd = out + 4 * n,
           *dqdd_fd = out + 5 * n, position[3], tau_id[SC_MAX_JOINTS];
    algorithms->inverse_dynamics(&chain, &data, q, qd, qdd, tau_id);
    algorithms->inverse_dynamics_tangent(&chain, &data, qd, qdd, dq, dqd, dqdd, true, tau, dtau);
    /* the tangent's primal is the plain inverse dynamics, bit for bit */
    if (memcmp(tau, tau_id, (size_t)n * sizeof tau[0]) != 0) return 0;
    algorithms->inverse_dynamics_tangent(&chain, &data, qd, qdd, dq, dqd, dqdd, false, tau0, dtau0);
    if (!algorithms->forward_dynamics(&chain, &data, q, qd, tau_in, qdd_fd)) return 0;
    algorithms->forward_dynamics_tangent(&chain, &data, qd, qdd_fd, dq, dqd, dtau_in, dqdd_fd);
    out[6 * n] = algorithms->energy(&chain, &data, qd);
    out[6 * n + 1] = algorithms->energy_tangent(&chain, &data, qd, dq, dqd);
    algorithms->point_position_tangent(&chain, &data, link, point, dq, out + 6 * n + 2, out + 6 * n + 5);
    /* the tangent's position is the plain one, bit for bit */
    algorithms->point_position(&chain, &data, link, point, position);
    for (int k = 0; k < 3; k++)
        if (memcmp(&position[k], &out[6 * n + 2 + k], sizeof position[k]) != 0) return 0;
    return n;
}

/* A general chain from flat arrays: type[n] (0 prismatic, 1 revolute), axis[n],
 * R0[n*9], p0[n*3], mass[n], com[n*3], inertia[n*9], damping[n], gravity[3].
 * Writes tau = ID(q, qd, qdd), M (n*n) and bias (n); returns 0 on a bad chain. */
EXPORT int shim_chain_dynamics(int n, const int *type, const int *axis, const double *R0,
                               const double *p0, const double *mass, const double *com,
                               const double *inertia, const double *damping, const double *gravity,
                               const double *q, const double *qd, const double *qdd, double *tau,
                               double *M, double *bias, double *qdd_out) {
    SerialChain chain;
    SerialChainData data;
    if (!build_chain(n, type, axis, R0, p0, mass, com, inertia, damping, gravity, &chain)) return 0;
    sc_inverse_dynamics(&chain, &data, q, qd, qdd, tau);
    sc_mass_matrix(&chain, &data);
    sc_bias(&chain, &data, qd);
    for (int i = 0; i < n; i++) {
        bias[i] = data.bias[i];
        for (int j = 0; j < n; j++) M[n * i + j] = data.M[i][j];
    }
    double rhs[SC_MAX_JOINTS];
    for (int i = 0; i < n; i++) rhs[i] = tau[i];
    return sc_forward_dynamics(&chain, &data, q, qd, rhs, qdd_out) ? 1 : 0;
}
