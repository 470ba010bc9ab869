"""What the co-simulation tests of both loops share (tests/test_cosim.py, tests/test_double_loop.py):
a loop run on every engine (FMPy's master with each coupling, and the engine runners of
examples/engines/), and each loop's fixtures (its SSP, its master, its runs on every engine)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import cosim  # examples/cosim.py
from cartpole_fmu import ssp_writer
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


def declare_loop(namespace: dict, loop, dist: Path, fmus: tuple[str, str], ssp: str, master: str, runs: str,
                 stop_time: float, step: float) -> None:
    """Define in `namespace` (a test module's globals()) the session fixtures of one closed loop:
    `ssp`, dist/<loop>.ssp packed afresh from the FMUs of the fixtures `fmus` (built if missing) and
    the loop's committed .ssd; `master`, one FMPy master for the session (every run resets the same
    two instances); `runs`, the SSP's loop from its start values, stop_time s of `step` s steps, on
    every engine (every_engine)."""

    @pytest.fixture(scope="session", name=ssp)
    def ssp_fixture(request) -> Path:
        for fmu in fmus:
            request.getfixturevalue(fmu)
        return ssp_writer.build_ssp(loop, dist)

    @pytest.fixture(scope="session", name=master)
    def master_fixture(request):
        with cosim.FmpyMaster(request.getfixturevalue(ssp)) as m:
            yield m

    @pytest.fixture(scope="session", name=runs)
    def runs_fixture(request) -> dict[str, np.ndarray]:
        return every_engine(request.getfixturevalue(master), request.getfixturevalue(ssp), stop_time, step)

    namespace.update({ssp: ssp_fixture, master: master_fixture, runs: runs_fixture})
