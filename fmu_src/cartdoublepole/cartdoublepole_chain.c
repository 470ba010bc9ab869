#include "cartdoublepole_chain.h"

#include <stddef.h>

#include "rod_body.h"
#include "serial_chain_recursion.h"

enum { AXIS_X = 0, AXIS_Y = 1, AXIS_Z = 2 };

/* The double pole's joints, base to tip: the one place where their structure is written.
 * The cart slides along y1, behind the fixed rotation 0R1; pole 1 turns about z2 = z1 at the
 * cart's origin; pole 2 about z3 = z2 at the end of pole 1 (a fixed offset). Each pole's
 * centre of mass lies on its rod, and it has rotational inertia only with a rod of some mass:
 * the two shapes the recursion is compiled for. */
#define CART_JOINT SC_JOINT_SHAPE(SC_PRISMATIC, AXIS_Y, .rotated = true)
#define POLE1_JOINT(HAS_INERTIA) SC_JOINT_SHAPE(SC_REVOLUTE, AXIS_Z, .com_offset = true, .inertia = (HAS_INERTIA))
#define POLE2_JOINT(HAS_INERTIA) \
    SC_JOINT_SHAPE(SC_REVOLUTE, AXIS_Z, .offset = true, .com_offset = true, .inertia = (HAS_INERTIA))

static const ScShape rods_shape = {3, {CART_JOINT, POLE1_JOINT(true), POLE2_JOINT(true)}};
static const ScShape point_mass_shape = {3, {CART_JOINT, POLE1_JOINT(false), POLE2_JOINT(false)}};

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

    /* the joints of the list, with their numbers; sc_add_joint reads the shape off the numbers */
    const ScJointShape *cart = &rods_shape.joint[0], *pole1 = &rods_shape.joint[1], *pole2 = &rods_shape.joint[2];
    sc_init(chain, gravity);
    sc_add_joint(chain, cart->type, cart->axis, &R01[0][0], NULL, p->m1, NULL, NULL, p->fp);
    sc_add_joint(chain, pole1->type, pole1->axis, NULL, NULL, mass2, com2, inertia2, p->fa2);
    sc_add_joint(chain, pole2->type, pole2->axis, NULL, hinge3, mass3, com3, inertia3, p->fa3);
    if (sc_same_shape(&chain->shape, &rods_shape)) return &cartdoublepole_algorithms;
    if (sc_same_shape(&chain->shape, &point_mass_shape)) return &cartdoublepole_point_mass_algorithms;
    return &sc_any_shape;
}
