/* Flat entry points into the CartDoublePole chain for the ctypes tests (tests/test_double_pole.py),
 * by the shared ones of chain_shim.h. Not part of any FMU. params: m1 m2 m3 m_rod2 m_rod3 l2 l3 g fp
 * fa2 fa3, the order of the model description. */
#include "cartdoublepole_chain.h"
#include "chain_shim.h"

/* params in the slots of CARTDOUBLEPOLE_PARAMETERS, the same order */
static const ScAlgorithms *double_pole(const double *params, SerialChain *chain) {
    return chain_build(&cartdoublepole_joints, params, chain);
}

/* 1: the chain runs cartdoublepole_algorithms (both rods with mass), 2: the point-mass set, 0: sc_any_shape */
EXPORT int shim_cartdoublepole_compiled_shape(const double *params) {
    return shim_compiled_shape(double_pole, params, &cartdoublepole_algorithms,
                               &cartdoublepole_point_mass_algorithms);
}

EXPORT void shim_cartdoublepole_inverse_dynamics(const double *params, const double *q, const double *qd,
                                                 const double *qdd, double *tau) {
    shim_inverse_dynamics(double_pole, params, q, qd, qdd, tau);
}

/* M is row-major 3x3 */
EXPORT int shim_cartdoublepole_forward_dynamics(const double *params, const double *q, const double *qd,
                                                const double *tau, double *M, double *bias, double *qdd,
                                                double *energy, int any_shape) {
    return shim_forward_dynamics(double_pole, params, q, qd, tau, M, bias, qdd, energy, any_shape);
}
