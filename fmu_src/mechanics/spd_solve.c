#include "spd_solve.h"

#include <math.h>

bool spd_factor(int n, int stride, const double *A, double *L) {
    for (int j = 0; j < n; j++) {
        double d = A[j * stride + j];
        for (int k = 0; k < j; k++) d -= L[j * stride + k] * L[j * stride + k];
        /* `!(d > 0)` also rejects NaN */
        if (!(d > 0.0) || !isfinite(d)) return false;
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

void spd_solve(int n, int stride, const double *L, const double *b, double *x) {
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
