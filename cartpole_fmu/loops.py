"""The closed loops this project packages as SSP files (dist/<name>.ssp), described for
cartpole_fmu/ssp_writer.py: build.py packages each of them after the FMUs (config.loops), the runners of
examples/engines/ read them back.

A new loop is one more `Loop` here: its plant and controller (model identifiers of the build's
MODELS), their start values, its step; its SystemStructure.ssd is generated from that and from
the two FMUs (connections by equal names). Both loops here keep their committed, commented .ssd.
"""

from __future__ import annotations

from pathlib import Path

from .ssp_writer import Loop

LOOPS_DIR = Path(__file__).resolve().parents[1] / "fmu_src" / "loops"

# the plant hanging at rest (q2 = pi) under the swing-up and LQR balance controller, 10 ms step
CARTPOLE_LOOP = Loop(name="CartPoleLoop", plant="CartPole", controller="CartPoleController",
                     ssd=LOOPS_DIR / "CartPoleLoop.ssd")

# the double inverted pendulum on a cart under its LQR balance controller, 10 ms step
DOUBLE_POLE_LOOP = Loop(name="CartDoublePoleLoop", plant="CartDoublePole", controller="CartDoublePoleController",
                        ssd=LOOPS_DIR / "CartDoublePoleLoop.ssd")

LOOPS = (CARTPOLE_LOOP, DOUBLE_POLE_LOOP)
