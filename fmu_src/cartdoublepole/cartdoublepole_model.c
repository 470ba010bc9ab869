/* CartDoublePole: the chain plant (chain_plant.h) of the double pole's joints
 * (cartdoublepole_chain.c), with its variables, its parameter rules (cartdoublepole_rules.h)
 * and the ends of both poles. */
#include "cart_on_rail.h"
#include "cartdoublepole_chain.h"
#include "cartdoublepole_rules.h"
#include "model_variables.h"

static const FmuParameterRule rules[] = {CARTDOUBLEPOLE_RULES,
                                         FMU_RULE(rtol, FMU_OPEN_UNIT, "the relative tolerance")};
static const FmuBodyRule bodies[] = {CARTDOUBLEPOLE_BODIES};
static const unsigned parameter_vr[] = {CARTDOUBLEPOLE_PARAMETERS(CHAIN_VR)};
/* the ends of the poles, along the rail and up */
static const ChainTip tips[] = {{CARTDOUBLEPOLE_POLE1, VR_l2, VR_tip2_x, VR_tip2_y},
                                {CARTDOUBLEPOLE_POLE2, VR_l3, VR_tip3_x, VR_tip3_y}};

static const ChainPlant chain_plant = CART_PLANT_TABLE(cartdoublepole_joints, 3);
#include "chain_plant_model.h"
