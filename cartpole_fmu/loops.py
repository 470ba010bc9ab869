"""The closed loops this project packages as SSP files (dist/<name>.ssp), described for
cartpole_fmu/ssp_writer.py: build.py packages each of them after the FMUs (config.loops), the runners of
examples/engines/ read them back.

A new loop is one more `Loop` here: its plant and controller (model identifiers of the build's
MODELS), their start values, its step; its SystemStructure.ssd is generated from that and from
the two FMUs (connections by equal names). Both loops here keep their committed, commented .ssd.
Each loop names when it counts as caught (`catch`, a cartpole_fmu/upright.py CatchCriterion): every
runner and test reads it from here.
"""

from __future__ import annotations

from pathlib import Path

from .ssp_writer import Loop
from .upright import BOTH_ANGLES_WITHIN, CAUGHT_UPRIGHT, CatchCriterion

LOOPS_DIR = Path(__file__).resolve().parents[1] / "fmu_src" / "loops"

# the plant hanging at rest (q2 = pi) under the swing-up and LQR balance controller, 10 ms step
CARTPOLE_LOOP = Loop(name="CartPoleLoop", plant="CartPole", controller="CartPoleController",
                     ssd=LOOPS_DIR / "CartPoleLoop.ssd", catch=CAUGHT_UPRIGHT)

# the double inverted pendulum on a cart under its LQR balance controller, 10 ms step
DOUBLE_POLE_LOOP = Loop(name="CartDoublePoleLoop", plant="CartDoublePole", controller="CartDoublePoleController",
                        ssd=LOOPS_DIR / "CartDoublePoleLoop.ssd", catch=BOTH_ANGLES_WITHIN)

LOOPS = (CARTPOLE_LOOP, DOUBLE_POLE_LOOP)


def loop_named(name: str) -> Loop:
    """The loop whose system (and archive) is `name`: "CartPoleLoop", "CartDoublePoleLoop"."""
    for loop in LOOPS:
        if loop.name == name:
            return loop
    raise KeyError(f"no loop {name!r} (loops: {', '.join(loop.name for loop in LOOPS)})")


def loop_of_plant(plant: str) -> Loop:
    """The loop whose plant is the model `plant`."""
    for loop in LOOPS:
        if loop.plant == plant:
            return loop
    raise KeyError(f"no loop with plant {plant!r}")


def criterion_for(columns, prefix: str = "plant.") -> CatchCriterion:
    """The catch criterion of the loop a result's columns come from: of the loops whose criterion's
    variables are all among the columns, the one with the most angles (a result with q3 is the
    double pendulum's; the cart-pole's criterion reads q2 and qd2, which both plants have)."""
    names = set(columns)
    fits = [loop.catch for loop in LOOPS if all(prefix + v in names for v in loop.catch.variables())]
    if not fits:
        raise KeyError(f"no loop's catch criterion fits the columns {sorted(names)}")
    return max(fits, key=lambda c: (len(c.angles), len(c.variables())))
