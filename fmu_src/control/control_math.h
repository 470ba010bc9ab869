/* The small numerical helpers of the controllers' laws and models, once. */
#ifndef CONTROL_MATH_H
#define CONTROL_MATH_H

#include <math.h>

#define CONTROL_PI 3.14159265358979323846

/* Measured states beyond this magnitude are treated as this magnitude: far outside any
 * physical motion of the plants, and small enough that no term of a law overflows, so the
 * force stays defined (and saturated) for every finite input. */
#define CONTROL_INPUT_LIMIT 1e6

/* An angle wrapped into (-pi, pi]. */
static inline double wrap_angle(double angle) {
    double a = fmod(angle + CONTROL_PI, 2.0 * CONTROL_PI);
    if (a <= 0.0) a += 2.0 * CONTROL_PI;
    return a - CONTROL_PI;
}

/* x limited to [-limit, limit]. */
static inline double clamp(double x, double limit) { return x > limit ? limit : x < -limit ? -limit : x; }

/* A measured state limited to +-CONTROL_INPUT_LIMIT. */
static inline double saturate_input(double x) { return clamp(x, CONTROL_INPUT_LIMIT); }

#endif
