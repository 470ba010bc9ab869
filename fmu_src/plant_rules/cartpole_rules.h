/* The cart-pole's parameter rules (fmu_parameters.h), once for the plant and for its
 * controller, which believes in the same plant: each expands against the including model's
 * own value references (VR_m1 ... of its model_variables.h). The model descriptions state
 * the same ranges as min/max (tests/test_parameter_ranges.py holds them against these). */
#ifndef CARTPOLE_RULES_H
#define CARTPOLE_RULES_H

#include "fmu_parameters.h"

#define CARTPOLE_RULES                                     \
    FMU_RULE(m1, FMU_POSITIVE, "the cart mass"),           \
    FMU_RULE(m2, FMU_NON_NEGATIVE, "the tip mass"),        \
    FMU_RULE(m_rod, FMU_NON_NEGATIVE, "the rod mass"),     \
    FMU_RULE(l, FMU_POSITIVE, "the rod length"),           \
    FMU_RULE(fp, FMU_NON_NEGATIVE, "the rail friction"),   \
    FMU_RULE(fa, FMU_NON_NEGATIVE, "the hinge friction"),  \
    FMU_RULE(g, FMU_FINITE, "gravity")

/* a pendulum without mass has no inertia about its hinge: the mass matrix is singular */
#define CARTPOLE_BODIES FMU_BODY("the pendulum", m2, m_rod)

#endif
