#include "cartpole_chain.h"

#include <stddef.h>

#include "rod_body.h"
#include "serial_chain_recursion.h"

enum { AXIS_X = 0, AXIS_Y = 1, AXIS_Z = 2 };

/* What sc_add_joint derives for the chain below whenever l != 0 and m_rod = 0: a prismatic
 * joint along y behind a fixed rotation, then an aligned revolute joint about z at the
 * cart's origin, both links point masses, the pole's at its tip. */
static const ScShape cartpole_shape = {
    .n = 2,
    .type = {SC_PRISMATIC, SC_REVOLUTE},
    .axis = {AXIS_Y, AXIS_Z},
    .ortho = {{AXIS_Z, AXIS_X}, {AXIS_X, AXIS_Y}},
    .point_mass = {true, true},
    .com_at_origin = {true, false},
    .aligned = {false, true},
    .at_origin = {false, true},
    .still = {true, true},
};

/* The same with a rod that has mass (m_rod > 0): the pole has rotational inertia about
 * its centre of mass, which is no longer at the tip. */
static const ScShape cartpole_rod_shape = {
    .n = 2,
    .type = {SC_PRISMATIC, SC_REVOLUTE},
    .axis = {AXIS_Y, AXIS_Z},
    .ortho = {{AXIS_Z, AXIS_X}, {AXIS_X, AXIS_Y}},
    .point_mass = {true, false},
    .com_at_origin = {true, false},
    .aligned = {false, true},
    .at_origin = {false, true},
    .still = {true, true},
};

SC_DEFINE_ALGORITHMS(cartpole, cartpole_shape);
SC_DEFINE_ALGORITHMS(cartpole_rod, cartpole_rod_shape);

const ScAlgorithms *cartpole_build_chain(const CartPoleParameters *p, SerialChain *chain) {
    /* 0R1: rotation about x0 by +90 degrees, so the rail y1 is z0 and x1 = x0 is up */
    static const double R01[3][3] = {{1, 0, 0}, {0, 0, -1}, {0, 1, 0}};
    const double gravity[3] = {-p->g, 0.0, 0.0};

    /* The pole as one rigid body (rod_body.h): the tip mass m2 at [l, 0, 0] and the uniform
     * rod from the hinge to the tip; m_rod = 0 gives exactly the point-mass chain. */
    double mp, com[3], inertia[9];
    rod_body(p->m2, p->m_rod, p->l, &mp, com, inertia);

    sc_init(chain, gravity);
    sc_add_joint(chain, SC_PRISMATIC, AXIS_Y, &R01[0][0], NULL, p->m1, NULL, NULL, p->fp);
    sc_add_joint(chain, SC_REVOLUTE, AXIS_Z, NULL, NULL, mp, com, inertia, p->fa);
    if (sc_same_shape(&chain->shape, &cartpole_shape)) return &cartpole_algorithms;
    if (sc_same_shape(&chain->shape, &cartpole_rod_shape)) return &cartpole_rod_algorithms;
    return &sc_any_shape;
}
