/* The parameter rules (fmu_parameters.h) every LQR controller has, once: its force limit and
 * the weights of its Riccati design, each against the including model's VR_ names. */
#ifndef CONTROL_RULES_H
#define CONTROL_RULES_H

#include "fmu_parameters.h"

#define CONTROL_FORCE_LIMIT_RULE FMU_RULE(u_max, FMU_POSITIVE, "the force limit")
#define LQR_STATE_WEIGHT_RULE(NAME) FMU_RULE(NAME, FMU_NON_NEGATIVE, "an LQR state weight")
#define LQR_FORCE_WEIGHT_RULE FMU_RULE(R_tau1, FMU_POSITIVE, "the LQR force weight")

#endif
