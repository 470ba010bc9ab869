/* The chain plant's work outside the hot path (chain_plant.h): checking the parameters and
 * the chain they give (chain_build.c), and the messages. */
#include "chain_plant.h"

#include <stdio.h>
#include <string.h>

/* The name of Real vr in the model description. */
static const char *real_name(unsigned vr) {
    for (size_t k = 0; k < fmu_model_info.n_variables; k++) {
        const FmuVariable *v = &fmu_model_info.variables[k];
        if (v->type == FMU_REAL && v->vr == vr) return v->name;
    }
    return "?";
}

/* "name = value, " for each vr into text (truncated to size), the last without the comma */
static void name_values(char *text, size_t size, const unsigned *vr, int n, const double *value) {
    size_t used = strlen(text);
    for (int k = 0; k < n && used < size; k++) {
        snprintf(text + used, size - used, "%s%s = %g", k ? ", " : "", real_name(vr[k]), value[k]);
        used += strlen(text + used);
    }
}

/* The variables of x = (q, qd) and of tau, in the model description's order. */
static void states_and_inputs(const ChainPlant *plant, const double *x, const double *tau, char *text, size_t size) {
    unsigned vr[4 * SC_MAX_JOINTS];
    double value[4 * SC_MAX_JOINTS];
    const int n = plant->n, with_inputs = tau ? n : 0;
    for (int k = 0; k < 2 * n; k++) {
        vr[k] = plant->q_vr + (unsigned)k;
        value[k] = x[k];
    }
    for (int k = 0; k < with_inputs; k++) {
        vr[2 * n + k] = plant->tau_vr + (unsigned)k;
        value[2 * n + k] = tau[k];
    }
    text[0] = '\0';
    name_values(text, size, vr, 2 * n + with_inputs, value);
}

void chain_plant_log_not_positive_definite(const ChainPlant *plant, const double *x, FmuInstance *log) {
    /* M depends on the angles of the revolute joints alone */
    unsigned vr[SC_MAX_JOINTS];
    double angle[SC_MAX_JOINTS];
    int n_angles = 0;
    for (int i = 0; i < plant->n; i++)
        if (plant->joints->joint[i].type == SC_REVOLUTE) {
            vr[n_angles] = plant->q_vr + (unsigned)i;
            angle[n_angles++] = x[i];
        }
    char text[512] = "";
    name_values(text, sizeof text, vr, n_angles, angle);
    fmu_log_error(log, "the mass matrix is not positive definite at %s", text);
}

void chain_plant_log_not_finite(const ChainPlant *plant, const double *x, const double *r, FmuInstance *log) {
    char text[1024];
    states_and_inputs(plant, x, r + plant->tau_vr, text, sizeof text);
    fmu_log_error(log, "the result is not finite (%s)", text);
}

/* The variable table against the model description: the states (q, qd) consecutive from q_vr,
 * their derivatives from der_vr. A plant's mistake, said as one. */
static bool layout_matches(const ChainPlant *plant, FmuInstance *log) {
    bool ok = fmu_model_info.n_states == (size_t)(2 * plant->n) && plant->joints->n == plant->n &&
              plant->joints->n_parameters <= CHAIN_MAX_PARAMETERS && plant->n_tips <= CHAIN_MAX_TIPS;
    for (size_t k = 0; ok && k < fmu_model_info.n_states; k++)
        ok = fmu_model_info.state_vr[k] == plant->q_vr + k && fmu_model_info.derivative_vr[k] == plant->der_vr + k;
    if (!ok) fmu_log_error(log, "the chain plant's variable table does not match its model description's states");
    return ok;
}

/* The states' start parameters must be finite (before initialization also the states themselves). */
static bool starts_finite(const double *real, FmuInstance *log) {
    bool ok = true;
    for (size_t k = 0; fmu_model_info.state_start_vr && k < fmu_model_info.n_states; k++) {
        const unsigned vr = fmu_model_info.state_start_vr[k];
        const FmuParameterRule rule = {real_name(vr), vr, FMU_FINITE, "the initial state"};
        ok &= fmu_check_parameters(&rule, 1, real, log);
    }
    return ok;
}

/* Why the chain cannot give a valid mass matrix, or NULL: every body needs inertia of its own
 * about its joint (its mass along a prismatic one), finite and > 0, and M at q = 0 must be
 * finite (valid one by one, masses and lengths can still overflow or underflow its terms). */
static const char *chain_out_of_range(const SerialChain *chain, char *why, size_t size) {
    for (int i = 0; i < chain->shape.n; i++) {
        const int a = chain->shape.joint[i].axis, b = (a + 1) % 3, c = (a + 2) % 3;
        const double *com = chain->com[i];
        const double own = chain->shape.joint[i].type == SC_PRISMATIC
                               ? chain->mass[i]
                               : chain->inertia[i][a][a] + chain->mass[i] * (com[b] * com[b] + com[c] * com[c]);
        if (!(isfinite(own) && own > 0.0)) {
            snprintf(why, size, "the body of joint %d has %s %g about its axis: it must be finite and > 0", i + 1,
                     chain->shape.joint[i].type == SC_PRISMATIC ? "mass" : "inertia", own);
            return why;
        }
    }
    static const double rest[SC_MAX_JOINTS] = {0};
    SerialChainData data;
    sc_kinematics(chain, &data, rest);
    sc_mass_matrix(chain, &data);
    for (int i = 0; i < chain->shape.n; i++)
        for (int j = 0; j <= i; j++)
            if (!isfinite(data.M[i][j])) {
                snprintf(why, size, "the mass matrix at q = 0 has M[%d][%d] = %g: it must be finite", i + 1, j + 1,
                         data.M[i][j]);
                return why;
            }
    return NULL;
}

bool chain_plant_apply_parameters(const ChainPlant *plant, ChainWorkspace *w, const double *real,
                                  FmuInstance *log) {
    if (!layout_matches(plant, log)) return false;
    bool ok = fmu_check_parameters(plant->rules, plant->n_rules, real, log);
    ok &= starts_finite(real, log);
    if (!ok || !fmu_check_bodies(plant->bodies, plant->n_bodies, real, log)) return false;

    const ChainJointList *joints = plant->joints;
    double p[CHAIN_MAX_PARAMETERS];
    for (int k = 0; k < joints->n_parameters; k++) p[k] = real[plant->parameter_vr[k]];
    SerialChain chain;
    const ScAlgorithms *algorithms = chain_build(joints, p, &chain);
    char why[256];
    if (chain_out_of_range(&chain, why, sizeof why)) {
        /* name the parameters of the bodies: masses, lengths, offsets */
        unsigned vr[CHAIN_MAX_PARAMETERS];
        double value[CHAIN_MAX_PARAMETERS];
        int n_named = 0;
        for (int k = 0; k < joints->n_parameters; k++) {
            bool of_a_body = false;
            for (int i = 0; i < joints->n; i++) {
                const ChainJoint *J = &joints->joint[i];
                of_a_body = of_a_body || k == J->mass || k == J->rod_mass || k == J->length || k == J->offset;
            }
            if (!of_a_body) continue;
            vr[n_named] = plant->parameter_vr[k];
            value[n_named++] = p[k];
        }
        char text[512] = "";
        name_values(text, sizeof text, vr, n_named, value);
        fmu_log_error(log, "parameters %s are out of range: %s", text, why);
        return false;
    }
    w->chain = chain;
    w->algorithms = algorithms;
    return true;
}
