"""When a closed loop counts as caught upright: one named criterion per loop (cartpole_fmu/loops.py
gives each loop its own), which every runner (examples/cosim.py, examples/swingup.py,
examples/double.py), the sweep (cartpole_fmu/sweep_core.py) and the tests use. Every function takes
floats or numpy arrays alike."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

CATCH_ANGLE = 0.02      # rad: |wrap(q2)| below this counts as upright
CATCH_RATE = 0.05       # rad/s: |qd2| below this counts as still


def wrap(angle):
    """An angle (or an array of them) in [-pi, pi): upright is 0 whichever way the pole went round."""
    return (angle + math.pi) % (2 * math.pi) - math.pi


def upright(q2, qd2):
    """|wrap(q2)| < CATCH_ANGLE and |qd2| < CATCH_RATE (elementwise for arrays): the cart-pole's criterion."""
    return (abs(wrap(q2)) < CATCH_ANGLE) & (abs(qd2) < CATCH_RATE)


@dataclass(frozen=True)
class CatchCriterion:
    """A loop is caught from the first sample from which every angle (wrapped) stays within
    angle_limit, and every rate within rate_limit, to the end of the run."""
    name: str                          # what the runners print: "both angles within 0.01 rad"
    angles: tuple[str, ...]            # the plant's angle variables, wrapped before the test
    angle_limit: float                 # rad
    rates: tuple[str, ...] = ()        # the plant's angular rates, when the criterion asks for stillness
    rate_limit: float | None = None    # rad/s
    inclusive: bool = False            # |x| <= limit (True) or |x| < limit (False)

    def variables(self) -> tuple[str, ...]:
        return (*self.angles, *self.rates)

    def held(self, result, prefix: str = "plant.") -> np.ndarray:
        """Per row of a result (a structured array with columns prefix + name): whether the criterion holds."""
        within = np.less_equal if self.inclusive else np.less
        ok = np.ones(len(result), dtype=bool)
        for name in self.angles:
            ok &= within(np.abs(wrap(np.asarray(result[prefix + name], dtype=float))), self.angle_limit)
        for name in self.rates:
            ok &= within(np.abs(np.asarray(result[prefix + name], dtype=float)), self.rate_limit)
        return ok

    def catch_time(self, result, prefix: str = "plant.") -> float | None:
        """The first time from which the criterion holds to the end of the result; None when it
        does not hold at the last row."""
        held = self.held(result, prefix)
        if not held[-1]:
            return None
        outside = np.flatnonzero(~held)
        return float(result["time"][0 if outside.size == 0 else outside[-1] + 1])


# the cart-pole's swing-up and balance (CartPoleLoop): upright and still, as upright() says
CAUGHT_UPRIGHT = CatchCriterion(name=f"|wrap(q2)| < {CATCH_ANGLE} rad and |qd2| < {CATCH_RATE} rad/s",
                                angles=("q2",), angle_limit=CATCH_ANGLE, rates=("qd2",), rate_limit=CATCH_RATE)

# the double pendulum's balance (CartDoublePoleLoop): both angles within 0.01 rad, its requirement's band
BOTH_ANGLES_WITHIN = CatchCriterion(name="both angles within 0.01 rad", angles=("q2", "q3"), angle_limit=0.01,
                                    inclusive=True)
