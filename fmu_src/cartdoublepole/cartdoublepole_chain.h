/* The double inverted pendulum on a cart as a three-joint serial chain: a prismatic cart
 * joint, a revolute hinge carrying pole 1 and a revolute hinge at the end of pole 1 carrying
 * pole 2. Each pole is a uniform rod with a point mass at its end, one rigid body. */
#ifndef CARTDOUBLEPOLE_CHAIN_H
#define CARTDOUBLEPOLE_CHAIN_H

#include "serial_chain.h"

typedef struct {
    double m1;              /* cart */
    double m2, m_rod2, l2;  /* pole 1: point mass at its end, rod, length */
    double m3, m_rod3, l3;  /* pole 2 */
    double g;
    double fp, fa2, fa3;    /* viscous friction of the rail and of the two hinges */
} CartDoublePoleParameters;

/* Build the chain: joint 0 slides the cart along y1, joint 1 turns pole 1 about z2 = z1 at
 * the cart's origin (q2 = 0 upright, positive tilts toward +q1), joint 2 turns pole 2 about
 * z3 = z2 at [l2, 0, 0] of pole 1 (q3 relative to pole 1); gravity along -x0 ("x1 is up").
 * Returns the algorithms to use on it: cartdoublepole_algorithms when both rods have mass,
 * cartdoublepole_point_mass_algorithms when neither has, sc_any_shape otherwise. */
const ScAlgorithms *cartdoublepole_build_chain(const CartDoublePoleParameters *p, SerialChain *chain);

/* The serial-chain algorithms compiled for the double pendulum's two common shapes
 * (serial_chain_recursion.h): the numbers of sc_any_shape without the branches on the shape. */
extern const ScAlgorithms cartdoublepole_algorithms;
extern const ScAlgorithms cartdoublepole_point_mass_algorithms;

/* The link of each pole and the point at its end, in that link's frame (where m2, m3 sit). */
enum { CARTDOUBLEPOLE_POLE1 = 1, CARTDOUBLEPOLE_POLE2 = 2 };

#endif
