/* A plant that is a serial chain (docs/new_plant.md): its joints, base to tip, with the
 * parameters that give their bodies (ChainJointList, in the plant's <plant>_chain.c), and the
 * variables of its model description that are the chain's states, inputs, energy and tips
 * (ChainPlant, in the plant's <plant>_model.c, which then includes chain_plant_model.h for
 * the FMU's hooks). Everything a chain plant computes is done here, once:
 *
 *   parameters -> chain   the plant's rules, each body's mass, then the chain from its joint
 *                         list, refused unless every body has inertia about its own joint
 *                         and the mass matrix at q = 0 is finite (chain_plant_apply_parameters)
 *   states -> derivatives x = (q, qd) -> (qd, M^-1 (tau - bias)), with tau the inputs
 *   outputs               the energy, and each tip: a point on a link's x axis, given in the
 *                         plane (along, up) of the base frame
 *   tangents              the directional derivatives of all of them, from the chain's tangents
 *
 * Layout the variable table must have (the model description's order): the states q1..qn,
 * qd1..qdn consecutive from q_vr, their derivatives consecutive from der_vr, one input per
 * joint consecutive from tau_vr; chain_plant_apply_parameters refuses a table that does not
 * match the model description's states. */
#ifndef CHAIN_PLANT_H
#define CHAIN_PLANT_H

#include <math.h>
#include <stdbool.h>
#include <stddef.h>

#include "fmu_model.h"
#include "fmu_parameters.h"
#include "serial_chain.h"

enum { CHAIN_NONE = -1, CHAIN_MAX_PARAMETERS = 32, CHAIN_MAX_TIPS = SC_MAX_JOINTS };

/* A plant's body parameters are a list of names, X(m1) X(m2) ...: the joint list refers to
 * them by slot (CHAIN_SLOT), the variable table by value reference (CHAIN_VR), in one order. */
#define CHAIN_SLOT(name) CHAIN_P_##name,
#define CHAIN_VR(name) VR_##name,

/* One joint and the body it moves. A number is a slot of the plant's body parameters; the
 * body is a point mass at the link origin (rod_mass and length CHAIN_NONE) or a pole: a
 * uniform rod along the link's x, from the joint to [length, 0, 0], with the point mass at
 * that end (rod_body.h). */
typedef struct {
    ScJointType type;
    int axis;                  /* 0, 1, 2: x, y, z of the link frame */
    const double *R0;          /* fixed rotation from the parent, row-major 3x3; NULL: none */
    int offset;                /* the joint sits at [offset, 0, 0] of its parent link; CHAIN_NONE: at its origin */
    int mass, rod_mass, length;
    int damping;               /* viscous friction of the joint */
} ChainJoint;

/* A pole turning about z of its link, at its parent's origin or at [OFFSET, 0, 0] of it
 * (a pole hinged on the end of another). */
#define CHAIN_POLE(MASS, ROD_MASS, LENGTH, DAMPING) \
    {.type = SC_REVOLUTE, .axis = 2, .offset = CHAIN_NONE, .mass = (MASS), .rod_mass = (ROD_MASS), \
     .length = (LENGTH), .damping = (DAMPING)}
#define CHAIN_POLE_ON(OFFSET, MASS, ROD_MASS, LENGTH, DAMPING) \
    {.type = SC_REVOLUTE, .axis = 2, .offset = (OFFSET), .mass = (MASS), .rod_mass = (ROD_MASS), \
     .length = (LENGTH), .damping = (DAMPING)}
/* their shapes (serial_chain.h): the centre of mass on the rod, rotational inertia only with a
 * rod of some mass */
#define CHAIN_POLE_SHAPE(ROD) SC_JOINT_SHAPE(SC_REVOLUTE, 2, .com_offset = true, .inertia = (ROD))
#define CHAIN_POLE_ON_SHAPE(ROD) SC_JOINT_SHAPE(SC_REVOLUTE, 2, .offset = true, .com_offset = true, .inertia = (ROD))

/* The algorithms compiled for one shape of the chain (SC_DEFINE_ALGORITHMS). */
typedef struct {
    const ScShape *shape;
    const ScAlgorithms *algorithms;
} ChainCompiled;

