#!/usr/bin/env python3
"""Parameter sweeps and Monte Carlo runs of the CartPole FMU on dask.distributed.

    python examples/sweep.py                       # closed loop, m2 x l grid, LocalCluster
    python examples/sweep.py --grid m2=0.2:1.5:8 l=0.3:1.2:8 --stop-time 10
    python examples/sweep.py --random 200 --vary m2=0.2:1.5 q2=2.5:3.8 --seed 1
    python examples/sweep.py --loop open --set q2=0.1 --grid fp=0:1:5
    python examples/sweep.py --scheduler tcp://host:8786   # an existing cluster, unchanged
    python examples/sweep.py --serial                      # no dask: the reference run

Each case sets start values of the plant (parameters m1 m2 l g fp fa, initial state q1 q2
qd1 qd2); the default case is the closed loop from hanging at rest (q2 = pi) with the
default parameters, which the controller catches upright in about 3.7 s. Closed loop:
dist/CartPoleController.fmu, given the plant's parameters, coupled Gauss-Seidel at each
communication point (plant states -> controller inputs, controller tau1 -> plant tau1,
then plant.doStep and controller.doStep), as examples/cosim.py describes.

One row per case (CSV): the case's values, success, error, the final state, the final
energy E and swing_up_time, the first time from which |wrap(q2)| < 0.02 rad and
|qd2| < 0.05 rad/s hold to the end (NaN when the pendulum is not upright at the end; the
criterion of examples/cosim.py). success: the run completed and, closed loop, the
pendulum was caught. A run that an FMU refuses (e.g. m1 = -1) is a row with
success = False and the FMU's message in error; it does not stop the sweep.

Distribution: a worker plugin ships the FMU files to every worker once (so a remote
cluster needs no shared file system); each worker extracts them once, instantiates
each FMU once and reuses the instances with fmi2Reset for all its runs. The module's
code travels by value (cloudpickle), so workers need only fmpy and numpy installed.
A distributed run returns exactly the numbers of a serial run of the same cases.
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import itertools
import math
import os
import sys
import time
from ctypes import byref, c_double, c_uint
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
PLANT_FMU = ROOT / "dist" / "CartPole.fmu"
CONTROLLER_FMU = ROOT / "dist" / "CartPoleController.fmu"

PARAMETERS = ("m1", "m2", "l", "g", "fp", "fa")
STATES = ("q1", "q2", "qd1", "qd2")
DEFAULTS = {"m1": 1.0, "m2": 0.5, "l": 0.5, "g": 9.81, "fp": 0.1, "fa": 0.01,
            "q1": 0.0, "q2": math.pi, "qd1": 0.0, "qd2": 0.0}
TASKS_PER_WORKER = 4    # default batching: enough tasks to balance the load, few enough to be cheap
CATCH_ANGLE = 0.02      # rad: |wrap(q2)| below this counts as upright (as examples/cosim.py)
CATCH_RATE = 0.05       # rad/s: |qd2| below this counts as still
RESULT_FIELDS = ("success", "error", "final_q1", "final_q2", "final_qd1", "final_qd2", "final_E", "swing_up_time")


@dataclass(frozen=True)
class Settings:
    """What every case of a sweep shares."""
    loop: str = "closed"            # "closed" (with the controller) or "open" (tau1 = 0)
    stop_time: float = 10.0
    step: float = 0.01              # communication step


def wrap(angle: float) -> float:
    """An angle in [-pi, pi)."""
    return (angle + math.pi) % (2 * math.pi) - math.pi


# ---------------------------------------------------------------------------
# one worker's FMUs: extracted once, instantiated once, reset for every run
# ---------------------------------------------------------------------------


class _Log:
    def __init__(self):
        self.messages: list[str] = []

    def __call__(self, component, instance_name, status, category, message):
        self.messages.append(message.decode(errors="replace"))


class _Slave:
    """One Co-Simulation FMU, extracted and instantiated once."""

    def __init__(self, path: Path, name: str):
        from fmpy import calloc, extract, free
        from fmpy.fmi2 import (FMU2Slave, fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE,
                               fmi2CallbackFunctions, fmi2CallbackLoggerTYPE)
        from fmpy.logging import addLoggerProxy
        from fmpy.model_description import read_model_description

        self.unzipdir = extract(str(path))
        description = read_model_description(self.unzipdir)
        self.vr = {v.name: v.valueReference for v in description.modelVariables}
        self.log = _Log()
        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = fmi2CallbackLoggerTYPE(self.log)
        self._callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        self._callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(byref(self._callbacks))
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
            upright = abs(wrap(x[1])) < CATCH_ANGLE and abs(x[3]) < CATCH_RATE
            if not upright:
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
        upright = abs(wrap(x[1])) < CATCH_ANGLE and abs(x[3]) < CATCH_RATE
        row.update(final_q1=x[0], final_q2=x[1], final_qd1=x[2], final_qd2=x[3],
                   final_E=plant.fmu.getReal([plant.vr["E"]])[0])
        if upright:
            # caught at the first point after the last one outside (t = 0 if never outside)
            row["swing_up_time"] = 0.0 if last_outside is None else (last_outside + 1) * settings.step
        row["success"] = bool(upright) if closed else True

    def close(self) -> None:
        for s in (self.plant, self._controller):
            if s is not None:
                s.free()


# ---------------------------------------------------------------------------
# cases
# ---------------------------------------------------------------------------


def _range(spec: str) -> tuple[str, list[float]]:
    """"name=start:stop[:count]" -> (name, [start, stop] or count values from start to stop)."""
    name, eq, rest = spec.partition("=")
    parts = rest.split(":")
    if not eq or name not in DEFAULTS or len(parts) not in (1, 2, 3):
        raise ValueError(f"{spec!r}: expected name=start:stop[:count] with name one of {', '.join(DEFAULTS)}")
    numbers = [float(p) for p in parts]
    if len(numbers) == 3:
        return name, list(np.linspace(numbers[0], numbers[1], int(numbers[2])))
    return name, numbers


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

    # ship this module's code by value: workers need not have examples/ on their path
    cloudpickle.register_pickle_by_value(sys.modules[__name__])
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


# ---------------------------------------------------------------------------
# output
# ---------------------------------------------------------------------------


def write_csv(rows: list[dict], path: Path | str) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fields = ["case", *DEFAULTS, *RESULT_FIELDS]
    with open(path, "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=fields, extrasaction="ignore")
        writer.writeheader()
        for row in rows:
            writer.writerow({k: repr(v) if isinstance(v, float) else v for k, v in row.items()})
    return path


def plot(rows: list[dict], varied: list[str], path: Path | str, title: str) -> Path:
    """Swing-up time over the first two varied values: a heat map for a grid (grey:
    failed or not caught), a scatter plot for a random sample."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(7, 5.5))
    xname, yname = (varied + ["q2", "m2"])[:2] if len(varied) < 2 else varied[:2]
    x = np.array([r[xname] for r in rows])
    y = np.array([r[yname] for r in rows])
    t = np.array([r["swing_up_time"] if r["success"] else np.nan for r in rows], dtype=float)
    xs, ys = np.unique(x), np.unique(y)
    cmap = matplotlib.colormaps["viridis"].with_extremes(bad="lightgrey")
    if len(xs) * len(ys) == len(rows):
        grid = np.full((len(ys), len(xs)), np.nan)
        for xi, yi, ti in zip(x, y, t):
            grid[np.searchsorted(ys, yi), np.searchsorted(xs, xi)] = ti
        image = ax.pcolormesh(_edges(xs), _edges(ys), np.ma.masked_invalid(grid), cmap=cmap, shading="flat")
        for (j, i), ti in np.ndenumerate(grid):
            ax.text(xs[i], ys[j], "x" if np.isnan(ti) else f"{ti:.1f}", ha="center", va="center", fontsize=7,
                    color="black" if np.isnan(ti) or ti > np.nanmean(grid) else "white")
    else:
        ok = ~np.isnan(t)
        image = ax.scatter(x[ok], y[ok], c=t[ok], cmap=cmap, s=25)
        if not ok.all():
            ax.scatter(x[~ok], y[~ok], c="grey", marker="x", label="not caught / failed")
            ax.legend(loc="upper right", fontsize=8)
    fig.colorbar(image, ax=ax, label="swing-up time [s] (grey, x: not caught or failed)")
    ax.set_xlabel(xname)
    ax.set_ylabel(yname)
    caught = int(np.sum(~np.isnan(t)))
    ax.set_title(f"{title}\n{caught} of {len(rows)} caught upright")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def _edges(centres: np.ndarray) -> np.ndarray:
    if len(centres) == 1:
        return np.array([centres[0] - 0.5, centres[0] + 0.5])
    mid = (centres[1:] + centres[:-1]) / 2
    return np.concatenate([[2 * centres[0] - mid[0]], mid, [2 * centres[-1] - mid[-1]]])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--grid", nargs="+", metavar="NAME=START:STOP:COUNT", default=None,
                        help="grid axes (default: m2=0.2:1.4:7 l=0.3:1.2:7)")
    parser.add_argument("--random", type=int, metavar="N", help="N random cases instead of a grid")
    parser.add_argument("--vary", nargs="+", metavar="NAME=LOW:HIGH", default=["m2=0.2:1.4", "l=0.3:1.2"],
                        help="ranges of the random cases")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--set", nargs="+", metavar="NAME=VALUE", default=[], help="fixed values of every case")
    parser.add_argument("--loop", choices=["closed", "open"], default="closed")
    parser.add_argument("--stop-time", type=float, default=10.0)
    parser.add_argument("--step", type=float, default=0.01)
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--scheduler", help="address of an existing dask scheduler, e.g. tcp://host:8786")
    where.add_argument("--serial", action="store_true", help="run in this process, without dask")
    parser.add_argument("--workers", type=int, help="LocalCluster worker processes (default: one per core)")
    parser.add_argument("--batch", type=int, default=None,
                        help=f"cases per dask task (default: about {TASKS_PER_WORKER} tasks per worker)")
    parser.add_argument("--out", default=str(ROOT / "out" / "sweep.csv"))
    parser.add_argument("--plot", default=str(ROOT / "out" / "sweep.png"))
    args = parser.parse_args(argv)

    base = {}
    for item in args.set:
        name, eq, value = item.partition("=")
        if not eq or name not in DEFAULTS:
            parser.error(f"--set {item}: expected name=value with name one of {', '.join(DEFAULTS)}")
        base[name] = float(value)
    try:
        if args.random:
            ranges = dict(_range(v) for v in args.vary)
            cases = random_cases(args.random, {k: (v[0], v[-1]) for k, v in ranges.items()}, args.seed, base)
            varied = list(ranges)
        else:
            axes = dict(_range(v) for v in (args.grid or ["m2=0.2:1.4:7", "l=0.3:1.2:7"]))
            cases = grid_cases(axes, base)
            varied = list(axes)
    except ValueError as e:
        parser.error(str(e))
    for fmu in (PLANT_FMU, CONTROLLER_FMU):
        if not fmu.exists():
            print(f"{fmu} is missing: run `python build.py` first", file=sys.stderr)
            return 1
    settings = Settings(loop=args.loop, stop_time=args.stop_time, step=args.step)
    start = time.perf_counter()
    if args.serial:
        rows = run_serial(cases, settings, progress=True)
    else:
        rows = run_distributed(cases, settings, scheduler=args.scheduler, workers=args.workers, batch=args.batch)
    wall = time.perf_counter() - start
    csv_path = write_csv(rows, args.out)
    title = f"{args.loop} loop, {args.stop_time:g} s, h = {args.step:g} s"
    png_path = plot(rows, varied, args.plot, title)
    ok = sum(r["success"] for r in rows)
    failed = [r for r in rows if r["error"]]
    print(f"{len(rows)} simulations in {wall:.1f} s ({len(rows) / wall:.1f}/s): {ok} succeeded, "
          f"{len(failed)} refused")
    for r in failed[:5]:
        print(f"  case {r['case']}: {r['error']}")
    print(f"wrote {csv_path} and {png_path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
