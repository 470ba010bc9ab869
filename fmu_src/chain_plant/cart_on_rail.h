/* The cart on a rail that carries the poles of the cart plants (docs/model.md): joint 1 of
 * their chains slides the cart along y1, behind the fixed rotation 0R1 about x0 by +90
 * degrees, so that the rail y1 is z0 and x1 = x0 is up, where gravity points down. */
#ifndef CART_ON_RAIL_H
#define CART_ON_RAIL_H

#include "chain_plant.h"

enum { CART_RAIL_UP = 0, CART_RAIL_ALONG = 2 };   /* x0 up, z0 along the rail: the base frame's plane */

static const double cart_rail_rotation[9] = {1, 0, 0, 0, 0, -1, 0, 1, 0};   /* 0R1, row-major */

/* the cart joint of a joint list: the cart's mass and the rail's friction (slots), and its shape */
#define CART_ON_RAIL(MASS, DAMPING)                                                                   \
    {.type = SC_PRISMATIC, .axis = 1, .R0 = cart_rail_rotation, .offset = CHAIN_NONE, .mass = (MASS), \
     .rod_mass = CHAIN_NONE, .length = CHAIN_NONE, .damping = (DAMPING)}
#define CART_ON_RAIL_SHAPE SC_JOINT_SHAPE(SC_PRISMATIC, 1, .rotated = true)

/* the variable table (CHAIN_PLANT_TABLE) of a cart plant: tips along the rail and up */
#define CART_PLANT_TABLE(JOINTS, N_JOINTS) CHAIN_PLANT_TABLE(JOINTS, N_JOINTS, CART_RAIL_UP, CART_RAIL_ALONG)

#endif
