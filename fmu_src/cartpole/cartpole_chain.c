#include "cartpole_chain.h"

#include <stddef.h>

#include "rod_body.h"
#include "serial_chain_recursion.h"

enum { AXIS_X = 0, AXIS_Y = 1, AXIS_Z = 2 };

/* The cart-pole's joints, base to tip: the one place where their structure is written.
 * The cart slides along y1, behind the fixed rotation 0R1; the pole turns about z2 = z1 at
 * the cart's origin, its centre of mass on the rod. The pole has rotational inertia only
 * with a rod of some mass: the two shapes the recursion is compiled for. */
#define CART_JOINT SC_JOINT_SHAPE(SC_PRISMATIC, AXIS_Y, .rotated = true)
#define POLE_JOINT(HAS_INERTIA) SC_JOINT_SHAPE(SC_REVOLUTE, AXIS_Z, .com_offset = true, .inertia = (HAS_INERTIA))

static const ScShape cartpole_shape = {2, {CART_JOINT, POLE_JOINT(false)}};
static const ScShape cartpole_rod_shape = {2, {CART_JOINT, POLE_JOINT(true)}};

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

    /* the joints of the list, with their numbers; sc_add_joint reads the shape off the numbers */
    const ScJointShape *cart = &cartpole_shape.joint[0], *pole = &cartpole_shape.joint[1];
    sc_init(chain, gravity);
    sc_add_joint(chain, cart->type, cart->axis, &R01[0][0], NULL, p->m1, NULL, NULL, p->fp);
    sc_add_joint(chain, pole->type, pole->axis, NULL, NULL, mp, com, inertia, p->fa);
    if (sc_same_shape(&chain->shape, &cartpole_shape)) return &cartpole_algorithms;
    if (sc_same_shape(&chain->shape, &cartpole_rod_shape)) return &cartpole_rod_algorithms;
    /* only for parameters the FMU refuses (l = 0 puts the pole's mass on the hinge): every
     * valid set has one of the two shapes (tests/test_mechanics.py, tests/test_rod.py) */
    return &sc_any_shape;
}
