/* A chain plant's chain from its joint list (chain_plant.h); on its own, without the FMU
 * framework, so that the tests' and the benchmark's builds can link it. */
#include "chain_plant.h"

#include "rod_body.h"

const ScAlgorithms *chain_build(const ChainJointList *joints, const double *p, SerialChain *chain) {
    double gravity[3] = {0.0, 0.0, 0.0};
    gravity[joints->up] = -p[joints->gravity];
    sc_init(chain, gravity);
    for (int i = 0; i < joints->n; i++) {
        const ChainJoint *J = &joints->joint[i];
        const double offset[3] = {J->offset == CHAIN_NONE ? 0.0 : p[J->offset], 0.0, 0.0};
        double mass = p[J->mass], com[3], inertia[9];
        const bool pole = J->length != CHAIN_NONE;
        /* a pole as one rigid body; with rod_mass = 0 exactly the point mass at its end */
        const double rod_mass = J->rod_mass == CHAIN_NONE ? 0.0 : p[J->rod_mass];
        if (pole) rod_body(p[J->mass], rod_mass, p[J->length], &mass, com, inertia);
        sc_add_joint(chain, J->type, J->axis, J->R0, offset, mass, pole ? com : NULL, pole ? inertia : NULL,
                     p[J->damping]);
    }
    for (int k = 0; k < joints->n_compiled; k++)
        if (sc_same_shape(&chain->shape, joints->compiled[k].shape)) return joints->compiled[k].algorithms;
    /* only for parameters the FMU refuses (a pole of length 0 puts its mass on the hinge):
     * every valid set has a compiled shape (tests/test_mechanics.py, tests/test_rod.py) */
    return &sc_any_shape;
}
