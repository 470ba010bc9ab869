/* CartPole: the chain plant (chain_plant.h) of the cart-pole's joints (cartpole_chain.c),
 * with its variables, its parameter rules (cartpole_rules.h) and the tip of its pole. */
#include "cart_on_rail.h"
#include "cartpole_chain.h"
#include "cartpole_rules.h"
#include "model_variables.h"

static const FmuParameterRule rules[] = {CARTPOLE_RULES, FMU_RULE(rtol, FMU_OPEN_UNIT, "the relative tolerance")};
static const FmuBodyRule bodies[] = {CARTPOLE_BODIES};
static const unsigned parameter_vr[] = {CARTPOLE_PARAMETERS(CHAIN_VR)};
/* the end of the pole: tip_x along the rail, tip_y the height above the pivot */
static const ChainTip tips[] = {{1, VR_l, VR_tip_x, VR_tip_y}};

static const ChainPlant chain_plant = CART_PLANT_TABLE(cartpole_joints, 2);
#include "chain_plant_model.h"
