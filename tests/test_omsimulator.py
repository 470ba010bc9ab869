"""OMSimulator (OpenModelica's SSP and FMI importer) on what dist/ ships: each SSP's closed loop
against the FMPy Gauss-Seidel master of examples/cosim.py (the same catch time and max |q1|, read
from OMSimulator's .mat result in full doubles), and each FMU alone in Model Exchange (OMSimulator's
CVODE at rtol 1e-12) and Co-Simulation (10 ms steps) against FMPy's run of it, without a warning or
an error from OMSimulator. OMSimulator is found as tests/outside_tools.py says.

On the command line OMSimulator simulates 1 s unless --stopTime says otherwise (the SSD's
DefaultExperiment does not count there), and it hands its relative tolerance (1e-4 unless
--tolerance says otherwise) to each FMI 2.0 FMU's fmi2SetupExperiment, which the plants'
Co-Simulation integrator then uses in place of its rtol parameter (1e-12), as FMI 2.0 says it
should: every run here passes the plants' own 1e-12, which FMPy, passing no tolerance, leaves them."""

from __future__ import annotations

import math
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

import outside_tools as tools
import cosim  # examples/cosim.py
from cartpole_fmu.ssp import load_ssp

LOOP_RTOL = 1e-12           # the plants' default rtol


def half_unit_of_12th_digit(value: float) -> float:
    """Within this of `value` is equal to the 12 significant digits OMSimulator's CSV prints."""
    return 0.5 * 10.0 ** (math.floor(math.log10(abs(value))) - 11)


def run_omsimulator(target: Path, work: Path, *options: str) -> dict[str, np.ndarray]:
    """OMSimulator's run of an SSP or an FMU with `options`, its result read from a .mat file;
    asserts exit code 0 and no line of its output a warning or an error."""
    result = work / "result.mat"
    done = subprocess.run([tools.tool("omsimulator"), *options, f"--resultFile={result}", f"--tempDir={work}",
                           str(target.resolve())], capture_output=True, text=True, cwd=work, timeout=600)
    output = done.stdout + done.stderr
    if done.returncode != 0 and "Unsupported FMI version: 3" in output and "--mode=me" in options:
        pytest.skip("OMSimulator does not import FMI 3.0 Model Exchange (it says: Unsupported FMI version: 3)")
    assert done.returncode == 0 and result.is_file(), f"OMSimulator exit {done.returncode}:\n{output[-4000:]}"
    complaints = [line for line in output.splitlines() if re.match(r"\s*(warning|error)\b", line, re.IGNORECASE)]
    assert complaints == [], output[-4000:]
    return tools.read_mat(result)


# ---- each FMU alone ----------------------------------------------------------------------------

@pytest.mark.parametrize("fmu, kind", tools.fmu_cases())
def test_omsimulator_runs_each_fmu_as_fmpy_does(fmu, kind, tmp_path):
    intervals = round(tools.STOP_TIME / tools.INTERVAL)
    options = [f"--mode={kind}", f"--stopTime={tools.STOP_TIME!r}", f"--intervals={intervals}",
               f"--stepSize={tools.INTERVAL!r}", f"--tolerance={tools.REFERENCE_RTOL!r}"]
    raw = run_omsimulator(fmu.path, tmp_path, *options)
    # OMSimulator names a lone FMU's variables as its model description does
    result = raw
    reference = tools.fmpy_run(fmu.path, kind, tools.STOP_TIME, tools.INTERVAL)
    tools.assert_close(result, reference, tools.CS_TOLERANCE if kind == "cs" else tools.ME_TOLERANCE,
                       f"OMSimulator {kind} of {fmu.path}")


# ---- each SSP's loop ---------------------------------------------------------------------------

def loop_result(raw: dict[str, np.ndarray], reference: np.ndarray) -> np.ndarray:
    """OMSimulator's result in the layout of the FMPy master's (time, component.variable), the
    last row at each of the master's communication points."""
    # OMSimulator names the variables <ssd name>.<system name>.<component>.<variable>
    columns = {}
    for name in reference.dtype.names[1:]:
        found = [column for column in raw if column.endswith("." + name)]
        assert len(found) == 1, f"OMSimulator's result has {len(found)} columns for {name}"
        columns[name] = raw[found[0]]
    rows = tools.at_times({"time": raw["time"], **columns}, reference["time"], "OMSimulator's loop")
    result = np.zeros(len(reference), dtype=reference.dtype)
    for name in reference.dtype.names:
        result[name] = rows[name]
    return result


@pytest.mark.parametrize("ssp", tools.dist_ssps(), ids=lambda p: p.stem)
def test_omsimulator_runs_each_loop_as_the_fmpy_master_does(ssp, tmp_path):
    description = load_ssp(ssp)
    try:
        stop_time, step = description.stop_time, description.oms_step_size
    finally:
        description.close()
    raw = run_omsimulator(ssp, tmp_path, f"--stopTime={stop_time!r}", f"--intervals={round(stop_time / step)}",
                          f"--tolerance={LOOP_RTOL!r}")
    with cosim.FmpyMaster(ssp) as master:
        reference = master.run(stop_time, step, coupling="gauss-seidel")
    result = loop_result(raw, reference)
    assert result["time"][-1] == pytest.approx(stop_time, abs=1e-9)
    caught, expected = cosim.catch_time(result), cosim.catch_time(reference)
    assert expected is not None, f"{ssp.name}: the FMPy master's loop is not caught by {stop_time} s"
    assert caught is not None and caught == pytest.approx(expected, abs=1e-9), \
        f"{ssp.name}: OMSimulator's loop caught at {caught} s, the FMPy master's at {expected} s"
    reach, expected_reach = np.max(np.abs(result["plant.q1"])), np.max(np.abs(reference["plant.q1"]))
    assert abs(reach - expected_reach) <= half_unit_of_12th_digit(expected_reach), \
        f"{ssp.name}: max |q1| {reach!r} m in OMSimulator, {expected_reach!r} m in the FMPy master"
