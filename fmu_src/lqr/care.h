/* Continuous-time algebraic Riccati equation for a single-input LQR:
 *     A'P + PA - P B B' P / r + Q = 0,   K = B' P / r,
 * solved with the matrix sign function of the Hamiltonian (Newton iteration with
 * determinant scaling), which needs nothing but small dense inverses. Shared by the
 * controllers of the cart-pole (4 states) and of the double pendulum on a cart (6 states). */
#ifndef CARE_H
#define CARE_H

#include <stdbool.h>

#define CARE_MAX_N 6   /* the largest state dimension; sizes the stack arrays only */

/* A: n x n row-major, B: n, Q: n x n (symmetric, >= 0), r > 0. Writes P (n x n) and
 * K (n). Returns false when the iteration fails (no stabilizing solution). */
bool care_solve(int n, const double *A, const double *B, const double *Q, double r, double *P, double *K);

#endif
