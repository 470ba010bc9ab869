/* The double pole's parameter rules (fmu_parameters.h), once for the plant and for its
 * controller, which believes in the same plant: each expands against the including model's
 * own value references (VR_m1 ... of its model_variables.h). The model descriptions state
 * the same ranges as min/max (tests/test_parameter_ranges.py holds them against these). */
#ifndef CARTDOUBLEPOLE_RULES_H
#define CARTDOUBLEPOLE_RULES_H

#include "fmu_parameters.h"

#define CARTDOUBLEPOLE_RULES                                                            \
    FMU_RULE(m1, FMU_POSITIVE, "the cart mass"),                                        \
    FMU_RULE(m2, FMU_NON_NEGATIVE, "the point mass at the end of pole 1"),              \
    FMU_RULE(m3, FMU_NON_NEGATIVE, "the point mass at the end of pole 2"),              \
    FMU_RULE(m_rod2, FMU_NON_NEGATIVE, "the rod mass of pole 1"),                       \
    FMU_RULE(m_rod3, FMU_NON_NEGATIVE, "the rod mass of pole 2"),                       \
    FMU_RULE(l2, FMU_POSITIVE, "the length of pole 1"),                                 \
    FMU_RULE(l3, FMU_POSITIVE, "the length of pole 2"),                                 \
    FMU_RULE(fp, FMU_NON_NEGATIVE, "the rail friction"),                                \
    FMU_RULE(fa2, FMU_NON_NEGATIVE, "the friction of the hinge of pole 1"),             \
    FMU_RULE(fa3, FMU_NON_NEGATIVE, "the friction of the hinge between the poles"),     \
    FMU_RULE(g, FMU_FINITE, "gravity")

/* a pole without mass has no inertia about its hinge: the mass matrix is singular */
#define CARTDOUBLEPOLE_BODIES FMU_BODY("pole 1", m2, m_rod2), FMU_BODY("pole 2", m3, m_rod3)

#endif
