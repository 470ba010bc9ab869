#include "cartpole_chain.h"

#include <stddef.h>

#include "serial_chain_recursion.h"

enum { AXIS_X = 0, AXIS_Y = 1, AXIS_Z = 2 };

/* What sc_add_joint derives for the chain below whenever l != 0: a prismatic joint
 * along y behind a fixed rotation, then an aligned revolute joint about z at the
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

SC_DEFINE_ALGORITHMS(cartpole, cartpole_shape);

const ScAlgorithms *cartpole_build_chain(const CartPoleParameters *p, SerialChain *chain) {
    /* 0R1: rotation about x0 by +90 degrees, so the rail y1 is z0 and x1 = x0 is up */
    static const double R01[3][3] = {{1, 0, 0}, {0, 0, -1}, {0, 1, 0}};
    const double gravity[3] = {-p->g, 0.0, 0.0};
    const double tip[3] = {p->l, 0.0, 0.0};

    sc_init(chain, gravity);
    sc_add_joint(chain, SC_PRISMATIC, AXIS_Y, &R01[0][0], NULL, p->m1, NULL, NULL, p->fp);
    sc_add_joint(chain, SC_REVOLUTE, AXIS_Z, NULL, NULL, p->m2, tip, NULL, p->fa);
    return sc_same_shape(&chain->shape, &cartpole_shape) ? &cartpole_algorithms : &sc_any_shape;
}
