/* Recursive Newton-Euler dynamics of a serial chain of prismatic and revolute joints.
 *
 * The chain is described by a read-only SerialChain (joint types, axes, fixed
 * transforms, inertial data, damping, gravity) and every algorithm writes into a
 * separate SerialChainData workspace, so one description can serve several
 * threads, each with its own workspace. Nothing here allocates.
 *
 * Frames: link i's frame is its parent's frame moved by the fixed transform
 * (R0[i], p0[i]) and then by the joint motion: a rotation of q[i] about, or a
 * translation of q[i] along, the unit axis e_axis[i] of the link frame. Link 0's
 * parent is the base. All vectors are expressed in the frame of the link they
 * belong to. The joint generalized force includes viscous damping: damping[i]*qd[i].
 */
#ifndef SERIAL_CHAIN_H
#define SERIAL_CHAIN_H

#include <stdbool.h>

#define SC_MAX_JOINTS 8

typedef enum { SC_PRISMATIC = 0, SC_REVOLUTE = 1 } ScJointType;

/* What the algorithms branch on, joint by joint: the joint's type and axis and which of its
 * link's fixed data are there at all (a flag that is false means that datum is exactly zero,
 * or the identity, so its terms vanish). sc_add_joint derives it from the numbers; a model
 * whose shape is fixed writes it as a constant (SC_JOINT_SHAPE) and gets code compiled for
 * it, in which every branch on it folds away (SC_DEFINE_ALGORITHMS, serial_chain_recursion.h). */
typedef struct {
    ScJointType type;
    int axis;                                /* 0, 1, 2: x, y, z of the link frame */
    bool rotated;                            /* a fixed rotation R0 other than the identity */
    bool offset;                             /* a fixed offset p0 other than zero */
    bool com_offset;                         /* the centre of mass is off the link origin */
    bool inertia;                            /* rotational inertia about the com: not a point mass */
} ScJointShape;

/* A joint's shape as a constant initializer: SC_JOINT_SHAPE(SC_REVOLUTE, 2, .com_offset = true). */
#define SC_JOINT_SHAPE(TYPE, AXIS, ...) {.type = (TYPE), .axis = (AXIS), __VA_ARGS__}

typedef struct {
    int n;                                   /* number of joints = number of links */
    ScJointShape joint[SC_MAX_JOINTS];
} ScShape;

typedef struct {
    ScShape shape;
    double R0[SC_MAX_JOINTS][3][3];          /* fixed rotation: parent frame <- joint frame */
    double p0[SC_MAX_JOINTS][3];             /* fixed offset of the joint frame, in the parent frame */
    double mass[SC_MAX_JOINTS];
    double com[SC_MAX_JOINTS][3];            /* centre of mass, in the link frame */
    double inertia[SC_MAX_JOINTS][3][3];     /* rotational inertia about the com, link frame */
    double damping[SC_MAX_JOINTS];           /* viscous friction coefficient of each joint */
    double gravity[3];                       /* gravitational acceleration, base frame */
    double base_acc[3];                      /* -gravity: the base's acceleration in Newton-Euler */
} SerialChain;

/* The per-link quantities of one Newton-Euler pass, each in its own link's frame. */
typedef struct {
    double w[SC_MAX_JOINTS][3];              /* angular velocity */
    double dw[SC_MAX_JOINTS][3];             /* angular acceleration */
    double a[SC_MAX_JOINTS][3];              /* linear acceleration of the link origin */
    double f[SC_MAX_JOINTS][3];              /* force exerted on link i by its parent */
    double nm[SC_MAX_JOINTS][3];             /* moment exerted on link i by its parent, about its origin */
} ScLinks;

typedef struct {
    /* kinematics at the current q, written by sc_kinematics */
    double R[SC_MAX_JOINTS][3][3];           /* parent frame <- link frame */
    double cq[SC_MAX_JOINTS], sq[SC_MAX_JOINTS]; /* cos q, sin q of the revolute joints */
    double p[SC_MAX_JOINTS][3];              /* link origin in the parent frame */
    ScLinks links;                           /* of the last inverse dynamics or bias (also forward dynamics's) */
    /* results of sc_forward_dynamics */
    double M[SC_MAX_JOINTS][SC_MAX_JOINTS];  /* joint-space inertia matrix (lower triangle filled, mirrored) */
    double bias[SC_MAX_JOINTS];              /* C(q, qd) + damping*qd: ID with qdd = 0 */
    double L[SC_MAX_JOINTS][SC_MAX_JOINTS];  /* Cholesky factor of M */
} SerialChainData;

/* Initialize an empty chain with zero gravity; joints are then added with sc_add_joint. */
void sc_init(SerialChain *chain, const double gravity[3]);

/* Append a joint and its link. R0 and inertia are row-major 3x3. R0 may be NULL (identity), p0 and com may be NULL (zero),
 * inertia may be NULL (point mass). Returns the joint index or -1 when the chain is full
 * or the axis is not 0, 1 or 2. */
int sc_add_joint(SerialChain *chain, ScJointType type, int axis, const double *R0,
                 const double p0[3], double mass, const double com[3],
                 const double *inertia, double damping);

