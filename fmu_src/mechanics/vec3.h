/* Small 3-vector and 3x3-matrix helpers for the Newton-Euler recursion. */
#ifndef VEC3_H
#define VEC3_H

static inline void v3_cross(const double a[3], const double b[3], double out[3]) {
    double x = a[1] * b[2] - a[2] * b[1];
    double y = a[2] * b[0] - a[0] * b[2];
    double z = a[0] * b[1] - a[1] * b[0];
    out[0] = x; out[1] = y; out[2] = z;
}

/* out = a + b */
static inline void v3_add(const double a[3], const double b[3], double out[3]) {
    out[0] = a[0] + b[0]; out[1] = a[1] + b[1]; out[2] = a[2] + b[2];
}

/* out = s * a */
static inline void v3_scale(double s, const double a[3], double out[3]) {
    out[0] = s * a[0]; out[1] = s * a[1]; out[2] = s * a[2];
}

static inline double v3_dot(const double a[3], const double b[3]) {
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

/* out = R v, R row-major 3x3 */
static inline void m3_mul(const double *R, const double v[3], double out[3]) {
    double x = R[0] * v[0] + R[1] * v[1] + R[2] * v[2];
    double y = R[3] * v[0] + R[4] * v[1] + R[5] * v[2];
    double z = R[6] * v[0] + R[7] * v[1] + R[8] * v[2];
    out[0] = x; out[1] = y; out[2] = z;
}

/* out = R^T v, R row-major 3x3 */
static inline void m3_tmul(const double *R, const double v[3], double out[3]) {
    double x = R[0] * v[0] + R[3] * v[1] + R[6] * v[2];
    double y = R[1] * v[0] + R[4] * v[1] + R[7] * v[2];
    double z = R[2] * v[0] + R[5] * v[1] + R[8] * v[2];
    out[0] = x; out[1] = y; out[2] = z;
}

/* w x (w x r): centripetal term */
static inline void v3_cross2(const double w[3], const double r[3], double out[3]) {
    double t[3];
    v3_cross(w, r, t);
    v3_cross(w, t, out);
}

#endif