/* The shapes a plant's chain takes for valid parameters, compiled: SHAPE(false), every pole a
 * point mass, as POINT_MASS_algorithms, and SHAPE(true), every pole with a rod of mass, as
 * RODS_algorithms, listed in chain_compiled_shapes for the joint list. Needs
 * serial_chain_recursion.h. */
#define CHAIN_COMPILE_SHAPES(POINT_MASS, RODS, N, SHAPE)                                          \
    static const ScShape POINT_MASS##_shape = {(N), {SHAPE(false)}};                               \
    static const ScShape RODS##_shape = {(N), {SHAPE(true)}};                                      \
    SC_DEFINE_ALGORITHMS(POINT_MASS, POINT_MASS##_shape);                                          \
    SC_DEFINE_ALGORITHMS(RODS, RODS##_shape);                                                      \
    static const ChainCompiled chain_compiled_shapes[] = {{&POINT_MASS##_shape, &POINT_MASS##_algorithms}, \
                                                          {&RODS##_shape, &RODS##_algorithms}}

typedef struct {
    int n;                             /* joints */
    const ChainJoint *joint;
    int n_parameters;                  /* slots of the body parameters */
    int gravity;                       /* slot of g: gravity points along -up */
    int up;                            /* the base frame's axis that is up */
    const ChainCompiled *compiled;     /* the shapes compiled for the plant; others run sc_any_shape */
    int n_compiled;
} ChainJointList;

/* The chain of the joint list with the body parameters p (by slot), and the algorithms for
 * its shape. */
const ScAlgorithms *chain_build(const ChainJointList *joints, const double *p, SerialChain *chain);

/* A named point: [length, 0, 0] of a link, the end of a pole, reported as its coordinates
 * along the base frame's `along` axis (x_vr) and `up` axis (y_vr). */
typedef struct {
    int link;
    unsigned length_vr;
    unsigned x_vr, y_vr;
} ChainTip;

/* The plant's variable table: Real value references of the model description. */
typedef struct {
    const ChainJointList *joints;
    const unsigned *parameter_vr;      /* of each slot of the body parameters */
    int n;                             /* joints: the states are (q, qd), 2n of them */
    unsigned q_vr, der_vr, tau_vr, energy_vr;
    const ChainTip *tip;
    int n_tips;
    int up, along;                     /* the base frame's axes of the tips' coordinates (y, x) */
    const FmuParameterRule *rules;     /* every parameter of the model but the states' starts */
    size_t n_rules;
    const FmuBodyRule *bodies;         /* the bodies that need mass */
    size_t n_bodies;
} ChainPlant;

/* The table of a plant whose variables have the chain plants' names (docs/new_plant.md): the
 * states q1.., qd1.. and der(q1).., the inputs tau1.., the energy E; and whose model file
 * names its arrays parameter_vr (CHAIN_VR of the body parameters), tips, rules, bodies. */
#define CHAIN_PLANT_TABLE(JOINTS, N_JOINTS, UP, ALONG)                                                   \
    {.joints = &(JOINTS), .parameter_vr = parameter_vr, .n = (N_JOINTS), .q_vr = VR_q1,                 \
     .der_vr = VR_der_q1, .tau_vr = VR_tau1, .energy_vr = VR_E, .tip = tips,                            \
     .n_tips = (int)(sizeof tips / sizeof tips[0]), .up = (UP), .along = (ALONG), .rules = rules,       \
     .n_rules = sizeof rules / sizeof rules[0], .bodies = bodies, .n_bodies = sizeof bodies / sizeof bodies[0]}

typedef struct {
    SerialChain chain;
    SerialChainData data;
    const ScAlgorithms *algorithms;    /* those compiled for the chain's shape */
} ChainWorkspace;

/* Check the parameters (the plant's rules, the states' starts finite, each body with mass),
 * build the chain and check it (see above); on success it replaces w's chain. */
bool chain_plant_apply_parameters(const ChainPlant *plant, ChainWorkspace *w, const double *real,
                                  FmuInstance *log);

/* the messages of the hot path's refusals, naming the states x (and the inputs, of the Real values r) */
void chain_plant_log_not_positive_definite(const ChainPlant *plant, const double *x, FmuInstance *log);
void chain_plant_log_not_finite(const ChainPlant *plant, const double *x, const double *r, FmuInstance *log);

/* ---- the hot path, inlined into the plant's hooks, where `plant` is a constant ---- */

/* dx = (qd, qdd) at x = (q, qd) with the inputs of the Real values r; false, after logging,
 * when M is not positive definite or a result is not finite (dx untouched) */
static inline bool chain_plant_derivatives(const ChainPlant *plant, ChainWorkspace *w, const double *r,
                                           const double *x, double *dx, FmuInstance *log) {
    const int n = plant->n;
    const double *tau = r + plant->tau_vr;
    double qdd[SC_MAX_JOINTS];
    if (!w->algorithms->forward_dynamics(&w->chain, &w->data, x, x + n, tau, qdd)) {
        chain_plant_log_not_positive_definite(plant, x, log);
        return false;
    }
    /* huge but finite states can still overflow: say so, and hand out nothing */
    bool finite = true;
    for (int i = 0; i < n; i++) finite = finite && isfinite(qdd[i]);
    if (!finite) {
        chain_plant_log_not_finite(plant, x, r, log);
        return false;
    }
    for (int i = 0; i < n; i++) {
        dx[i] = x[n + i];
        dx[n + i] = qdd[i];
    }
    return true;
}

/* the derivatives into the variables, with outputs also the energy and the tips; an output
 * that would not be finite refuses them all, keeping the last good values */
static inline bool chain_plant_calculate(const ChainPlant *plant, ChainWorkspace *w, double *r, bool outputs,
                                         FmuInstance *log) {
    const int n = plant->n;
    const double *x = r + plant->q_vr;
    double dx[2 * SC_MAX_JOINTS], tip[CHAIN_MAX_TIPS][3], energy = 0.0;
    if (!chain_plant_derivatives(plant, w, r, x, dx, log)) return false;
    if (outputs) {
        bool finite = true;
        for (int k = 0; k < plant->n_tips; k++) {
            const ChainTip *t = &plant->tip[k];
            const double point[3] = {r[t->length_vr], 0.0, 0.0};
            w->algorithms->point_position(&w->chain, &w->data, t->link, point, tip[k]);
            finite = finite && isfinite(tip[k][plant->along]) && isfinite(tip[k][plant->up]);
        }
        energy = w->algorithms->energy(&w->chain, &w->data, x + n);
        if (!(finite && isfinite(energy))) {
            chain_plant_log_not_finite(plant, x, r, log);
            return false;
        }
    }
    for (int k = 0; k < 2 * n; k++) r[plant->der_vr + k] = dx[k];
    if (outputs) {
        r[plant->energy_vr] = energy;
        for (int k = 0; k < plant->n_tips; k++) {
            r[plant->tip[k].x_vr] = tip[k][plant->along];
            r[plant->tip[k].y_vr] = tip[k][plant->up];
        }
    }
    return true;
}

/* the tangents of the derivatives (and with outputs of the energy and the tips) along seed;
 * w->data holds the kinematics and the factor of M at the current values (chain_plant_calculate) */
static inline void chain_plant_directional_derivative(const ChainPlant *plant, ChainWorkspace *w, const double *r,
                                                      const double *seed, double *tangent, bool outputs) {
    const int n = plant->n;
    const double *qd = r + plant->q_vr + n, *qdd = r + plant->der_vr + n;
    const double *dq = seed + plant->q_vr, *dqd = dq + n, *dtau = seed + plant->tau_vr;
    double dqdd[SC_MAX_JOINTS], position[3], dtip[3];
    w->algorithms->forward_dynamics_tangent(&w->chain, &w->data, qd, qdd, dq, dqd, dtau, dqdd);
    for (int i = 0; i < n; i++) {
        tangent[plant->der_vr + i] = dqd[i];
        tangent[plant->der_vr + n + i] = dqdd[i];
    }
    if (!outputs) return;
    for (int k = 0; k < plant->n_tips; k++) {
        const ChainTip *t = &plant->tip[k];
        const double point[3] = {r[t->length_vr], 0.0, 0.0};
        w->algorithms->point_position_tangent(&w->chain, &w->data, t->link, point, dq, position, dtip);
        tangent[t->x_vr] = dtip[plant->along];
        tangent[t->y_vr] = dtip[plant->up];
    }
    tangent[plant->energy_vr] = w->algorithms->energy_tangent(&w->chain, &w->data, qd, dq, dqd);
}

#endif
