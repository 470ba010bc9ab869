"""What the co-simulation tests of both loops share (tests/test_cosim.py, tests/test_double_loop.py):
examples/, its engine runners (examples/cosim/) and tools/ on the path, and a loop run on every engine."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "examples"))
sys.path.insert(0, str(ROOT / "examples" / "cosim"))
sys.path.insert(0, str(ROOT / "tools"))
import ecos_runner  # noqa: E402  examples/cosim/ecos_runner.py
import libcosim_runner  # noqa: E402  examples/cosim/libcosim_runner.py


def every_engine(master, ssp: Path, stop_time: float, step: float) -> dict[str, np.ndarray]:
    """The SSP's loop from its start values, stop_time s of `step` s steps, on every engine: the
    FMPy master `master` (of that SSP) with each coupling, libcosim and Ecos."""
    return {
        "fmpy-gauss-seidel": master.run(stop_time, step, coupling="gauss-seidel"),
        "fmpy-jacobi": master.run(stop_time, step, coupling="jacobi"),
        "libcosim": libcosim_runner.run_libcosim(ssp, stop_time, step),
        "ecos": ecos_runner.run_ecos(ssp, stop_time, step),
    }
