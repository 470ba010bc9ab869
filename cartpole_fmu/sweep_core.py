"""The core of the parameter sweep of examples/sweep.py: closed-loop (or open-loop) runs of the
CartPole FMU on instances that are made once and reset for every run, serially or on
dask.distributed; tools/bench.py measures its throughput.

Each case sets start values of the plant (parameters m1 m2 l g fp fa, initial state q1 q2
qd1 qd2); the default case is the closed loop from hanging at rest (q2 = pi) with the
default parameters. Closed loop: dist/CartPoleController.fmu, given the plant's parameters,
coupled Gauss-Seidel at each communication point (plant states -> controller inputs,
controller tau1 -> plant tau1, then plant.doStep and controller.doStep), as
examples/cosim.py describes. A run returns one row: the case's values, success, error, the
final state, E and swing_up_time (cartpole_fmu/upright.py's criterion, from then to the end); a
run that an FMU refuses is a row with success = False and the FMU's message.

Distribution: a worker plugin ships the FMU files to every worker once (so a remote
cluster needs no shared file system); each worker extracts them once, instantiates
each FMU once and reuses the instances with fmi2Reset for all its runs. This module's
code travels by value (cloudpickle), so workers need only fmpy and numpy installed.
A distributed run returns exactly the numbers of a serial run of the same cases.
"""

from __future__ import annotations

import hashlib
import itertools
import math
import os
import sys
from ctypes import c_double, c_uint
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .fmi_logging import MessageLog
from .fmi_logging import callbacks as fmi_callbacks
from .upright import upright

ROOT = Path(__file__).resolve().parents[1]
PLANT_FMU = ROOT / "dist" / "CartPole.fmu"
CONTROLLER_FMU = ROOT / "dist" / "CartPoleController.fmu"

PARAMETERS = ("m1", "m2", "l", "g", "fp", "fa")
STATES = ("q1", "q2", "qd1", "qd2")
DEFAULTS = {"m1": 1.0, "m2": 0.5, "l": 0.5, "g": 9.81, "fp": 0.1, "fa": 0.01,
            "q1": 0.0, "q2": math.pi, "qd1": 0.0, "qd2": 0.0}
TASKS_PER_WORKER = 4    # default batching: enough tasks to balance the load, few enough to be cheap
RESULT_FIELDS = ("success", "error", "final_q1", "final_q2", "final_qd1", "final_qd2", "final_E", "swing_up_time")


@dataclass(frozen=True)
class Settings:
    """What every case of a sweep shares."""
    loop: str = "closed"            # "closed" (with the controller) or "open" (tau1 = 0)
    stop_time: float = 10.0
    step: float = 0.01              # communication step


# ---------------------------------------------------------------------------
# one worker's FMUs: extracted once, instantiated once, reset for every run
# ---------------------------------------------------------------------------


class _Slave:
    """One Co-Simulation FMU, extracted and instantiated once."""

    def __init__(self, path: Path, name: str):
        from fmpy import extract
        from fmpy.fmi2 import FMU2Slave
        from fmpy.model_description import read_model_description

        self.unzipdir = extract(str(path))
        description = read_model_description(self.unzipdir)
        self.vr = {v.name: v.valueReference for v in description.modelVariables}
        self.log = MessageLog()
        self._callbacks = fmi_callbacks(self.log)
        self._make = lambda: FMU2Slave(guid=description.guid, unzipDirectory=self.unzipdir,
                                       modelIdentifier=description.coSimulation.modelIdentifier,
                                       instanceName=name)
        self.fmu = self._make()
        self.fmu.instantiate(loggingOn=False, callbacks=self._callbacks)
        self.fresh = True

    def start(self, values: dict[str, float], stop_time: float) -> None:
        """fmi2Reset (after the first run), start values, initialization."""
        if not self.fresh:
            self.fmu.reset()
        self.fresh = False
        self.log.messages.clear()
        names = [k for k in values if k in self.vr]
        self.fmu.setReal([self.vr[k] for k in names], [float(values[k]) for k in names])
        self.fmu.setupExperiment(startTime=0.0, stopTime=stop_time)
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()

    def free(self) -> None:
        import shutil

        self.fmu.freeInstance()
        shutil.rmtree(self.unzipdir, ignore_errors=True)