/* The algorithms whose work depends on the chain's shape, as one set: sc_any_shape serves
 * every chain; a set compiled for one constant shape (SC_DEFINE_ALGORITHMS, in
 * serial_chain_recursion.h) gives the same numbers without the branches on the shape.
 * Each member is the sc_ function of the same name (declared below, with its contract). */
typedef struct {
    void (*inverse_dynamics)(const SerialChain *chain, SerialChainData *data, const double *q, const double *qd,
                             const double *qdd, double *tau);
    bool (*forward_dynamics)(const SerialChain *chain, SerialChainData *data, const double *q, const double *qd,
                             const double *tau, double *qdd);
    void (*point_position)(const SerialChain *chain, const SerialChainData *data, int link, const double point[3],
                           double out[3]);
    double (*energy)(const SerialChain *chain, const SerialChainData *data, const double *qd);
    /* their directional derivatives */
    void (*inverse_dynamics_tangent)(const SerialChain *chain, const SerialChainData *data, const double *qd,
                                     const double *qdd, const double *dq, const double *dqd, const double *dqdd,
                                     bool with_gravity, double *tau, double *dtau);
    void (*forward_dynamics_tangent)(const SerialChain *chain, const SerialChainData *data, const double *qd,
                                     const double *qdd, const double *dq, const double *dqd, const double *dtau,
                                     double *dqdd);
    void (*point_position_tangent)(const SerialChain *chain, const SerialChainData *data, int link,
                                   const double point[3], const double *dq, double out[3], double tout[3]);
    double (*energy_tangent)(const SerialChain *chain, const SerialChainData *data, const double *qd,
                             const double *dq, const double *dqd);
} ScAlgorithms;

/* the sc_ functions below: every shape */
extern const ScAlgorithms sc_any_shape;

/* Whether two chains have the same shape (see ScShape). */
bool sc_same_shape(const ScShape *a, const ScShape *b);

/* Joint transforms at configuration q into data->R, data->p. */
void sc_kinematics(const SerialChain *chain, SerialChainData *data, const double *q);

/* Inverse dynamics: tau = M(q) qdd + C(q, qd) + damping*qd, gravity included; the joint
 * transforms at q into data->R, data->p, the per-link quantities into data->links. */
void sc_inverse_dynamics(const SerialChain *chain, SerialChainData *data, const double *q,
                         const double *qd, const double *qdd, double *tau);

/* Joint-space inertia matrix M(q) into data->M, column j being ID(q, 0, e_j) without
 * gravity and damping. Needs sc_kinematics. */
void sc_mass_matrix(const SerialChain *chain, SerialChainData *data);

/* Bias vector C(q, qd) + damping*qd = ID(q, qd, 0) into data->bias, the pass's per-link
 * quantities into data->links. Needs sc_kinematics. */
void sc_bias(const SerialChain *chain, SerialChainData *data, const double *qd);

/* Forward dynamics qdd = M^-1 (tau - bias). Returns false (and leaves qdd untouched)
 * when M is not numerically positive definite. */
bool sc_forward_dynamics(const SerialChain *chain, SerialChainData *data, const double *q,
                         const double *qd, const double *tau, double *qdd);

/* Kinetic plus potential energy, with the potential zero at the base origin.
 * Uses data->M, so call it after sc_forward_dynamics or sc_mass_matrix at the same q. */
double sc_energy(const SerialChain *chain, const SerialChainData *data, const double *qd);

/* Position of a point given in link i's frame, expressed in the base frame.
 * Needs sc_kinematics. */
void sc_point_position(const SerialChain *chain, const SerialChainData *data, int link,
                       const double point[3], double out[3]);

/* ---- derivatives (serial_chain_tangent.c); all need sc_kinematics at q ---- */

/* Inverse dynamics and its directional derivative along (dq, dqd, dqdd):
 * tau = ID(q, qd, qdd), dtau = dID, damping included. Without gravity when with_gravity is false. */
void sc_inverse_dynamics_tangent(const SerialChain *chain, const SerialChainData *data, const double *qd,
                                 const double *qdd, const double *dq, const double *dqd, const double *dqdd,
                                 bool with_gravity, double *tau, double *dtau);

/* Directional derivative of forward dynamics: dqdd for (dq, dqd, dtau), at the q, qd
 * and result qdd of the last sc_forward_dynamics (whose factor of M it uses). */
void sc_forward_dynamics_tangent(const SerialChain *chain, const SerialChainData *data, const double *qd,
                                 const double *qdd, const double *dq, const double *dqd, const double *dtau,
                                 double *dqdd);

/* Directional derivative of sc_energy along (dq, dqd); needs data->M at q. */
double sc_energy_tangent(const SerialChain *chain, const SerialChainData *data, const double *qd,
                         const double *dq, const double *dqd);

/* sc_point_position and its directional derivative along dq. */
void sc_point_position_tangent(const SerialChain *chain, const SerialChainData *data, int link,
                               const double point[3], const double *dq, double out[3], double tout[3]);

#endif
