/* The cart-pole as a two-joint serial chain (docs/model.md): a prismatic cart joint and a
 * revolute hinge carrying the pendulum, a point mass at the tip of a rod that may have a
 * mass of its own (uniform from the hinge to the tip), as a chain plant's joint list
 * (chain_plant.h). */
#ifndef CARTPOLE_CHAIN_H
#define CARTPOLE_CHAIN_H

#include "chain_plant.h"

/* its body parameters, in the order of their slots (the flat array of tests/c/mechanics_shim.c) */
#define CARTPOLE_PARAMETERS(X) X(m1) X(m2) X(l) X(g) X(fp) X(fa) X(m_rod)

/* Joint 1 slides the cart along y1, joint 2 turns the pole about z2 = z1 with q2 = 0 upright,
 * gravity along -x0 ("x1 is up"). Link 2 (the pole) is one rigid body, the tip mass m2 and the
 * rod m_rod together. */
extern const ChainJointList cartpole_joints;

/* The serial-chain algorithms compiled for the cart-pole's shapes (serial_chain_recursion.h):
 * cartpole_algorithms for a point-mass pole (m_rod = 0), cartpole_rod_algorithms for one with
 * rotational inertia; every valid parameter set has one of the two. */
extern const ScAlgorithms cartpole_algorithms;
extern const ScAlgorithms cartpole_rod_algorithms;

#endif
