#!/usr/bin/env python3
"""Co-simulate the closed loop described by an SSP file (default dist/CartPoleLoop.ssp,
built from fmu_src/loops/CartPoleLoop.ssd by cartpole_fmu/ssp_writer.py; the double inverted
pendulum's loop is --ssp dist/CartDoublePoleLoop.ssp) with a small
fixed-step master on FMPy's FMU2Slave API, with libcosim, with Ecos or with an installed OMSimulator.

    python examples/cosim.py [--ssp dist/CartPoleLoop.ssp] [--stop-time 10] [--step 0.01]
                             [--start plant.q2=3.0 ...] [--coupling gauss-seidel|jacobi]
                             [--engine fmpy|libcosim|ecos|omsimulator] [--out out/cosim.csv]

Everything about the loop comes from the SSP: which FMU is which, the connections,
the start values (plant hanging at rest, q2 = pi) and the default step and stop time;
--start overrides a start value (repeatable; e.g. plant.q2=3.0 controller.u_max=15).

Coupling semantics (what the controller sees, what the plant applies):

  gauss-seidel (default of the FMPy master): at every communication point t_k the master
      first settles the connections in dependency order: the plant's outputs x_k (they do
      not depend on its inputs) go to the controller, whose force tau1 = f(x_k) it reads
      right away (the controller is direct feedthrough) and gives to the plant. Then the
      plant steps over [t_k, t_k + h] with f(x_k), and the controller steps, committing
      the hysteresis mode it chose for x_k. No delay: this is a sampled controller with a
      zero-order hold, the usual digital control loop.

  jacobi (libcosim's and Ecos's fixed-step algorithm; --coupling jacobi mimics it): all FMUs step
      in parallel from the inputs transferred at the previous communication point, then
      the outputs read after the steps are transferred. The controller's output read
      after its step still reflects the inputs it had during the step, x_{k-1}, so the
      plant applies f(x_{k-1}) over [t_k, t_k + h]: the controller acts one step (10 ms)
      late. The first step applies f(x_0), as initialization settles the loop once.

Engines with the same semantics agree: the FMPy master with --coupling jacobi and
libcosim give the same trajectory (bit for bit here; the tests require 1e-9). For that
the master counts time as libcosim does, in integer nanoseconds: t_k = (k * step_ns) / 1e9
and each doStep gets h = t_{k+1} - t_k.

Result arrays (and --out CSV columns) are `time` and one column per declared connector,
`component.connector` (e.g. plant.q2, controller.tau1, controller.mode). Row k is the
state of the connections at t_k: outputs as the master read them at t_k (for jacobi:
right after the step, before the transfer), inputs as set for the step that starts at
t_k. So plant.tau1 at row k is the force applied over [t_k, t_{k+1}].
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

# the SSP format, the loops, the FMI callbacks, the upright criterion: the package cartpole_fmu/
from cartpole_fmu.fmi_logging import MessageLog, callbacks
from cartpole_fmu.loops import CARTPOLE_LOOP, criterion_for
from cartpole_fmu.ssp import SspError, convert, load_ssp, result_dtype
from cartpole_fmu.ssp_writer import build_ssp
from cartpole_fmu.upright import CATCH_ANGLE, CATCH_RATE, upright, wrap  # noqa: F401 (CATCH_*, wrap: part of the API)

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

DEFAULT_SSP = ROOT / "dist" / "CartPoleLoop.ssp"
COUPLINGS = ("gauss-seidel", "jacobi")
NANO = 1_000_000_000


class CoSimulationError(RuntimeError):
    """An FMU refused a call during the co-simulation; the message carries its log."""


def time_grid(t0: float, step: float, steps: int) -> np.ndarray:
    """Communication points t_k = t0 + k*step, counted in integer nanoseconds and
    converted to seconds as libcosim does (its clock ticks in ns): no drift over many
    steps, and the same doubles libcosim hands to the FMUs (step sizes t_{k+1} - t_k)."""
    start = int(round(t0 * NANO))
    ticks = int(round(step * NANO))
    if ticks <= 0 or abs(ticks - step * NANO) > 1e-6 * ticks:
        raise ValueError(f"step {step} s is not a whole number of nanoseconds")
    return np.array([(start + k * ticks) / NANO for k in range(steps + 1)])


def catch_time(result: np.ndarray, prefix: str = "plant.", criterion=None) -> float | None:
    """The first time from which the loop's catch criterion (cartpole_fmu/loops.py: the cart-pole's
    |wrap(q2)| < 0.02 rad and |qd2| < 0.05 rad/s, the double pendulum's both angles within
    0.01 rad) holds to the end of the result; None when it does not hold at the last row. Without
    `criterion`, the loop is the one the result's columns come from (loops.criterion_for)."""
    criterion = criterion or criterion_for(result.dtype.names, prefix)
    return criterion.catch_time(result, prefix)


