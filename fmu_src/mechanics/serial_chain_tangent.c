/* The directional derivatives of the serial chain's algorithms for any shape: the tangent
 * twins of serial_chain_recursion.h with the shape read at run time. */
#include "serial_chain.h"

#include "serial_chain_recursion.h"

void sc_inverse_dynamics_tangent(const SerialChain *chain, const SerialChainData *data, const double *qd,
                                 const double *qdd, const double *dq, const double *dqd, const double *dqdd,
                                 bool with_gravity, double *tau, double *dtau) {
    ne_inverse_dynamics_tangent(&chain->shape, chain, data, qd, qdd, dq, dqd, dqdd, with_gravity, tau, dtau);
}

void sc_forward_dynamics_tangent(const SerialChain *chain, const SerialChainData *data, const double *qd,
                                 const double *qdd, const double *dq, const double *dqd, const double *dtau,
                                 double *dqdd) {
    ne_forward_dynamics_tangent(&chain->shape, chain, data, qd, qdd, dq, dqd, dtau, dqdd);
}

double sc_energy_tangent(const SerialChain *chain, const SerialChainData *data, const double *qd,
                         const double *dq, const double *dqd) {
    return ne_energy_tangent(&chain->shape, chain, data, qd, dq, dqd);
}

void sc_point_position_tangent(const SerialChain *chain, const SerialChainData *data, int link,
                               const double point[3], const double *dq, double out[3], double tout[3]) {
    ne_point_position_tangent(&chain->shape, data, link, point, dq, out, tout);
}
