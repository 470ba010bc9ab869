/* A pole as one rigid body of a serial chain: a uniform rod along x of its link frame, from
 * the joint (the link origin) to [l, 0, 0], and a point mass at that end. The inertial data
 * sc_add_joint takes for it: mass, centre of mass and rotational inertia about that centre. */
#ifndef ROD_BODY_H
#define ROD_BODY_H

/* m_end: the point mass at the end, m_rod: the rod's mass (their sum > 0), l: the rod's length.
 * Mass mp = m_end + m_rod; centre of mass c = l - (m_rod l/2)/mp along x; inertia about it by
 * the parallel-axis theorem,
 *   m_end (l - c)^2 + m_rod (l^2/12 + (c - l/2)^2) = m_rod l^2 (1/12 + m_end/(4 mp)),
 * across the rod (y, z) and none about its own axis x; written so that m_rod = 0 gives
 * exactly c = l and no inertia: a point mass, bit for bit. inertia is row-major 3x3. */
static inline void rod_body(double m_end, double m_rod, double l, double *mass, double com[3], double inertia[9]) {
    const double mp = m_end + m_rod;
    const double I_com = m_rod * l * l * (1.0 / 12.0 + 0.25 * m_end / mp);
    *mass = mp;
    com[0] = l - 0.5 * l * m_rod / mp;
    com[1] = com[2] = 0.0;
    for (int k = 0; k < 9; k++) inertia[k] = 0.0;
    inertia[4] = inertia[8] = I_com;
}

/* The same pole about its joint, as the point masses at its end that have its first moment
 * and its inertia there: first moment (m_end + m_rod/2) l = rod_moment_mass * l, inertia
 * (m_end + m_rod/3) l^2 = rod_inertia_mass * l * l; m_rod = 0 gives m_end bit for bit. */
static inline double rod_moment_mass(double m_end, double m_rod) { return m_end + 0.5 * m_rod; }
static inline double rod_inertia_mass(double m_end, double m_rod) { return m_end + m_rod / 3.0; }

#endif