def ensure_ssp(ssp: Path | str | None) -> Path:
    """The SSP to run: the given one, or dist/CartPoleLoop.ssp (built from dist/*.fmu
    when missing or older than its inputs)."""
    if ssp is not None:
        return Path(ssp)
    sources = CARTPOLE_LOOP.inputs(ROOT / "dist")
    if not DEFAULT_SSP.exists() or any(s.exists() and s.stat().st_mtime > DEFAULT_SSP.stat().st_mtime
                                       for s in sources):
        build_ssp(CARTPOLE_LOOP, ROOT / "dist")
    return DEFAULT_SSP


def parse_start(items: list[str]) -> dict[str, str]:
    values = {}
    for item in items:
        name, eq, value = item.partition("=")
        if not eq or not name.strip():
            raise SspError(f"--start {item}: expected component.variable=value, e.g. plant.q2=3.0")
        values[name.strip()] = value.strip()
    return values


class FmpyMaster:
    """A fixed-step master for the system of an SSP, on FMPy's FMU2Slave. The FMUs are
    instantiated once; every run() resets them, so one master serves many runs."""

    def __init__(self, ssp: Path | str | None = None):
        from fmpy import extract

        self.ssp = ensure_ssp(ssp)
        self.description = load_ssp(self.ssp)
        self.dtype = result_dtype(self.description)
        self.log = MessageLog(name_instances=True)   # one log for all FMUs: a refused call says why
        self._callbacks = callbacks(self.log)
        self.fmus = {}
        for component in self.description.components.values():
            unzipdir = extract(str(component.fmu), unzipdir=str(component.fmu.parent / "unzipped"))
            self.fmus[component.name] = self._instantiate(component, unzipdir)
        self.order = self._transfer_order()
        self.runs = 0

    # ---- setup ----

    def _instantiate(self, component, unzipdir):
        from fmpy.fmi2 import FMU2Slave

        fmu = FMU2Slave(guid=component.guid, unzipDirectory=unzipdir, modelIdentifier=component.model_identifier,
                        instanceName=component.name)
        fmu.instantiate(loggingOn=False, callbacks=self._callbacks)
        return fmu

    def _transfer_order(self):
        """The connections in an order in which each output is read only after every
        input it depends on directly (the FMU's ModelStructure) has been set: the
        Gauss-Seidel sweep at a communication point. An algebraic loop is an error."""
        connections = self.description.connections
        feeding = {(c.end_element, c.end_connector): c for c in connections}
        order, state = [], {}

        def visit(c, chain):
            key = id(c)
            if state.get(key) == "done":
                return
            if state.get(key) == "active":
                loop = " -> ".join(str(x) for x in chain + [c])
                raise SspError(f"{self.ssp.name}: algebraic loop through direct feedthrough: {loop}")
            state[key] = "active"
            source = self.description.components[c.start_element]
            for name in sorted(source.feedthrough.get(c.start_connector, ())):
                upstream = feeding.get((source.name, name))
                if upstream is not None:
                    visit(upstream, chain + [c])
            state[key] = "done"
            order.append(c)

        for c in connections:
            visit(c, [])
        return order

    # ---- FMI calls with readable failures ----

    def _call(self, component: str, what: str, function, *args):
        try:
            return function(*args)
        except Exception as e:
            log = "\n  ".join(self.log.messages[-10:]) or "(no log message)"
            raise CoSimulationError(f"{component}: {what} failed ({e}); FMU log:\n  {log}") from None

    def _get(self, component: str, names: list[str]) -> list:
        comp = self.description.components[component]
        fmu = self.fmus[component]
        values = {}
        by_type: dict[str, list[str]] = {}
        for name in names:
            by_type.setdefault(comp.variables[name].type, []).append(name)
        for kind, group in by_type.items():
            getter = {"Real": fmu.getReal, "Integer": fmu.getInteger, "Boolean": fmu.getBoolean,
                      "String": fmu.getString}[kind]
            got = self._call(component, f"get {', '.join(group)}", getter,
                             [comp.variables[n].value_reference for n in group])
            values.update(zip(group, got))
        return [values[n] for n in names]

    def _set(self, component: str, name: str, value) -> None:
        comp = self.description.components[component]
        fmu = self.fmus[component]
        variable = comp.variables[name]
        setter = {"Real": fmu.setReal, "Integer": fmu.setInteger, "Boolean": fmu.setBoolean,
                  "String": fmu.setString}[variable.type]
        self._call(component, f"set {name} = {value!r}", setter, [variable.value_reference], [value])

    # ---- running ----

    def run(self, stop_time: float | None = None, step: float | None = None,
            start_values: dict | None = None, coupling: str = "gauss-seidel") -> np.ndarray:
        """Simulate from the SSP's start time to stop_time with communication step `step`
        (defaults: the SSP's DefaultExperiment and step annotation). start_values
        overrides the SSP's start values: {'plant.q2': 3.0, 'controller.m2': 0.3}."""
        if coupling not in COUPLINGS:
            raise ValueError(f"coupling '{coupling}': expected one of {', '.join(COUPLINGS)}")
        d = self.description
        t0 = d.start_time
        stop_time = d.stop_time if stop_time is None else float(stop_time)
        step = d.step_size if step is None else float(step)
        if stop_time is None or step is None:
            raise ValueError(f"{self.ssp.name} gives no default stop time or step: pass them")
        if not (step > 0 and math.isfinite(step)) or not stop_time > t0:
            raise ValueError(f"step {step} must be > 0 and stop time {stop_time} after the start time {t0}")
        starts = {name: dict(c.start_values) for name, c in d.components.items()}
        for qualified, value in (start_values or {}).items():
            component, variable, converted = d.start_value(qualified, value)
            starts[component.name][variable.name] = converted

        steps = int(round((stop_time - t0) / step))
        result = np.zeros(steps + 1, dtype=self.dtype)
        self.log.messages.clear()
        if self.runs:
            for name, fmu in self.fmus.items():
                self._call(name, "fmi2Reset", fmu.reset)
        self.runs += 1
        self.inputs = {(n, i): convert(c.variables[i].start if c.variables[i].start is not None else 0,
                                       c.variables[i], f"start value of {n}.{i}")
                       for n, c in d.components.items() for i, kind in c.connectors.items() if kind == "input"}

        for name, fmu in self.fmus.items():
            self._call(name, "fmi2SetupExperiment", fmu.setupExperiment, None, t0)
            for variable, value in starts[name].items():
                self._set(name, variable, value)
                if (name, variable) in self.inputs:
                    self.inputs[(name, variable)] = value
            self._call(name, "fmi2EnterInitializationMode", fmu.enterInitializationMode)
        self._settle()                               # consistent inputs at t0, in initialization mode
        for name, fmu in self.fmus.items():
            self._call(name, "fmi2ExitInitializationMode", fmu.exitInitializationMode)
        self._settle()
        self._record(result, 0, t0, self._outputs())

        grid = time_grid(t0, step, steps)
        for k in range(steps):
            t, h = grid[k], grid[k + 1] - grid[k]
            for name, fmu in self.fmus.items():     # plant first: SSP order
                self._call(name, f"fmi2DoStep at t = {t:g}", fmu.doStep, t, h)
            if coupling == "gauss-seidel":
                self._settle()
                outputs = self._outputs()
            else:
                outputs = self._outputs()            # read after the step, before any input changes
                for c in d.connections:
                    value = outputs[(c.start_element, c.start_connector)]
                    self._set(c.end_element, c.end_connector, value)
                    self.inputs[(c.end_element, c.end_connector)] = value
            self._record(result, k + 1, grid[k + 1], outputs)

        for name, fmu in self.fmus.items():
            self._call(name, "fmi2Terminate", fmu.terminate)
        return result

    def _settle(self) -> None:
        """Gauss-Seidel sweep: transfer every connection, each output read after the
        inputs it depends on are set."""
        for c in self.order:
            (value,) = self._get(c.start_element, [c.start_connector])
            self._set(c.end_element, c.end_connector, value)
            self.inputs[(c.end_element, c.end_connector)] = value

    def _outputs(self) -> dict:
        values = {}
        for name, component in self.description.components.items():
            outs = [n for n, kind in component.connectors.items() if kind != "input"]
            values.update({(name, n): v for n, v in zip(outs, self._get(name, outs))})
        return values

    def _record(self, result, row, t, outputs) -> None:
        result["time"][row] = t
        for (component, name), value in {**outputs, **self.inputs}.items():
            result[f"{component}.{name}"][row] = value

    def close(self) -> None:
        for fmu in self.fmus.values():
            try:
                fmu.freeInstance()
            except Exception:
                pass
        self.fmus = {}
        self.description.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def run_fmpy(ssp: Path | str | None = None, stop_time: float | None = None, step: float | None = None,
             start_values: dict | None = None, coupling: str = "gauss-seidel") -> np.ndarray:
    """One run of the FMPy master (see FmpyMaster.run); a numpy structured array."""
    with FmpyMaster(ssp) as master:
        return master.run(stop_time, step, start_values, coupling)


