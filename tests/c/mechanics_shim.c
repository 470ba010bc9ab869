/* Flat entry points into the Newton-Euler unit for the ctypes tests (tests/mechanics.py): the
 * cart-pole's chain by the shared ones of chain_shim.h, and a general chain. Not part of any FMU. */
#include "cartpole_chain.h"
#include "chain_shim.h"

/* params: m1 m2 l g fp fa m_rod */
static const ScAlgorithms *cartpole(const double *params, SerialChain *chain) {
    const CartPoleParameters p = {params[0], params[1], params[2], params[3], params[4], params[5], params[6]};
    return cartpole_build_chain(&p, chain);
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
    sc_init(&chain, gravity);
    for (int i = 0; i < n; i++) {
        if (sc_add_joint(&chain, type[i] ? SC_REVOLUTE : SC_PRISMATIC, axis[i], R0 + 9 * i, p0 + 3 * i,
                         mass[i], com + 3 * i, inertia + 9 * i, damping[i]) < 0)
            return 0;
    }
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
