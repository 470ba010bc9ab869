/* Checks of parameter values that every model makes, with one wording for the messages:
 * each names the parameter, its value and what it must be, so that an importer's user can
 * tell from the log alone which value to change. Every check of a list runs, so that one
 * message reports each invalid parameter, not just the first. */
#ifndef FMU_PARAMETERS_H
#define FMU_PARAMETERS_H

#include <stdbool.h>
#include <stddef.h>

#include "fmu_model.h"

typedef enum {
    FMU_FINITE,          /* any finite value */
    FMU_POSITIVE,        /* finite and > 0 */
    FMU_NON_NEGATIVE,    /* finite and >= 0 */
    FMU_OPEN_UNIT        /* in (0, 1): a relative tolerance */
} FmuRange;

typedef struct {
    const char *name;
    unsigned vr;            /* Real value reference */
    FmuRange range;
    const char *meaning;    /* what the value is, the subject of the message ("the cart mass") */
} FmuParameterRule;

/* A rule as the model's variables name it: FMU_RULE(m1, FMU_POSITIVE, "the cart mass") for the
 * Real parameter m1 (its VR_m1 of model_variables.h). */
#define FMU_RULE(NAME, RANGE, MEANING) {#NAME, VR_##NAME, (RANGE), (MEANING)}

/* Check real[rule.vr] against each rule; false (with one error per invalid value) when any fails. */
bool fmu_check_parameters(const FmuParameterRule *rules, size_t n_rules, const double *real, FmuInstance *log);

/* A body made of a point mass m and a uniform rod m_rod (both already checked >= 0) needs
 * mass, or it has no inertia about its hinge and the mass matrix is singular; `body` names
 * it in the message ("the pendulum", "pole 1"). */
bool fmu_check_body_has_mass(const char *body, const char *m_name, double m, const char *rod_name, double m_rod,
                             FmuInstance *log);

/* A body of a point mass and a uniform rod, as fmu_check_body_has_mass checks it:
 * FMU_BODY("pole 1", m2, m_rod2) for the Real parameters m2 and m_rod2. */
typedef struct {
    const char *body;
    const char *m_name, *rod_name;
    unsigned m_vr, rod_vr;
} FmuBodyRule;

#define FMU_BODY(BODY, M, ROD) {(BODY), #M, #ROD, VR_##M, VR_##ROD}

/* fmu_check_body_has_mass for each body; false (with one error per body without mass) when any fails. */
bool fmu_check_bodies(const FmuBodyRule *bodies, size_t n_bodies, const double *real, FmuInstance *log);

#endif
