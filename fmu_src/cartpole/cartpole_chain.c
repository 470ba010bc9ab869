#include "cartpole_chain.h"

#include "cart_on_rail.h"
#include "serial_chain_recursion.h"

enum { CARTPOLE_PARAMETERS(CHAIN_SLOT) N_PARAMETERS };

/* base to tip: the cart, and the pole hinged at the cart's origin */
static const ChainJoint joints[] = {
    CART_ON_RAIL(CHAIN_P_m1, CHAIN_P_fp),
    CHAIN_POLE(CHAIN_P_m2, CHAIN_P_m_rod, CHAIN_P_l, CHAIN_P_fa),
};

#define CARTPOLE_SHAPE(ROD) CART_ON_RAIL_SHAPE, CHAIN_POLE_SHAPE(ROD)
CHAIN_COMPILE_SHAPES(cartpole, cartpole_rod, 2, CARTPOLE_SHAPE);

const ChainJointList cartpole_joints = {2, joints, N_PARAMETERS, CHAIN_P_g, CART_RAIL_UP, chain_compiled_shapes, 2};