class Simulator:
    """The FMUs of one process and the runs on them."""

    def __init__(self, plant_fmu: Path | str = PLANT_FMU, controller_fmu: Path | str = CONTROLLER_FMU):
        self.plant_fmu, self.controller_fmu = Path(plant_fmu), Path(controller_fmu)
        self.plant = _Slave(self.plant_fmu, "plant")
        self._controller: _Slave | None = None
        self.runs = 0

    @property
    def controller(self) -> _Slave:
        if self._controller is None:
            self._controller = _Slave(self.controller_fmu, "controller")
        return self._controller

    def run(self, case: dict[str, float], settings: Settings) -> dict:
        """One simulation; never raises for a refused case: the row says why."""
        from fmpy.fmi1 import FMICallException

        self.runs += 1
        values = {**DEFAULTS, **case}
        row = {**values, **dict.fromkeys(RESULT_FIELDS, math.nan), "success": False, "error": ""}
        slaves = [self.plant] + ([self.controller] if settings.loop == "closed" else [])
        try:
            self._simulate(values, settings, row)
        except (FMICallException, ValueError, OSError) as e:
            said = "; ".join(m for s in slaves for m in s.log.messages)
            row["error"] = f"{said} [{e}]" if said else str(e)
            row["success"] = False
        return row

    def _simulate(self, values: dict[str, float], settings: Settings, row: dict) -> None:
        plant = self.plant
        closed = settings.loop == "closed"
        n = round(settings.stop_time / settings.step)
        if n < 1 or abs(n * settings.step - settings.stop_time) > 1e-9 * settings.stop_time:
            raise ValueError(f"stop time {settings.stop_time} is not a whole number of steps {settings.step}")
        from fmpy.fmi2 import fmi2True

        plant.start(values, settings.stop_time)
        # the loop runs 1000 times per simulated 10 s, so it calls FMPy's checked ctypes functions
        # directly on arrays made once: the plant's states go to the controller as they are read
        # and its force to the plant, without a Python list in between (what fmu.getReal would build)
        p = plant.fmu
        x = (c_double * len(STATES))()
        state_vr = (c_uint * len(STATES))(*(plant.vr[k] for k in STATES))
        force, plant_tau = (c_double * 1)(), (c_uint * 1)(plant.vr["tau1"])
        if closed:
            controller = self.controller
            controller.start({k: values[k] for k in PARAMETERS}, settings.stop_time)
            c = controller.fmu
            inputs_vr = (c_uint * len(STATES))(*(controller.vr[k] for k in STATES))
            tau_vr = (c_uint * 1)(controller.vr["tau1"])
        p.fmi2GetReal(p.component, state_vr, len(STATES), x)
        last_outside = None   # the last communication point (index) at which the pendulum was not upright
        for k in range(n):
            t = k * settings.step
            if not upright(x[1], x[3]):
                last_outside = k
            if closed:
                # Gauss-Seidel: the controller is direct feedthrough, its force acts over [t, t + h]
                c.fmi2SetReal(c.component, inputs_vr, len(STATES), x)
                c.fmi2GetReal(c.component, tau_vr, 1, force)
                p.fmi2SetReal(p.component, plant_tau, 1, force)
            p.fmi2DoStep(p.component, t, settings.step, fmi2True)
            if closed:
                c.fmi2DoStep(c.component, t, settings.step, fmi2True)
            p.fmi2GetReal(p.component, state_vr, len(STATES), x)
        x = list(x)
        caught = upright(x[1], x[3])
        row.update(final_q1=x[0], final_q2=x[1], final_qd1=x[2], final_qd2=x[3],
                   final_E=plant.fmu.getReal([plant.vr["E"]])[0])
        if caught:
            # caught at the first point after the last one outside (t = 0 if never outside)
            row["swing_up_time"] = 0.0 if last_outside is None else (last_outside + 1) * settings.step
        row["success"] = bool(caught) if closed else True

    def close(self) -> None:
        for s in (self.plant, self._controller):
            if s is not None:
                s.free()


# ---------------------------------------------------------------------------
# cases
# ---------------------------------------------------------------------------


def grid_cases(axes: dict[str, list[float]], base: dict[str, float] | None = None) -> list[dict[str, float]]:
    """Every combination of the axes' values (the last axis varies fastest)."""
    names = list(axes)
    return [{**(base or {}), **dict(zip(names, map(float, combo)))}
            for combo in itertools.product(*(axes[k] for k in names))]


def random_cases(count: int, ranges: dict[str, tuple[float, float]], seed: int = 0,
                 base: dict[str, float] | None = None) -> list[dict[str, float]]:
    """count cases with each varied value uniform in its range (Monte Carlo), reproducible by seed."""
    rng = np.random.default_rng(seed)
    draws = {k: rng.uniform(lo, hi, count) for k, (lo, hi) in ranges.items()}
    return [{**(base or {}), **{k: float(draws[k][i]) for k in ranges}} for i in range(count)]


# ---------------------------------------------------------------------------
# running: serial, or on dask.distributed
# ---------------------------------------------------------------------------


