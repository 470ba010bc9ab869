#include "cartpole_chain.h"

#include <stddef.h>

void cartpole_build_chain(const CartPoleParameters *p, SerialChain *chain) {
    /* 0R1: rotation about x0 by +90 degrees, so the rail y1 is z0 and x1 = x0 is up */
    static const double R01[3][3] = {{1, 0, 0}, {0, 0, -1}, {0, 1, 0}};
    const double gravity[3] = {-p->g, 0.0, 0.0};
    const double tip[3] = {p->l, 0.0, 0.0};
    enum { AXIS_Y = 1, AXIS_Z = 2 };

    sc_init(chain, gravity);
    sc_add_joint(chain, SC_PRISMATIC, AXIS_Y, &R01[0][0], NULL, p->m1, NULL, NULL, p->fp);
    sc_add_joint(chain, SC_REVOLUTE, AXIS_Z, NULL, NULL, p->m2, tip, NULL, p->fa);
}
