/* The cart-pole as a two-joint serial chain (SPEC.md): a prismatic cart joint and a
 * revolute hinge carrying a point mass at the tip of a massless rod. */
#ifndef CARTPOLE_CHAIN_H
#define CARTPOLE_CHAIN_H

#include "serial_chain.h"

typedef struct {
    double m1, m2, l, g, fp, fa;
} CartPoleParameters;

/* Build the chain: joint 0 slides the cart along y1, joint 1 turns the pole about
 * z2 = z1 with q2 = 0 upright, gravity along -x0 ("x1 is up"). Returns the algorithms
 * to use on it: cartpole_algorithms for every valid parameter set (l != 0),
 * sc_any_shape otherwise. */
const ScAlgorithms *cartpole_build_chain(const CartPoleParameters *p, SerialChain *chain);

/* The serial-chain algorithms compiled for the cart-pole's shape (serial_chain_recursion.h):
 * the numbers of sc_any_shape, without the branches on the shape. */
extern const ScAlgorithms cartpole_algorithms;

#endif