def run_libcosim(ssp: Path | str | None = None, stop_time: float | None = None, step: float | None = None,
                 start_values: dict | None = None) -> np.ndarray:
    """One run of libcosim on the same SSP (examples/engines/libcosim_runner.py)."""
    from engines.libcosim_runner import run_libcosim as run

    return run(ensure_ssp(ssp), stop_time, step, start_values)


def run_ecos(ssp: Path | str | None = None, stop_time: float | None = None, step: float | None = None,
             start_values: dict | None = None) -> np.ndarray:
    """One run of Ecos on the same SSP (examples/engines/ecos_runner.py)."""
    from engines.ecos_runner import run_ecos as run

    return run(ensure_ssp(ssp), stop_time, step, start_values)


def run_omsimulator(ssp: Path | str | None = None, stop_time: float | None = None, step: float | None = None,
                    start_values: dict | None = None) -> np.ndarray:
    """One run of an installed OMSimulator on the same SSP (examples/engines/omsimulator_runner.py);
    start values only as the SSP gives them."""
    from engines.omsimulator_runner import run_omsimulator as run

    if start_values:
        raise ValueError("--start is not supported with OMSimulator: it runs the SSP's own start values")
    return run(ensure_ssp(ssp), stop_time, step)[0]


def write_csv(result: np.ndarray, path: Path) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    names = result.dtype.names
    with open(path, "w") as f:
        f.write(",".join(names) + "\n")
        for row in result:
            f.write(",".join(repr(int(v)) if isinstance(v, (np.integer, np.bool_)) else repr(float(v))
                             for v in (row[n] for n in names)) + "\n")


