/* The cart-pole as a two-joint serial chain (docs/model.md): a prismatic cart joint and a
 * revolute hinge carrying the pendulum, a point mass at the tip of a rod that may have a
 * mass of its own (uniform from the hinge to the tip). */
#ifndef CARTPOLE_CHAIN_H
#define CARTPOLE_CHAIN_H

#include "serial_chain.h"

typedef struct {
    double m1, m2, l, g, fp, fa, m_rod;
} CartPoleParameters;

/* Build the chain: joint 0 slides the cart along y1, joint 1 turns the pole about
 * z2 = z1 with q2 = 0 upright, gravity along -x0 ("x1 is up"). Link 1 (the pole) is one
 * rigid body, the tip mass m2 and the rod m_rod together: mass m2 + m_rod, centre of
 * mass on the rod, rotational inertia about it (zero without a rod). Returns the
 * algorithms to use on it: cartpole_algorithms for a massless rod, cartpole_rod_algorithms
 * for a rod with mass (every valid parameter set has l != 0), sc_any_shape otherwise. */
const ScAlgorithms *cartpole_build_chain(const CartPoleParameters *p, SerialChain *chain);

/* The serial-chain algorithms compiled for the cart-pole's shapes (serial_chain_recursion.h):
 * the numbers of sc_any_shape, without the branches on the shape. cartpole_algorithms:
 * the pole is a point mass (m_rod = 0); cartpole_rod_algorithms: it has rotational inertia. */
extern const ScAlgorithms cartpole_algorithms;
extern const ScAlgorithms cartpole_rod_algorithms;

#endif
