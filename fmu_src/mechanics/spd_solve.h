/* Cholesky factorization and solve of a small symmetric positive definite system. */
#ifndef SPD_SOLVE_H
#define SPD_SOLVE_H

#include <stdbool.h>

/* Factor A = L L^T (A given by its lower triangle, row stride `stride`) into L.
 * Returns false when a pivot is not positive and finite. */
bool spd_factor(int n, int stride, const double *A, double *L);

/* Solve L L^T x = b; b and x may alias. */
void spd_solve(int n, int stride, const double *L, const double *b, double *x);

#endif