def summary(result: np.ndarray, label: str) -> str:
    criterion = criterion_for(result.dtype.names)
    caught = criterion.catch_time(result)
    return (f"{label}: caught upright at t = {caught:.2f} s" if caught is not None else
            f"{label}: not caught upright by t = {result['time'][-1]:g} s") + (
        f", max |q1| = {np.max(np.abs(result['plant.q1'])):.3f} m, "
        f"max |tau1| = {np.max(np.abs(result['plant.tau1'])):.3f} N, "
        f"final q2 = {result['plant.q2'][-1]:+.4f} rad (wrapped {wrap(result['plant.q2'][-1]):+.2e}); "
        f"caught: {criterion.name}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--ssp", type=Path, default=None, help="SSP file (default: dist/CartPoleLoop.ssp)")
    parser.add_argument("--stop-time", type=float, default=None, help="default: the SSP's stopTime (10 s)")
    parser.add_argument("--step", type=float, default=None, help="communication step [s], default: the SSP's (0.01)")
    parser.add_argument("--start", action="append", default=[], metavar="NAME=VALUE",
                        help="start value override, repeatable: plant.q2=3.0")
    parser.add_argument("--coupling", choices=COUPLINGS, default="gauss-seidel")
    parser.add_argument("--engine", choices=("fmpy", "libcosim", "ecos", "omsimulator"), default="fmpy",
                        help="libcosim and Ecos always couple Jacobi-style (see above); omsimulator needs an "
                             "installed OMSimulator (on PATH or in $OMSIMULATOR)")
    parser.add_argument("--out", type=Path, default=None, help="write the results as CSV")
    args = parser.parse_args(argv)
    try:
        starts = parse_start(args.start)
        if args.engine in ("libcosim", "ecos", "omsimulator"):
            if args.coupling != "gauss-seidel":
                parser.error(f"--coupling applies to the FMPy master; {args.engine} has its own fixed-step algorithm")
            run, label = {"libcosim": (run_libcosim, "libcosim (jacobi)"), "ecos": (run_ecos, "Ecos (jacobi)"),
                          "omsimulator": (run_omsimulator, "OMSimulator")}[args.engine]
            result = run(args.ssp, args.stop_time, args.step, starts)
        else:
            result = run_fmpy(args.ssp, args.stop_time, args.step, starts, args.coupling)
            label = f"FMPy master ({args.coupling})"
    except (SspError, CoSimulationError, ValueError, FileNotFoundError, RuntimeError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    print(summary(result, label))
    if args.out:
        write_csv(result, args.out)
        print(f"wrote {args.out} ({len(result)} rows)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
