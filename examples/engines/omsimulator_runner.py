"""Run the loop of an SSP file with OMSimulator (OpenModelica's co-simulation tool).

OMSimulator reads the SSP itself: its SSD importer needs a master algorithm on the
system, which SystemStructure.ssd gives in OMSimulator's own annotation
(<ssc:Annotation type="org.openmodelica"> ... <oms:FixedStepMaster stepSize="0.01"/>),
beside the OSP annotation that libcosim reads. The command line

    OMSimulator --stopTime=10 --intervals=1000 --resultFile=out/loop.csv dist/CartPoleLoop.ssp

simulates it and writes every variable to the CSV result file; run_omsimulator does
that and returns the result in the layout of examples/cosim.py (time, then
component.connector for every declared connector).

OMSimulator is not a Python package here: the `omsimulator` PyPI package is a source
distribution whose build downloads the binaries from OpenModelica's own server, so
it does not install from the package registry alone. The runner therefore looks for
an installed OMSimulator executable: $OMSIMULATOR, else `OMSimulator` on PATH.
"""

from __future__ import annotations

import csv
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from cartpole_fmu.ssp import SspError, load_ssp, result_dtype


def find_omsimulator() -> str | None:
    """The OMSimulator executable: $OMSIMULATOR if set, else OMSimulator on PATH."""
    explicit = os.environ.get("OMSIMULATOR")
    if explicit:
        return explicit if Path(explicit).is_file() else None
    return shutil.which("OMSimulator")


def run_omsimulator(ssp: Path | str, stop_time: float | None = None, step: float | None = None,
                    executable: str | None = None) -> tuple[np.ndarray, str]:
    """Simulate the SSP with OMSimulator; returns (result, OMSimulator's console output).
    The communication step is the SSP's (OMSimulator's annotation); `step` only sets the
    output interval. Start values: the SSP's parameter bindings, as OMSimulator applies them."""
    executable = executable or find_omsimulator()
    if executable is None:
        raise FileNotFoundError("OMSimulator not found: set OMSIMULATOR or put OMSimulator on PATH")
    description = load_ssp(ssp)
    try:
        stop_time = description.stop_time if stop_time is None else float(stop_time)
        step = description.oms_step_size if step is None else float(step)
        if stop_time is None or step is None:
            raise SspError(f"{Path(ssp).name} gives no stop time or OMSimulator step: pass them")
        intervals = int(round(stop_time / step))
        with tempfile.TemporaryDirectory(prefix="oms_") as work:
            result_file = Path(work) / "result.csv"
            done = subprocess.run([executable, f"--stopTime={stop_time!r}", f"--intervals={intervals}",
                                   f"--resultFile={result_file}", f"--tempDir={work}",
                                   str(Path(ssp).resolve())],
                                  capture_output=True, text=True, cwd=work, timeout=600)
            output = done.stdout + done.stderr
            if done.returncode != 0 or not result_file.is_file():
                raise RuntimeError(f"OMSimulator failed (exit {done.returncode}):\n{output}")
            with open(result_file, newline="") as f:
                rows = list(csv.reader(f))
        header, data = [h.strip() for h in rows[0]], np.array(rows[1:], dtype=float)
        result = np.zeros(len(data), dtype=result_dtype(description))
        for name in result.dtype.names:
            # OMSimulator names variables model.system.component.variable
            column = next((i for i, h in enumerate(header) if h == name or h.endswith("." + name)), None)
            if column is None:
                raise RuntimeError(f"OMSimulator's result has no column for {name}: {header}")
            result[name] = data[:, column]
        return result, output
    finally:
        description.close()
