/* The cart-pole as a two-joint serial chain (SPEC.md): a prismatic cart joint and a
 * revolute hinge carrying a point mass at the tip of a massless rod. */
#ifndef CARTPOLE_CHAIN_H
#define CARTPOLE_CHAIN_H

#include "serial_chain.h"

typedef struct {
    double m1, m2, l, g, fp, fa;
} CartPoleParameters;

/* sc_forward_dynamics or a version of it compiled for one chain shape */
typedef bool (*ForwardDynamics)(const SerialChain *chain, SerialChainData *data, const double *q,
                                const double *qd, const double *tau, double *qdd);

/* Build the chain: joint 0 slides the cart along y1, joint 1 turns the pole about
 * z2 = z1 with q2 = 0 upright, gravity along -x0 ("x1 is up"). Returns the forward
 * dynamics to use for it: cartpole_forward_dynamics for every valid parameter set
 * (l != 0), sc_forward_dynamics otherwise. */
ForwardDynamics cartpole_build_chain(const CartPoleParameters *p, SerialChain *chain);

/* sc_forward_dynamics compiled for the cart-pole's shape (serial_chain_recursion.h):
 * the same numbers, without the branches on the shape. */
bool cartpole_forward_dynamics(const SerialChain *chain, SerialChainData *data, const double *q,
                               const double *qd, const double *tau, double *qdd);

#endif
