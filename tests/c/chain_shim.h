/* The ctypes entry points every model's shim exports (tests/c/<model>_shim.c), once, for any
 * chain: each takes the model's builder, which fills a SerialChain from the flat parameter array
 * and returns the algorithms the FMU runs for it. Not part of any FMU. */
#ifndef CHAIN_SHIM_H
#define CHAIN_SHIM_H

#include "serial_chain.h"

#define EXPORT __attribute__((visibility("default")))

typedef const ScAlgorithms *(*ShimBuildChain)(const double *params, SerialChain *chain);

/* 1 when the chain of these parameters runs `first`, 2 when `second`, 0 otherwise (sc_any_shape) */
static inline int shim_compiled_shape(ShimBuildChain build, const double *params, const ScAlgorithms *first,
                                      const ScAlgorithms *second) {
    SerialChain chain;
    const ScAlgorithms *algorithms = build(params, &chain);
    return algorithms == first ? 1 : algorithms == second ? 2 : 0;
}

static inline void shim_inverse_dynamics(ShimBuildChain build, const double *params, const double *q,
                                         const double *qd, const double *qdd, double *tau) {
    SerialChain chain;
    SerialChainData data;
    build(params, &chain);
    sc_inverse_dynamics(&chain, &data, q, qd, qdd, tau);
}

/* M (row-major n x n), bias = C + f, qdd = M^-1 (tau - bias) and the energy, by the algorithms the
 * FMU uses for these parameters, or with any_shape by sc_any_shape; returns 0 when M is not SPD */
static inline int shim_forward_dynamics(ShimBuildChain build, const double *params, const double *q,
                                        const double *qd, const double *tau, double *M, double *bias,
                                        double *qdd, double *energy, int any_shape) {
    SerialChain chain;
    SerialChainData data;
    const ScAlgorithms *for_its_shape = build(params, &chain);
    const ScAlgorithms *algorithms = any_shape ? &sc_any_shape : for_its_shape;
    if (!algorithms->forward_dynamics(&chain, &data, q, qd, tau, qdd)) return 0;
    const int n = chain.shape.n;
    for (int i = 0; i < n; i++) {
        bias[i] = data.bias[i];
        for (int j = 0; j < n; j++) M[n * i + j] = data.M[i][j];
    }
    *energy = algorithms->energy(&chain, &data, qd);
    return 1;
}

#endif
