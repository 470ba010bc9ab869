#include "cartdoublepole_chain.h"

#include "cart_on_rail.h"
#include "serial_chain_recursion.h"

enum { CARTDOUBLEPOLE_PARAMETERS(CHAIN_SLOT) N_PARAMETERS };

/* base to tip: the cart, pole 1 hinged at the cart's origin, pole 2 at the end of pole 1 */
static const ChainJoint joints[] = {
    CART_ON_RAIL(CHAIN_P_m1, CHAIN_P_fp),
    CHAIN_POLE(CHAIN_P_m2, CHAIN_P_m_rod2, CHAIN_P_l2, CHAIN_P_fa2),
    CHAIN_POLE_ON(CHAIN_P_l2, CHAIN_P_m3, CHAIN_P_m_rod3, CHAIN_P_l3, CHAIN_P_fa3),
};

#define DOUBLE_POLE_SHAPE(RODS) CART_ON_RAIL_SHAPE, CHAIN_POLE_SHAPE(RODS), CHAIN_POLE_ON_SHAPE(RODS)
CHAIN_COMPILE_SHAPES(cartdoublepole_point_mass, cartdoublepole, 3, DOUBLE_POLE_SHAPE);

const ChainJointList cartdoublepole_joints = {3, joints, N_PARAMETERS, CHAIN_P_g, CART_RAIL_UP, chain_compiled_shapes,
                                              2};