def run_serial(cases: list[dict[str, float]], settings: Settings = Settings(),
               plant_fmu: Path | str = PLANT_FMU, controller_fmu: Path | str = CONTROLLER_FMU,
               progress: bool = False) -> list[dict]:
    """The reference: all cases in this process, on one Simulator."""
    simulator = Simulator(plant_fmu, controller_fmu)
    try:
        rows = []
        for k, case in enumerate(cases):
            rows.append({"case": k, **simulator.run(case, settings)})
            if progress:
                print(f"\r[{k + 1}/{len(cases)}]", end="", file=sys.stderr, flush=True)
        if progress:
            print(file=sys.stderr)
        return rows
    finally:
        simulator.close()


try:
    from distributed.diagnostics.plugin import WorkerPlugin as _WorkerPlugin
except ImportError:   # dask is optional for serial runs
    _WorkerPlugin = object


class FmuPlugin(_WorkerPlugin):
    """Ships the FMU files to a worker once and keeps that worker's Simulator: extracted
    and instantiated on the worker's first run, reused (fmi2Reset) for all later ones."""

    def __init__(self, files: dict[str, bytes]):
        self.files = files
        self.name = "cartpole-sweep-" + hashlib.sha256(b"".join(files[k] for k in sorted(files))).hexdigest()[:16]
        self.paths: dict[str, Path] = {}
        self.simulator: Simulator | None = None

    def setup(self, worker):
        directory = Path(worker.local_directory) / self.name
        directory.mkdir(parents=True, exist_ok=True)
        for name, data in self.files.items():
            path = directory / name
            path.write_bytes(data)
            self.paths[name] = path
        self.files = {}

    def teardown(self, worker):
        if self.simulator is not None:
            self.simulator.close()

    def get_simulator(self) -> Simulator:
        if self.simulator is None:
            self.simulator = Simulator(self.paths["plant.fmu"], self.paths["controller.fmu"])
        return self.simulator


def _run_on_worker(plugin_name: str, first: int, cases: list[dict[str, float]], settings: Settings) -> list[dict]:
    """Cases first, first + 1, ... on this worker's Simulator."""
    from distributed import get_worker

    simulator = get_worker().plugins[plugin_name].get_simulator()
    rows = []
    for k, case in enumerate(cases):
        row = simulator.run(case, settings)
        rows.append({"case": first + k, **row, "worker_runs": simulator.runs})
    return rows


def run_distributed(cases: list[dict[str, float]], settings: Settings = Settings(), client=None,
                    scheduler: str | None = None, workers: int | None = None,
                    plant_fmu: Path | str = PLANT_FMU, controller_fmu: Path | str = CONTROLLER_FMU,
                    progress: bool = True, batch: int | None = None) -> list[dict]:
    """All cases on dask.distributed: the given client, the cluster at `scheduler`, or a
    LocalCluster of `workers` processes (default: one per core), one thread each.
    batch: cases per task; by default about TASKS_PER_WORKER tasks per worker, since a
    single run (tens of ms) is too short a task to be worth its scheduling."""
    import cloudpickle
    from distributed import Client, LocalCluster
    from distributed import progress as progress_bar

    # ship this module's code by value (and that of the helpers it uses): workers need not have
    # this package installed
    for module in (__name__, f"{__package__}.fmi_logging", f"{__package__}.upright"):
        cloudpickle.register_pickle_by_value(sys.modules[module])
    own_cluster = None
    if client is None:
        if scheduler:
            client = Client(scheduler)
        else:
            own_cluster = LocalCluster(n_workers=workers or os.cpu_count() or 1, threads_per_worker=1,
                                       processes=True, dashboard_address=":0")
            client = Client(own_cluster)
    try:
        plugin = FmuPlugin({"plant.fmu": Path(plant_fmu).read_bytes(),
                            "controller.fmu": Path(controller_fmu).read_bytes()})
        # the plugin's name is a hash of the FMUs: workers that have it keep their extracted,
        # instantiated FMUs for this sweep too (registering again would replace them)
        name = plugin.name
        present = client.run(lambda dask_worker: name in dask_worker.plugins)
        if not present or not all(present.values()):
            client.register_plugin(plugin, name=name)
        if batch is None:
            workers_now = max(1, len(client.scheduler_info().get("workers", {})))
            batch = math.ceil(len(cases) / (TASKS_PER_WORKER * workers_now))
        batch = max(1, batch)
        futures = [client.submit(_run_on_worker, plugin.name, k, cases[k:k + batch], settings, pure=False)
                   for k in range(0, len(cases), batch)]
        if progress:
            progress_bar(futures)
        rows = [row for rows in client.gather(futures) for row in rows]
        return sorted(rows, key=lambda r: r["case"])
    finally:
        if own_cluster is not None:
            client.close()
            own_cluster.close()
