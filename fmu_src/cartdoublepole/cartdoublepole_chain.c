#include "cartdoublepole_chain.h"

#include <stddef.h>

#include "rod_body.h"
#include "serial_chain_recursion.h"

enum { AXIS_X = 0, AXIS_Y = 1, AXIS_Z = 2 };

/* What sc_add_joint derives for the chain below when both rods have mass: a prismatic joint
 * along y behind a fixed rotation (the cart, a point mass at its origin), an aligned revolute
 * joint about z at the cart's origin (pole 1), and an aligned revolute joint about z at the
 * end of pole 1 (pole 2, whose parent turns); both poles have inertia about their centres of
 * mass, which lie on the rods. */
static const ScShape rods_shape = {
    .n = 3,
    .type = {SC_PRISMATIC, SC_REVOLUTE, SC_REVOLUTE},
    .axis = {AXIS_Y, AXIS_Z, AXIS_Z},
    .ortho = {{AXIS_Z, AXIS_X}, {AXIS_X, AXIS_Y}, {AXIS_X, AXIS_Y}},
    .point_mass = {true, false, false},
    .com_at_origin = {true, false, false},
    .aligned = {false, true, true},
    .at_origin = {false, true, false},
    .still = {true, true, false},
};

/* The same with massless rods (m_rod2 = m_rod3 = 0): each pole a point mass at its end. */
static const ScShape point_mass_shape = {
    .n = 3,
    .type = {SC_PRISMATIC, SC_REVOLUTE, SC_REVOLUTE},
    .axis = {AXIS_Y, AXIS_Z, AXIS_Z},
    .ortho = {{AXIS_Z, AXIS_X}, {AXIS_X, AXIS_Y}, {AXIS_X, AXIS_Y}},
    .point_mass = {true, true, true},
    .com_at_origin = {true, false, false},
    .aligned = {false, true, true},
    .at_origin = {false, true, false},
    .still = {true, true, false},
};

SC_DEFINE_ALGORITHMS(cartdoublepole, rods_shape);
SC_DEFINE_ALGORITHMS(cartdoublepole_point_mass, point_mass_shape);

const ScAlgorithms *cartdoublepole_build_chain(const CartDoublePoleParameters *p, SerialChain *chain) {
    /* 0R1: rotation about x0 by +90 degrees, so the rail y1 is z0 and x1 = x0 is up */
    static const double R01[3][3] = {{1, 0, 0}, {0, 0, -1}, {0, 1, 0}};
    const double gravity[3] = {-p->g, 0.0, 0.0};
    /* pole 2's hinge sits at the end of pole 1, along x2 */
    const double hinge3[3] = {p->l2, 0.0, 0.0};
    double mass2, com2[3], inertia2[9], mass3, com3[3], inertia3[9];
    rod_body(p->m2, p->m_rod2, p->l2, &mass2, com2, inertia2);
    rod_body(p->m3, p->m_rod3, p->l3, &mass3, com3, inertia3);

    sc_init(chain, gravity);
    sc_add_joint(chain, SC_PRISMATIC, AXIS_Y, &R01[0][0], NULL, p->m1, NULL, NULL, p->fp);
    sc_add_joint(chain, SC_REVOLUTE, AXIS_Z, NULL, NULL, mass2, com2, inertia2, p->fa2);
    sc_add_joint(chain, SC_REVOLUTE, AXIS_Z, NULL, hinge3, mass3, com3, inertia3, p->fa3);
    if (sc_same_shape(&chain->shape, &rods_shape)) return &cartdoublepole_algorithms;
    if (sc_same_shape(&chain->shape, &point_mass_shape)) return &cartdoublepole_point_mass_algorithms;
    return &sc_any_shape;
}
