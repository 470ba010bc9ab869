"""When the cart-pole counts as caught upright: one criterion for the co-simulation runners
(examples/cosim.py), the sweep (cartpole_fmu/sweep_core.py) and the tests. Every function takes floats
or numpy arrays alike."""

from __future__ import annotations

import math

CATCH_ANGLE = 0.02      # rad: |wrap(q2)| below this counts as upright
CATCH_RATE = 0.05       # rad/s: |qd2| below this counts as still


def wrap(angle):
    """An angle (or an array of them) in [-pi, pi): upright is 0 whichever way the pole went round."""
    return (angle + math.pi) % (2 * math.pi) - math.pi


def upright(q2, qd2):
    """|wrap(q2)| < CATCH_ANGLE and |qd2| < CATCH_RATE (elementwise for arrays)."""
    return (abs(wrap(q2)) < CATCH_ANGLE) & (abs(qd2) < CATCH_RATE)
