"""What the tests of the outside FMI tools share (tests/test_compliance_checker.py, tests/test_fmusim.py,
tests/test_omsimulator.py): finding each tool, the FMUs and SSPs of dist/ they run, reading the tools'
results, and FMPy's runs of the same FMUs as the reference.

Each tool is found through its environment variable, else on PATH:
    FMU Compliance Checker   CARTPOLE_FMUCHECK      fmuCheck.linux64
    Reference FMUs' fmusim   CARTPOLE_FMUSIM        fmusim
    OMSimulator              CARTPOLE_OMSIMULATOR   OMSIMULATOR (examples/cosim.py's), OMSimulator
A missing tool skips its tests, saying which and how to provide it, except where
CARTPOLE_REQUIRE_TOOLS=1 (scripts/test.sh sets it when it finds the tools and puts them on PATH):
then the tests fail.

The FMUs are whatever dist/ holds: FMI 2.0 in dist/*.fmu, FMI 3.0 in dist/fmi3/*.fmu, each with the
interfaces its model description declares, so an FMU added to the build is covered as it appears
(the loops' container FMUs are tested in tests/test_container.py, see _fmus_in).
Under scripts/test-sanitize.sh (CARTPOLE_DIST=dist/sanitize) the tools run the sanitized FMUs: the
ASan runtime it preloads reaches the tools' processes too, and a report from one fails the run."""

from __future__ import annotations

import csv
import functools
import os
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import scipy.io
from fmpy import read_model_description, simulate_fmu

from cartpole_fmu.loops import LOOPS
from conftest import DIST, _ensure_built

ROOT = Path(__file__).resolve().parents[1]

TOOLS = {
    # tool: (environment variables, executable on PATH, what it is)
    "fmucheck": (("CARTPOLE_FMUCHECK",), "fmuCheck.linux64", "the FMU Compliance Checker"),
    "fmusim": (("CARTPOLE_FMUSIM",), "fmusim", "the Reference FMUs' fmusim"),
    "omsimulator": (("CARTPOLE_OMSIMULATOR", "OMSIMULATOR"), "OMSimulator", "OMSimulator"),
}


def required() -> bool:
    """A missing tool fails instead of skipping (scripts/test.sh sets it when it provides the tools)."""
    return os.environ.get("CARTPOLE_REQUIRE_TOOLS") == "1"


def find_tool(tool: str) -> tuple[str | None, str]:
    """(the tool's executable or None, where it was looked for): the first of its environment
    variables that is set (None when it names no file), else its name on PATH."""
    variables, name, _ = TOOLS[tool]
    for variable in variables:
        explicit = os.environ.get(variable)
        if explicit:
            return (explicit if Path(explicit).is_file() else None), f"{variable}={explicit} names no file"
    return shutil.which(name), (f"set {' or '.join(variables)} to its executable or put {name} on PATH "
                                "(scripts/test.sh puts ../shared/tools/* on PATH when that folder exists)")


def tool(tool_name: str) -> str:
    """The tool's executable, or the test skips (fails when required()) saying what is missing."""
    found, looked = find_tool(tool_name)
    if found is None:
        message = f"{TOOLS[tool_name][2]} not found: {looked}"
        if required():
            pytest.fail(message)
        pytest.skip(message)
    return found


# ---- what dist/ holds --------------------------------------------------------------------------

@dataclass(frozen=True)
class Fmu:
    """One FMU of dist/: its path, FMI version ('2.0' or '3.0') and the interfaces it offers."""
    path: Path
    version: str
    identifier: str
    interfaces: tuple[str, ...]   # of 'me', 'cs'

    @property
    def id(self) -> str:
        return f"fmi{self.version[0]}-{self.identifier}"


def _fmus_in(folder: Path, version: str) -> list[Fmu]:
    """The FMUs this project compiles, in folder. The closed loops' container FMUs (dist/<loop>.fmu,
    tools/container_fmu.py) are not among them: they run fmu-manipulation-toolbox's runtime, which
    logs three messages of its own at every instantiation, so tests/test_container.py runs them in
    the same three tools with that runtime's known messages allowed and nothing else."""
    containers = {f"{loop.name}.fmu" for loop in LOOPS}
    found = []
    for path in sorted(p for p in folder.glob("*.fmu") if p.name not in containers):
        md = read_model_description(str(path), validate=False)
        interfaces = tuple(kind for kind, part in (("me", md.modelExchange), ("cs", md.coSimulation)) if part)
        found.append(Fmu(path, version, path.stem, interfaces))
    return found


@functools.lru_cache(maxsize=None)
def dist_fmus() -> tuple[Fmu, ...]:
    """Every FMU of dist/ (built first when dist/ has none): FMI 2.0, then FMI 3.0."""
    if not any(DIST.glob("*.fmu")):
        _ensure_built()
    return tuple(_fmus_in(DIST, "2.0") + _fmus_in(DIST / "fmi3", "3.0"))


