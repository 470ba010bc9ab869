#include "care.h"

#include <math.h>
#include <string.h>

#define H_MAX (2 * CARE_MAX_N)
#define MAX_ITERATIONS 100

/* In-place inverse of the m x m matrix X (stride H_MAX) by Gauss-Jordan with partial
 * pivoting; *det receives its determinant. False when singular. */
static bool invert(int m, double X[H_MAX][H_MAX], double *det) {
    double inv[H_MAX][H_MAX];
    memset(inv, 0, sizeof inv);
    for (int i = 0; i < m; i++) inv[i][i] = 1.0;
    *det = 1.0;
    for (int c = 0; c < m; c++) {
        int p = c;
        for (int r = c + 1; r < m; r++)
            if (fabs(X[r][c]) > fabs(X[p][c])) p = r;
        if (!(fabs(X[p][c]) > 0.0) || !isfinite(X[p][c])) return false;
        if (p != c) {
            for (int k = 0; k < m; k++) {
                double t = X[c][k]; X[c][k] = X[p][k]; X[p][k] = t;
                t = inv[c][k]; inv[c][k] = inv[p][k]; inv[p][k] = t;
            }
            *det = -*det;
        }
        const double d = X[c][c];
        *det *= d;
        for (int k = 0; k < m; k++) { X[c][k] /= d; inv[c][k] /= d; }
        for (int r = 0; r < m; r++) {
            if (r == c || X[r][c] == 0.0) continue;
            const double f = X[r][c];
            for (int k = 0; k < m; k++) { X[r][k] -= f * X[c][k]; inv[r][k] -= f * inv[c][k]; }
        }
    }
    memcpy(X, inv, sizeof inv);
    return true;
}

bool care_solve(int n, const double *A, const double *B, const double *Q, double r, double *P, double *K) {
    if (n < 1 || n > CARE_MAX_N || !(r > 0.0)) return false;
    const int m = 2 * n;
    double Z[H_MAX][H_MAX] = {{0}};

    /* Hamiltonian H = [A, -B B'/r; -Q, -A'] */
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) {
            Z[i][j] = A[i * n + j];
            Z[i][n + j] = -B[i] * B[j] / r;
            Z[n + i][j] = -Q[i * n + j];
            Z[n + i][n + j] = -A[j * n + i];
        }

    /* sign(H) by the scaled Newton iteration Z <- (c Z + (c Z)^-1) / 2 */
    bool converged = false;
    for (int it = 0; it < MAX_ITERATIONS && !converged; it++) {
        double Zi[H_MAX][H_MAX], det;
        memcpy(Zi, Z, sizeof Z);
        if (!invert(m, Zi, &det)) return false;
        const double c = pow(fabs(det), -1.0 / m);
        double change = 0.0, size = 0.0;
        for (int i = 0; i < m; i++)
            for (int j = 0; j < m; j++) {
                const double next = 0.5 * (c * Z[i][j] + Zi[i][j] / c);
                change += fabs(next - Z[i][j]);
                size += fabs(next);
                Z[i][j] = next;
            }
        converged = change <= 1e-13 * size;
    }
    if (!converged) return false;

    /* the stable subspace [I; P] solves [W12; W22 + I] P = -[W11 + I; W21]:
     * least squares through the normal equations */
    double N[H_MAX][CARE_MAX_N], R[H_MAX][CARE_MAX_N];
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) {
            N[i][j] = Z[i][n + j];
            N[n + i][j] = Z[n + i][n + j] + (i == j);
            R[i][j] = -(Z[i][j] + (i == j));
            R[n + i][j] = -Z[n + i][j];
        }
    double NtN[H_MAX][H_MAX] = {{0}}, NtR[CARE_MAX_N][CARE_MAX_N] = {{0}}, det;
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++)
            for (int k = 0; k < m; k++) {
                NtN[i][j] += N[k][i] * N[k][j];
                NtR[i][j] += N[k][i] * R[k][j];
            }
    if (!invert(n, NtN, &det)) return false;
    for (int i = 0; i < n; i++)
        for (int j = 0; j < n; j++) {
            double s = 0.0;
            for (int k = 0; k < n; k++) s += NtN[i][k] * NtR[k][j];
            P[i * n + j] = s;
        }
    /* symmetrize against rounding, then K = B'P / r */
    for (int i = 0; i < n; i++)
        for (int j = i + 1; j < n; j++) {
            const double s = 0.5 * (P[i * n + j] + P[j * n + i]);
            P[i * n + j] = P[j * n + i] = s;
        }
    for (int j = 0; j < n; j++) {
        double s = 0.0;
        for (int i = 0; i < n; i++) s += B[i] * P[i * n + j];
        K[j] = s / r;
        if (!isfinite(K[j])) return false;
    }
    return true;
}
