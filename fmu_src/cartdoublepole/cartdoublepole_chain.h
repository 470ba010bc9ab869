/* The double inverted pendulum on a cart as a three-joint serial chain: a prismatic cart
 * joint, a revolute hinge carrying pole 1 and a revolute hinge at the end of pole 1 carrying
 * pole 2, as a chain plant's joint list (chain_plant.h). Each pole is a uniform rod with a
 * point mass at its end, one rigid body. */
#ifndef CARTDOUBLEPOLE_CHAIN_H
#define CARTDOUBLEPOLE_CHAIN_H

#include "chain_plant.h"

/* its body parameters, in the order of their slots (the model description's, and the flat
 * array of tests/c/cartdoublepole_shim.c) */
#define CARTDOUBLEPOLE_PARAMETERS(X) X(m1) X(m2) X(m3) X(m_rod2) X(m_rod3) X(l2) X(l3) X(g) X(fp) X(fa2) X(fa3)

/* Joint 1 slides the cart along y1, joint 2 turns pole 1 about z2 = z1 at the cart's origin
 * (q2 = 0 upright, positive tilts toward +q1), joint 3 turns pole 2 about z3 = z2 at [l2, 0, 0]
 * of pole 1 (q3 relative to pole 1); gravity along -x0 ("x1 is up"). */
extern const ChainJointList cartdoublepole_joints;

/* The serial-chain algorithms compiled for the double pendulum's two common shapes
 * (serial_chain_recursion.h): cartdoublepole_algorithms when both rods have mass,
 * cartdoublepole_point_mass_algorithms when neither has. */
extern const ScAlgorithms cartdoublepole_algorithms;
extern const ScAlgorithms cartdoublepole_point_mass_algorithms;

/* The link of each pole and the point at its end, in that link's frame (where m2, m3 sit). */
enum { CARTDOUBLEPOLE_POLE1 = 1, CARTDOUBLEPOLE_POLE2 = 2 };

#endif
