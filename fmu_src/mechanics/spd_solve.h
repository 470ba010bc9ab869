/* Cholesky factorization and solve of a small symmetric positive definite system.
 * Inline, so that a caller with a constant n (a chain of known shape) gets the
 * spelled-out code without the branches and loops.
 *
 * spd_factor: A = L L^T (A given by its lower triangle, row stride `stride`) into L;
 *             false when a pivot is not positive and finite.
 * spd_solve:  L L^T x = b; b and x may alias. */
#ifndef SPD_SOLVE_H
#define SPD_SOLVE_H

#include <float.h>
#include <math.h>
#include <stdbool.h>

/* a pivot must be positive and finite; `!(d > 0)` also rejects NaN */
static inline bool spd_pivot_ok(double d) { return d > 0.0 && d <= DBL_MAX; }

static inline bool spd_factor(int n, int stride, const double *A, double *L) {
    if (n == 2) {
        /* the two-joint chains of this project, spelled out: the loops cost more than the arithmetic */
        const double d0 = A[0];
        if (!spd_pivot_ok(d0)) return false;
        const double l00 = sqrt(d0), l10 = A[stride] / l00;
        const double d1 = A[stride + 1] - l10 * l10;
        if (!spd_pivot_ok(d1)) return false;
        L[0] = l00;
        L[stride] = l10;
        L[stride + 1] = sqrt(d1);
        return true;
    }
    for (int j = 0; j < n; j++) {
        double d = A[j * stride + j];
        for (int k = 0; k < j; k++) d -= L[j * stride + k] * L[j * stride + k];
        if (!spd_pivot_ok(d)) return false;
        double ljj = sqrt(d);
        L[j * stride + j] = ljj;
        for (int i = j + 1; i < n; i++) {
            double s = A[i * stride + j];
            for (int k = 0; k < j; k++) s -= L[i * stride + k] * L[j * stride + k];
            L[i * stride + j] = s / ljj;
        }
    }
    return true;
}

static inline void spd_solve(int n, int stride, const double *L, const double *b, double *x) {
    if (n == 2) {
        const double y0 = b[0] / L[0], y1 = (b[1] - L[stride] * y0) / L[stride + 1];
        x[1] = y1 / L[stride + 1];
        x[0] = (y0 - L[stride] * x[1]) / L[0];
        return;
    }
    /* forward substitution: L y = b */
    for (int i = 0; i < n; i++) {
        double s = b[i];
        for (int k = 0; k < i; k++) s -= L[i * stride + k] * x[k];
        x[i] = s / L[i * stride + i];
    }
    /* back substitution: L^T x = y */
    for (int i = n - 1; i >= 0; i--) {
        double s = x[i];
        for (int k = i + 1; k < n; k++) s -= L[k * stride + i] * x[k];
        x[i] = s / L[i * stride + i];
    }
}

#endif
