"""Every FMU of dist/ in the Reference FMUs' fmusim (FMI 2.0 and 3.0; Model Exchange with its CVODE,
Co-Simulation with 10 ms communication steps): it runs without a message above OK from the FMU or
fmusim, FMI 2.0 and FMI 3.0 of one model give identical trajectories, Co-Simulation matches FMPy's
Co-Simulation within 1e-9 and Model Exchange FMPy's Model Exchange within 1e-6 (CVODE at rtol 1e-12 in
both). fmusim is found as tests/outside_tools.py says."""

from __future__ import annotations

import subprocess

import numpy as np
import pytest

import outside_tools as tools



def run_fmusim(fmu: tools.Fmu, kind: str, work) -> dict[str, np.ndarray]:
    """fmusim's run of the FMU from its defaults, its FMU log on; asserts rc 0 and that every message
    is OK."""
    result = work / f"{fmu.id}-{kind}.csv"
    command = [tools.tool("fmusim"), "--interface-type", kind, "--stop-time", repr(tools.STOP_TIME),
               "--output-interval", repr(tools.INTERVAL), "--output-file", str(result), "--logging-on"]
    if kind == "me":
        command += ["--solver", "cvode", "--tolerance", repr(tools.REFERENCE_RTOL)]
    done = subprocess.run(command + [str(fmu.path)], capture_output=True, text=True, timeout=300)
    output = done.stdout + done.stderr
    assert done.returncode == 0, f"fmusim {kind} {fmu.path.name} exit {done.returncode}:\n{output[-3000:]}"
    # every line of the log is a message with its status first ([OK] ...)
    complaints = [line for line in output.splitlines() if line.strip() and not line.startswith("[OK]")]
    assert complaints == [], f"fmusim {kind} {fmu.path}:\n" + "\n".join(complaints[:20])
    return tools.read_csv(result)


@pytest.mark.parametrize("fmu, kind", tools.fmu_cases())
def test_fmusim_matches_fmpy(fmu, kind, tmp_path):
    result = run_fmusim(fmu, kind, tmp_path)
    assert result["time"][-1] == pytest.approx(tools.STOP_TIME, abs=1e-9)
    reference = tools.fmpy_run(fmu.path, kind, tools.STOP_TIME, tools.INTERVAL)
    tools.assert_close(result, reference, tools.CS_TOLERANCE if kind == "cs" else tools.ME_TOLERANCE,
                       f"fmusim {kind} of {fmu.path}")


def same_model_in_both_versions() -> list:
    fmi3 = {(f.identifier, kind): f for f in tools.dist_fmus() if f.version == "3.0" for kind in f.interfaces}
    return [pytest.param(f, fmi3[f.identifier, kind], kind, id=f"{f.identifier}-{kind}")
            for f in tools.dist_fmus() if f.version == "2.0" for kind in f.interfaces if (f.identifier, kind) in fmi3]


@pytest.mark.parametrize("fmi2, fmi3, kind", same_model_in_both_versions())
def test_fmi2_and_fmi3_give_identical_trajectories(fmi2, fmi3, kind, tmp_path):
    """One C core under both FMI versions: fmusim drives each the same way, so the doubles agree."""
    a, b = run_fmusim(fmi2, kind, tmp_path), run_fmusim(fmi3, kind, tmp_path)
    assert list(a) == list(b), f"the FMI 2.0 and FMI 3.0 FMUs record different variables: {list(a)}, {list(b)}"
    for name in a:
        assert np.array_equal(a[name], b[name]), \
            f"{fmi2.identifier} {kind}: {name} differs between FMI 2.0 and 3.0 by {np.max(np.abs(a[name] - b[name]))}"
