"""What the co-simulation tests of both loops share (tests/test_cosim.py, tests/test_double_loop.py):
a loop run on every engine (FMPy's master with each coupling, and the engine runners of examples/engines/)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from engines import ecos_runner, libcosim_runner  # examples/engines/

ROOT = Path(__file__).resolve().parents[1]


def every_engine(master, ssp: Path, stop_time: float, step: float) -> dict[str, np.ndarray]:
    """The SSP's loop from its start values, stop_time s of `step` s steps, on every engine: the
    FMPy master `master` (of that SSP) with each coupling, libcosim and Ecos."""
    return {
        "fmpy-gauss-seidel": master.run(stop_time, step, coupling="gauss-seidel"),
        "fmpy-jacobi": master.run(stop_time, step, coupling="jacobi"),
        "libcosim": libcosim_runner.run_libcosim(ssp, stop_time, step),
        "ecos": ecos_runner.run_ecos(ssp, stop_time, step),
    }
