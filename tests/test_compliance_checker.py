"""Every FMI 2.0 FMU of dist/ in the FMU Compliance Checker (it checks FMI 1.0 and 2.0 only), its model
description and each interface the FMU offers simulated from the FMU's defaults with the FMU's log
on: the checker reports 0 warnings and 0 errors, and the FMU no message above OK. The checker's exit
code is 0 whatever it finds: its summary lines and the FMU's messages are what the test reads.
fmuCheck.linux64 is found as tests/outside_tools.py says."""

from __future__ import annotations

import re
import subprocess

import pytest

import outside_tools as tools

STOP_TIME = tools.STOP_TIME


@pytest.mark.parametrize("fmu, kind", tools.fmu_cases(versions=("2.0",)))
def test_compliance_checker_finds_nothing(fmu, kind, tmp_path):
    # -l 5 (verbose): the FMU's own messages reach the log, each with its status
    done = subprocess.run([tools.tool("fmucheck"), "-k", kind, "-l", "5", "-s", repr(STOP_TIME),
                           "-o", str(tmp_path / "result.csv"), "-t", str(tmp_path), str(fmu.path)],
                          capture_output=True, text=True, timeout=300)
    output = done.stdout + done.stderr
    summary = output[output.rfind("FMU check summary:"):]
    assert re.search(r"Checker reported:\s+0 Warning\(s\)\s+0 Error\(s\)", summary), \
        f"fmuCheck -k {kind} {fmu.path}:\n" + "\n".join(
            line for line in output.splitlines() if re.match(r"\[(ERROR|WARNING|FATAL)\]", line)) + "\n" + summary
    assert re.search(r"FMU reported:\s+0 warning\(s\) and error\(s\)", summary), f"{fmu.path}:\n{summary}"
    statuses = re.findall(r"\[FMU status:(\w+)\]", output)
    assert statuses, f"no message of the FMU reached the checker's log (-l 5):\n{output[-3000:]}"
    assert set(statuses) == {"OK"}, f"{fmu.path} {kind}:\n" + "\n".join(
        line for line in output.splitlines() if "[FMU status:" in line and "[FMU status:OK]" not in line)
    assert f"Simulation finished successfully at time {STOP_TIME:g}" in output, output[-3000:]