def fmu_cases(versions: tuple[str, ...] = ("2.0", "3.0")) -> list:
    """pytest.param(fmu, interface) for every FMU of those FMI versions and every interface it offers."""
    return [pytest.param(f, kind, id=f"{f.id}-{kind}") for f in dist_fmus() if f.version in versions
            for kind in f.interfaces]


def dist_ssps() -> list[Path]:
    """Every SSP of dist/ as the build ships it."""
    dist_fmus()     # the build, when dist/ is empty
    return sorted(DIST.glob("*.ssp"))


# ---- results -----------------------------------------------------------------------------------

def read_csv(path: Path) -> dict[str, np.ndarray]:
    """A CSV result (a header of names, quoted or not, then rows of numbers) by column name."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header = [h.strip() for h in rows[0]]
    data = np.array([[float(v) for v in row] for row in rows[1:] if row], dtype=float).reshape(-1, len(header))
    return {name: data[:, i] for i, name in enumerate(header)}


def read_mat(path: Path) -> dict[str, np.ndarray]:
    """A MATLAB v4 result in the trajectory layout OMSimulator writes (Aclass 'binTrans': `name` holds
    one variable name per column; dataInfo row 0 names the data matrix, 1 for the parameters' constant
    columns and 2 for the trajectories, row 1 the signed 1-based row in it) by variable name, every
    entry as long as the time axis."""
    mat = scipy.io.loadmat(str(path), chars_as_strings=False)
    names = ["".join(column).rstrip() for column in mat["name"].T]
    info = mat["dataInfo"]
    data2 = mat["data_2"]
    time = data2[0]
    result = {"time": time}
    for i, name in enumerate(names[1:], start=1):
        matrix, row = int(info[0, i]), int(info[1, i])
        values = (mat["data_1"] if matrix == 1 else data2)[abs(row) - 1]
        values = -values if row < 0 else values
        result[name] = np.full(time.shape, values[0]) if matrix == 1 else values
    return result


def at_times(result: dict[str, np.ndarray], times: np.ndarray, what: str) -> dict[str, np.ndarray]:
    """The result's rows at `times` (to 1e-9 s), the last row at each when a time repeats (OMSimulator
    writes a row before and one after each step)."""
    t = result["time"]
    rows = np.searchsorted(t, times + 1e-9, side="right") - 1
    missing = (rows < 0) | (np.abs(t[np.clip(rows, 0, None)] - times) > 1e-9)
    assert not missing.any(), f"{what} has no row at t = {times[missing][:5]}"
    return {name: values[rows] for name, values in result.items()}


def assert_close(result: dict[str, np.ndarray], reference, tolerance: float, what: str) -> float:
    """Every variable of the reference (an FMPy result) that the result has, at the reference's times,
    within `tolerance` (absolute); returns the largest difference."""
    names = [n for n in reference.dtype.names if n != "time" and n in result]
    assert names, f"{what} shares no variable with FMPy's result: {sorted(result)}"
    rows = at_times(result, reference["time"], what)
    worst, where = 0.0, ""
    for name in names:
        difference = np.max(np.abs(rows[name] - reference[name]))
        if difference > worst:
            worst, where = float(difference), name
    assert worst <= tolerance, f"{what}: {where} differs from FMPy's by {worst:.3g} (at most {tolerance:g})"
    return worst


# ---- the reference: FMPy -----------------------------------------------------------------------

REFERENCE_RTOL = 1e-12       # CVODE's relative tolerance, FMPy's and the tool's, for Model Exchange
ME_TOLERANCE = 1e-6          # two CVODEs at 1e-12 each
CS_TOLERANCE = 1e-9          # the same FMU stepping itself through the same communication points
# each FMU alone from its defaults: the double pendulum falls chaotically, and by 3 s FMPy's CVODE
# at 1e-12 is 7e-6 from its run at 1e-14 (qd3); by 2 s 3e-7, which leaves ME_TOLERANCE meaning
STOP_TIME = 2.0
INTERVAL = 0.01


@functools.lru_cache(maxsize=None)
def fmpy_run(path: Path, kind: str, stop_time: float, interval: float):
    """FMPy's run of the FMU from its defaults: Co-Simulation with `interval` s steps, or Model
    Exchange with CVODE at REFERENCE_RTOL, output every `interval` s; every output variable."""
    return simulate_fmu(str(path), fmi_type="CoSimulation" if kind == "cs" else "ModelExchange",
                        start_time=0.0, stop_time=stop_time, output_interval=interval, step_size=interval,
                        solver="CVode", relative_tolerance=REFERENCE_RTOL, record_events=False)
