/* Flat entry points into the CartDoublePole chain for the ctypes tests (tests/test_double_pole.py).
 * Not part of any FMU. params: m1 m2 m3 m_rod2 m_rod3 l2 l3 g fp fa2 fa3, the order of the
 * model description. */
#include "cartdoublepole_chain.h"
#include "serial_chain.h"

#define EXPORT __attribute__((visibility("default")))

static const ScAlgorithms *double_pole(const double *r, SerialChain *chain) {
    const CartDoublePoleParameters p = {.m1 = r[0], .m2 = r[1], .m3 = r[2], .m_rod2 = r[3], .m_rod3 = r[4],
                                        .l2 = r[5], .l3 = r[6], .g = r[7], .fp = r[8], .fa2 = r[9], .fa3 = r[10]};
    return cartdoublepole_build_chain(&p, chain);
}

/* 1: the chain runs cartdoublepole_algorithms (both rods with mass), 2: the point-mass set, 0: sc_any_shape */
EXPORT int shim_cartdoublepole_compiled_shape(const double *params) {
    SerialChain chain;
    const ScAlgorithms *algorithms = double_pole(params, &chain);
    return algorithms == &cartdoublepole_algorithms ? 1 : algorithms == &cartdoublepole_point_mass_algorithms ? 2 : 0;
}

EXPORT void shim_cartdoublepole_inverse_dynamics(const double *params, const double *q, const double *qd,
                                                 const double *qdd, double *tau) {
    SerialChain chain;
    SerialChainData data;
    double_pole(params, &chain);
    sc_inverse_dynamics(&chain, &data, q, qd, qdd, tau);
}

/* M (row-major 3x3), bias = C + f, qdd = M^-1 (tau - bias) and the energy, by the algorithms the
 * FMU uses for these parameters, or with any_shape by sc_any_shape; returns 0 when M is not SPD */
EXPORT int shim_cartdoublepole_forward_dynamics(const double *params, const double *q, const double *qd,
                                                const double *tau, double *M, double *bias, double *qdd,
                                                double *energy, int any_shape) {
    SerialChain chain;
    SerialChainData data;
    const ScAlgorithms *for_its_shape = double_pole(params, &chain);
    const ScAlgorithms *algorithms = any_shape ? &sc_any_shape : for_its_shape;
    if (!algorithms->forward_dynamics(&chain, &data, q, qd, tau, qdd)) return 0;
    for (int i = 0; i < 3; i++) {
        bias[i] = data.bias[i];
        for (int j = 0; j < 3; j++) M[3 * i + j] = data.M[i][j];
    }
    *energy = algorithms->energy(&chain, &data, qd);
    return 1;
}
