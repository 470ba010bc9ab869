"""Benchmarks of the CartPole FMU: `python build.py bench [options]` (or `make bench`).

Builds the FMUs, compiles bench/bench.c with the model's own sources (the FMU's
compiler flags), and measures, in one run so that ratios hold on a noisy machine:

  derivatives     ns per call (bench/bench.c: closed form, sc_forward_dynamics, the
                  FMI path; the double pendulum's chain of CartDoublePole, compiled for its
                  shape and for any shape) and instructions per call under callgrind,
                  counting only the function of interest (--toggle-collect), libm's sincos apart
  co-simulation   simulated s per wall s at 1 ms and 10 ms communication steps for both
                  integrators (explicit Dormand-Prince, CVODE BDF), their counters per
                  simulated s and error, RK4 at the explicit integrator's error, the stiff
                  case (fp = 1e5, m1 = 0.05) on both, and instructions per default 1 ms doStep
  FMPy            wall time of fmpy.simulate_fmu (ME with CVode, CS) over 10 s, and the
                  share of it spent inside FMU calls (every FMI function of the instance
                  wrapped with a timer; the ctypes call's own cost is measured on a
                  trivial FMI call and reported apart)
  sweep           simulations per second of the parameter sweep of examples/sweep.py
                  (cartpole_fmu/sweep_core.py), serial and on a LocalCluster of 2 worker processes

    --json [PATH]      the results as JSON (stdout, or PATH); always in build/bench/results.json
    --no-docs          leave docs/ alone (by default a full run writes docs/benchmarks.json and the
                       tables of docs/benchmarks.md, between <!-- bench:begin --> and <!-- bench:end -->)
    --render JSON      no measurement: rewrite docs/benchmarks.md's tables from a results file
    --quick            fewer repeats and sweep cases (a smoke test, never written to docs/)

tests/test_docs_figures.py checks that docs/benchmarks.md is markdown() of docs/benchmarks.json and
that every benchmark figure quoted in README.md and docs/ is that file's.

Nothing here is asserted by the test suite: these are measurements, not checks.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import platform
import re
import shutil
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Callable

import codegen
import fmi3_packaging
import toolchain
from buildconfig import BuildConfig, BuildError

ROOT = Path(__file__).resolve().parents[1]
BENCH_SRC = ROOT / "bench"
OUT = ROOT / "build" / "bench"
DOCS_PAGE = ROOT / "docs" / "benchmarks.md"      # its tables are markdown(DOCS_JSON), between BEGIN and END
DOCS_JSON = ROOT / "docs" / "benchmarks.json"   # the committed results of the last full run
BEGIN, END = "<!-- bench:begin -->", "<!-- bench:end -->"
CALLGRIND_CALLS = 10000          # chained calls counted per variant (a 10 s swing at 1 ms)
# instructions per derivative call of generic rigid-body libraries on this system, as quoted in the issue
PEERS = [("Pinocchio: bias + CRBA + Cholesky", 3100), ("MuJoCo `mj_forward`", 9500)]
VARIANTS = {                     # bench --calls VARIANT: the functions callgrind counts
    "closed_form": ["cf_forward_dynamics"],
    "newton_euler": ["cartpole_forward_dynamics"],
    "newton_euler_rod": ["cartpole_rod_forward_dynamics"],
    "newton_euler_any_shape": ["sc_forward_dynamics"],
    "fmi2": ["fmi2SetContinuousStates", "fmi2GetDerivatives"],
    "double_pole": ["cartdoublepole_forward_dynamics"],
    "double_pole_any_shape": ["sc_forward_dynamics"],
    "cs_step": ["fmi2DoStep"],   # one default 1 ms Co-Simulation step, everything inside it
}


def say(message: str) -> None:
    print(f"[bench] {message}", file=sys.stderr, flush=True)


# ---------------------------------------------------------------------------
# the C benchmark
# ---------------------------------------------------------------------------


def compile_bench(config: BuildConfig) -> Path:
    """bench/bench.c + bench/closed_form.c + the CartPole FMU's sources and the other models'
    chains (ModelBuild.chain), with the flags of the shipped binary (CVODE linked in)."""
    model = config.model("CartPole")
    gen_dir = OUT / "gen"
    codegen.generate(model.xml, gen_dir)
    sources = fmi3_packaging.binary_sources(model.sources(gen_dir), model.needs_cvode)
    sundials_include, archives = toolchain.sundials()
    chains = [other.folder / other.chain[0] for other in config.models if other.chain and other is not model]
    includes = [f"-I{d}" for d in [BENCH_SRC, gen_dir, *model.source_dirs, *(c.parent for c in chains),
                                   config.fmi_include]]
    if sundials_include != Path("/usr/include"):
        includes.append(f"-I{sundials_include}")
    exe = OUT / "bench"
    cmd = [config.cc, *config.cflags, *includes, str(BENCH_SRC / "bench.c"), str(BENCH_SRC / "closed_form.c"),
           *map(str, sources), *map(str, chains), "-o", str(exe), *map(str, archives), "-lm"]
    subprocess.run(cmd, check=True, cwd=ROOT)
    say(f"compiled {exe.relative_to(ROOT)} from bench/ and {len(sources)} FMU sources")
    return exe


def run_bench(exe: Path, repeats: int) -> dict:
    out = subprocess.run([str(exe), "--json", "--repeats", str(repeats)], check=True, capture_output=True,
                         text=True).stdout
    return json.loads(out)


def callgrind_costs(path: Path) -> dict[str, int]:
    """Exclusive instruction counts per function of a callgrind output file."""
    names: dict[str, str] = {}
    costs: dict[str, int] = {}
    current, skip = "", False
    for line in path.read_text().splitlines():
        if line.startswith("fn="):
            m = re.match(r"\((\d+)\)\s*(.*)", line[3:])
            if m:
                if m.group(2):
                    names[m.group(1)] = m.group(2)
                current = names.get(m.group(1), "")
            else:
                current = line[3:]
            continue
        if line.startswith("cfn="):
            m = re.match(r"\((\d+)\)\s*(.*)", line[4:])
            if m and m.group(2):
                names[m.group(1)] = m.group(2)
            continue
        if line.startswith("calls="):
            skip = True   # the next cost line is the inclusive cost of that call
            continue
        if line[:1] in "0123456789+-*" and line:
            fields = line.split()
            if skip:
                skip = False
                continue
            if len(fields) >= 2 and current:
                costs[current] = costs.get(current, 0) + int(fields[-1])
    return costs


def count_instructions(exe: Path) -> dict | None:
    """Instructions per call of each variant, only inside its functions, and how many
    of them libm's sin/cos take."""
    valgrind = shutil.which("valgrind")
    if valgrind is None:
        say("valgrind not found (Debian: apt-get install valgrind): no instruction counts")
        return None
    result = {}
    for variant, functions in VARIANTS.items():
        out = OUT / f"callgrind.{variant}.out"
        toggles = [f"--toggle-collect={f}" for f in functions]
        subprocess.run([valgrind, "--tool=callgrind", f"--callgrind-out-file={out}", *toggles, str(exe),
                        "--calls", variant, str(CALLGRIND_CALLS)], check=True, capture_output=True)
        costs = callgrind_costs(out)
        total = sum(costs.values())
        trig = sum(c for f, c in costs.items() if re.search(r"sincos|(^|_)(sin|cos)(_|$)", f))
        result[variant] = {"instructions_per_call": total / CALLGRIND_CALLS,
                           "sincos_per_call": trig / CALLGRIND_CALLS}
    version = subprocess.run([valgrind, "--version"], capture_output=True, text=True).stdout.strip()
    return {"calls": CALLGRIND_CALLS, "valgrind": version, "variants": result}


# ---------------------------------------------------------------------------
# FMPy end to end
# ---------------------------------------------------------------------------


class _Timed:
    """An FMI function of an FMPy instance, with the time spent in its calls."""

    def __init__(self, function, totals: list):
        self.function, self.totals = function, totals
        self.restype, self.argtypes = function.restype, function.argtypes
        self.argnames = getattr(function, "argnames", None)

    def __call__(self, *args):
        t0 = time.perf_counter_ns()
        result = self.function(*args)
        self.totals[0] += time.perf_counter_ns() - t0
        self.totals[1] += 1
        return result


def _simulate_timed(fmu_path: Path, fmi_type: str, **options) -> tuple[float, float, int]:
    """One simulate_fmu on an instance whose FMI functions are all timed: (wall s of
    simulate_fmu, s inside FMI calls, number of FMI calls)."""
    from fmpy import extract, instantiate_fmu, read_model_description, simulate_fmu

    unzipdir = extract(str(fmu_path))
    try:
        description = read_model_description(unzipdir)
        fmu = instantiate_fmu(unzipdir, description, fmi_type)
        totals = [0, 0]
        for name, function in list(fmu._functions.items()):
            fmu._functions[name] = _Timed(function, totals)
        t0 = time.perf_counter()
        simulate_fmu(unzipdir, model_description=description, fmu_instance=fmu, fmi_type=fmi_type, **options)
        wall = time.perf_counter() - t0
        fmu.freeInstance()
        return wall, totals[0] * 1e-9, totals[1]
    finally:
        shutil.rmtree(unzipdir, ignore_errors=True)


def _ctypes_call_cost(fmu_path: Path, calls: int = 20000) -> float:
    """Seconds per timed call of a trivial FMI function (fmi2GetTypesPlatform): what the
    timer and the ctypes call add to every FMI call, beyond the FMU's own work."""
    from fmpy import extract, instantiate_fmu, read_model_description

    unzipdir = extract(str(fmu_path))
    try:
        description = read_model_description(unzipdir)
        fmu = instantiate_fmu(unzipdir, description, "ModelExchange")
        totals = [0, 0]
        timed = _Timed(fmu._functions["fmi2GetTypesPlatform"], totals)
        for _ in range(calls):
            timed()
        fmu.freeInstance()
        return totals[0] * 1e-9 / calls
    finally:
        shutil.rmtree(unzipdir, ignore_errors=True)


def fmpy_end_to_end(fmu_path: Path, repeats: int) -> list[dict]:
    from fmpy import simulate_fmu

    runs = [
        ("ModelExchange", "ME, FMPy CVode rtol 1e-5 (its default)", {"relative_tolerance": None}),
        ("ModelExchange", "ME, FMPy CVode rtol 1e-10", {"relative_tolerance": 1e-10}),
        ("CoSimulation", "CS, the FMU's explicit integrator (rtol 1e-12)", {}),
    ]
    per_call = _ctypes_call_cost(fmu_path)
    rows = []
    for fmi_type, label, extra in runs:
        options = dict(stop_time=10.0, output_interval=0.01, **extra)
        walls = []
        for _ in range(repeats):
            t0 = time.perf_counter()
            simulate_fmu(str(fmu_path), fmi_type=fmi_type, **options)
            walls.append(time.perf_counter() - t0)
        timed_wall, inside, calls = _simulate_timed(fmu_path, fmi_type, **options)
        rows.append({
            "interface": fmi_type, "label": label, "wall_s": statistics.median(walls),
            "timed_wall_s": timed_wall, "fmi_calls": calls, "inside_s": inside,
            "inside_share": inside / timed_wall,
            "inside_share_without_ctypes": max(0.0, inside - calls * per_call) / timed_wall,
        })
        say(f"FMPy {label}: {rows[-1]['wall_s']:.3f} s, {100 * rows[-1]['inside_share']:.0f}% inside FMU calls")
    return [{"ctypes_call_s": per_call}, *rows]


# ---------------------------------------------------------------------------
# sweep throughput
# ---------------------------------------------------------------------------


# one process of the plain process pool that gives the machine's own parallel speed-up
_pool_simulator = None


def _pool_init(plant_fmu: str, controller_fmu: str) -> None:
    global _pool_simulator
    from cartpole_fmu import sweep_core

    _pool_simulator = sweep_core.Simulator(plant_fmu, controller_fmu)


def _pool_run(cases: list, settings) -> list:
    return [_pool_simulator.run(case, settings) for case in cases]


def _pool_wait(seconds: float) -> None:
    time.sleep(seconds)


def sweep_throughput(cases_count: int, workers: int = 2, rounds: int = 3) -> dict | None:
    """Simulations per second of the same closed-loop cases: serial, on a LocalCluster, and
    on a plain process pool (no dask, the cases split evenly, no scheduling): the speed-up
    this machine gives two busy processes at all, so that dask's share of the loss shows.
    Alternating rounds, best of each: a load that comes and goes hits all three."""
    try:
        import distributed  # noqa: F401
    except ImportError:
        say("dask.distributed is not installed: no sweep throughput")
        return None
    import multiprocessing

    from cartpole_fmu import sweep_core as sweep
    from distributed import Client, LocalCluster

    axes = {"m2": list(_linspace(0.2, 1.4, max(1, cases_count // 5))), "l": list(_linspace(0.3, 1.2, 5))}
    cases = sweep.grid_cases(axes)[:cases_count]
    settings = sweep.Settings(loop="closed", stop_time=10.0, step=0.01)
    t0 = time.perf_counter()
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=":0")
    client = Client(cluster)
    startup = time.perf_counter() - t0
    pool = multiprocessing.get_context("spawn").Pool(workers, _pool_init,
                                                    (str(sweep.PLANT_FMU), str(sweep.CONTROLLER_FMU)))
    load = os.getloadavg()[0]   # other processes' load: it slows the parallel runs first
    walls: dict[str, list[float]] = {"serial": [], "dask": [], "pool": []}
    same = True
    try:
        # warm up: the plugin ships the FMUs, each worker extracts and instantiates them once;
        # the pool's processes do the same in their initializer
        sweep.run_distributed(cases[:2 * workers], settings, client=client, progress=False)
        pool.map(_pool_wait, [1.0] * workers, chunksize=1)
        for _ in range(rounds):
            t0 = time.perf_counter()
            serial = sweep.run_serial(cases, settings)
            walls["serial"].append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            parallel = sweep.run_distributed(cases, settings, client=client, progress=False)
            walls["dask"].append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            pool.starmap(_pool_run, [(cases[k::workers], settings) for k in range(workers)], chunksize=1)
            walls["pool"].append(time.perf_counter() - t0)
            same = same and all(_same_row(a, b) for a, b in zip(serial, parallel))
    finally:
        pool.terminate()
        client.close()
        cluster.close()
    # best of the rounds: other processes only ever slow a round down
    best = {k: min(v) for k, v in walls.items()}
    result = {"cases": len(cases), "rounds": rounds, "loop": "closed", "stop_time": settings.stop_time,
              "step": settings.step, "serial_per_s": len(cases) / best["serial"], "workers": workers,
              "parallel_per_s": len(cases) / best["dask"], "speedup": best["serial"] / best["dask"],
              "pool_per_s": len(cases) / best["pool"], "pool_speedup": best["serial"] / best["pool"],
              "cluster_startup_s": startup, "identical_results": same, "load_average": load}
    say(f"sweep: {result['serial_per_s']:.2f}/s serial, {result['parallel_per_s']:.2f}/s on {workers} dask workers "
        f"({result['speedup']:.2f}x), {result['pool_per_s']:.2f}/s on {workers} plain processes "
        f"({result['pool_speedup']:.2f}x), identical: {same}")
    return result


def _linspace(a: float, b: float, n: int):
    return [a + (b - a) * k / (n - 1) for k in range(n)] if n > 1 else [a]


def _same_row(a: dict, b: dict) -> bool:
    import math

    return all(a[k] == b[k] or (isinstance(a[k], float) and math.isnan(a[k]) and math.isnan(b[k])) for k in a)


# ---------------------------------------------------------------------------
# machine, table, docs/benchmarks.md
# ---------------------------------------------------------------------------


def machine(config: BuildConfig) -> dict:
    cpu = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    cc = subprocess.run([config.cc, "--version"], capture_output=True, text=True).stdout.splitlines()[0]
    versions = {}
    for package in ("fmpy", "numpy", "dask", "distributed"):
        try:
            from importlib.metadata import version

            versions[package] = version(package)
        except Exception:
            pass
    return {"cpu": cpu, "cores": os.cpu_count(), "load_average": os.getloadavg()[0], "compiler": cc,
            "cflags": " ".join(config.cflags),
            "python": platform.python_version(), "kernel": platform.release(), "packages": versions,
            "date": time.strftime("%Y-%m-%d")}


def double_pole_table(ns: dict, cg: dict) -> list[str]:
    """The double pendulum's derivative evaluation (CartDoublePole's chain, 3 joints) beside the
    cart-pole's same path with a rod (its pole is a rigid body too), and the peers' quoted figures."""
    if "double_pole" not in ns:
        return []
    peers = " | ".join(f"× {label.split(':')[0]} (~{ins}, quoted)" for label, ins in PEERS)
    lines = [f"| double pendulum on a cart (`CartDoublePole`, 3 joints, both poles rods with end masses) | ns/call | "
             f"instructions/call | of them sin/cos | × the cart-pole's same path | {peers} |",
             "|---|---:|---:|---:|---:|" + "---:|" * len(PEERS)]
    rows = [("double_pole", "newton_euler_rod",
             "Newton–Euler for its shape (`cartdoublepole_forward_dynamics`, the FMU's)"),
            ("double_pole_any_shape", "newton_euler_any_shape", "Newton–Euler for any shape (`sc_forward_dynamics`)")]
    for key, cartpole_key, label in rows:
        c = cg.get(key, {})
        ins, base = c.get("instructions_per_call"), cg.get(cartpole_key, {}).get("instructions_per_call")
        cells = [f"{_f(ins / p if ins else None, '.2f')}" for _, p in PEERS]
        lines.append(f"| {label} | {ns[key]:.0f} | {_f(ins, '.0f')} | {_f(c.get('sincos_per_call'), '.0f')} | "
                     f"{_f(ins / base if ins and base else None, '.2f')} | " + " | ".join(cells) + " |")
    lines += ["", "The cart-pole's same path: `cartpole_rod_forward_dynamics` (its pole a rigid body with inertia, "
              "as both of these poles) and `sc_forward_dynamics` on the cart-pole. The peers' figures are quoted for "
              "the two-joint cart-pole, not measured here.", ""]
    return lines


def markdown(r: dict) -> str:
    m = r["machine"]
    lines = [f"Measured by `python build.py bench` on {m['date']}: {m['cpu']}, {m['cores']} cores, {m['compiler']} "
             f"(`{m['cflags']}`), Python {m['python']}, "
             + ", ".join(f"{k} {v}" for k, v in m["packages"].items())
             + (f", {r['callgrind']['valgrind']}" if r.get("callgrind") else "")
             + f"; load average {m['load_average']:.1f} at the start.", ""]

    # derivatives
    ns = r["c"]["derivatives_ns_per_call"]
    cg = (r.get("callgrind") or {}).get("variants", {})
    base_i = cg.get("closed_form", {}).get("instructions_per_call")
    lines += ["| derivative evaluation (chained calls) | ns/call | instructions/call | of them sin/cos | "
              "× closed form (instructions) |", "|---|---:|---:|---:|---:|"]
    labels = {"closed_form": "closed form of docs/model.md (`bench/closed_form.c`)",
              "newton_euler": "Newton–Euler for the cart-pole's shape (`cartpole_forward_dynamics`, the FMU's)",
              "newton_euler_rod": "the same with a rod of 0.1 kg (`cartpole_rod_forward_dynamics`, the FMU's when "
                                  "`m_rod > 0`)",
              "newton_euler_any_shape": "Newton–Euler for any shape (`sc_forward_dynamics`)",
              "fmi2": "FMI: `fmi2SetContinuousStates` + `fmi2GetDerivatives`"}
    for key, label in labels.items():
        c = cg.get(key, {})
        ins = c.get("instructions_per_call")
        lines.append(f"| {label} | {ns[key]:.0f} | {_f(ins, '.0f')} | {_f(c.get('sincos_per_call'), '.0f')} | "
                     f"{_f(ins / base_i if ins and base_i else None, '.2f')} |")
    # peers: figures quoted by the project's issue for this 2-joint system, not measured here
    for label, ins in PEERS:
        lines.append(f"| {label} (quoted, not measured here) | | ~{ins} | | "
                     f"{_f(ins / base_i if base_i else None, '.1f')} |")
    lines.append("")
    lines += double_pole_table(ns, cg)

    # co-simulation
    ref = r["c"]["reference"]
    step_i = cg.get("cs_step", {}).get("instructions_per_call")
    lines += [f"| Co-Simulation (rtol {r['c']['rtol']:g}) | simulated s / wall s | integrator steps / sim s | "
              "rejected / sim s | RHS / sim s | Jacobians / sim s | error at 10 s |",
              "|---|---:|---:|---:|---:|---:|---:|"]
    names = {"explicit": "`integrator = 1` (explicit, Dormand–Prince 5(4))",
             "cvode": "`integrator = 2` (cvode, CVODE BDF)"}
    for cs in r["c"]["cosimulation"]:
        what = ("10 s swing" if cs["case"] == "swing"
                else f"stiff: fp = {cs['fp']:g}, m1 = {cs['m1']:g}, {cs['stop']:g} s")
        lines.append(f"| {what}, {names[cs['integrator']]}, h = {cs['h'] * 1000:g} ms | {cs['sim_s_per_wall_s']:.0f} | "
                     f"{cs['steps_per_s']:.0f} | {cs['rejected_per_s']:.0f} | {cs['rhs_per_s']:.0f} | "
                     f"{cs['jacobians_per_s']:.0f} | {_f(cs.get('error'), '.1e')} |")
        k = cs.get("rk4")
        if k:
            lines.append(f"| RK4 on the FMI derivatives, h = {k['h'] * 1000:.3g} ms (error ≤ the row above) | "
                         f"{k['sim_s_per_wall_s']:.0f} | {1 / k['h']:.0f} | – | {k['rhs_per_s']:.0f} | – | "
                         f"{k['error']:.1e} |")
    rows = {(cs["case"], cs["integrator"], cs["h"]): cs for cs in r["c"]["cosimulation"]}
    speedup = rows[("swing", "explicit", 1e-3)]["sim_s_per_wall_s"] / rows[("swing", "cvode", 1e-3)]["sim_s_per_wall_s"]
    lines += ["", f"Error: max over the four states of |x(10 s) − x_ref(10 s)|, reference RK4 at h = {ref['h']:g} s "
              f"(its own error ~{ref['error_estimate']:.0e}, from halving the step). RK4 runs on the same FMI "
              "derivatives; its step is the largest 10 s / n with an error no larger than the explicit integrator's. "
              f"At 1 ms the default integrator simulates {speedup:.0f}× as fast as `integrator = 2`. "
              f"One default 1 ms `fmi2DoStep` costs {_f(step_i, '.0f')} instructions (callgrind, everything inside "
              f"the call), {_f(step_i / base_i if step_i and base_i else None, '.1f')}× one closed-form derivative. "
              "In the stiff case the two integrators' final states differ by "
              f"{r['c']['stiff_difference']:.1e}.", ""]

    # FMPy
    f = [row for row in r.get("fmpy", []) if "label" in row]
    if f:
        per_call = r["fmpy"][0]["ctypes_call_s"]
        lines += ["| FMPy `simulate_fmu`, 10 s, output every 10 ms | wall s | FMI calls | inside FMU calls | "
                  "without the ctypes call |", "|---|---:|---:|---:|---:|"]
        for row in f:
            lines.append(f"| {row['label']} | {row['wall_s']:.3f} | {row['fmi_calls']} | "
                         f"{100 * row['inside_share']:.0f}% | {100 * row['inside_share_without_ctypes']:.0f}% |")
        lines += ["", "Inside FMU calls: every FMI function of the FMPy instance wrapped with a timer "
                  "(`perf_counter_ns` around the ctypes call), as a share of that run's wall time; the last column "
                  f"subtracts the cost of a timed trivial FMI call ({per_call * 1e6:.2f} µs) from every call. "
                  "Wall s: plain `simulate_fmu` on the .fmu (extraction and instantiation included), median.", ""]

    # sweep
    s = r.get("sweep")
    if s:
        lines += [f"| sweep (`examples/sweep.py`), {s['cases']} closed-loop runs of {s['stop_time']:g} s, "
                  f"h = {s['step'] * 1000:g} ms (best of {s['rounds']} alternating rounds) | simulations / s | "
                  "speed-up |", "|---|---:|---:|",
                  f"| serial (one process) | {s['serial_per_s']:.2f} | 1.00 |",
                  f"| dask LocalCluster, {s['workers']} worker processes | {s['parallel_per_s']:.2f} | "
                  f"{s['speedup']:.2f} |"]
        if "pool_speedup" in s:
            lines.append(f"| for comparison: {s['workers']} plain processes, no dask, the cases split evenly | "
                         f"{s['pool_per_s']:.2f} | {s['pool_speedup']:.2f} |")
        lines += ["", f"The distributed results are {'identical to' if s['identical_results'] else 'NOT identical to'} "
                  f"the serial ones. Cluster start-up ({s['cluster_startup_s']:.1f} s) and a warm-up run (the "
                  "workers' one-time FMU extraction and instantiation) are not included; the sweep's default "
                  "batching (about 4 tasks per worker). The plain processes show what this machine gives two busy "
                  "processes at all; the gap to them is dask's own cost. "
                  f"Load average when the sweep started: {s['load_average']:.1f} (on {r['machine']['cores']} cores, "
                  "other processes take cores from the workers first).", ""]
    return "\n".join(lines)


def _f(value, spec: str) -> str:
    return "–" if value is None else format(value, spec)


def update_docs(results: dict, page: Path = DOCS_PAGE, results_file: Path = DOCS_JSON) -> None:
    """docs/benchmarks.json := results; docs/benchmarks.md's tables := markdown(results)."""
    results_file.write_text(json.dumps(results, indent=2) + "\n")
    text = page.read_text()
    if BEGIN not in text or END not in text:
        raise BuildError(f"{page.relative_to(ROOT)} has no {BEGIN} ... {END} block for the tables")
    block = f"{BEGIN}\n{markdown(results).rstrip()}\n{END}"
    page.write_text(re.sub(re.escape(BEGIN) + r".*?" + re.escape(END), lambda _: block, text, flags=re.S))
    say(f"updated {results_file.relative_to(ROOT)} and {page.relative_to(ROOT)}")


def main(argv: list[str], build_all: Callable[[], int], configure: Callable[[], BuildConfig]) -> int:
    """The benchmarks: `build_all()` first (build.py's whole build, 0 when it succeeded), then the
    measurements with `configure()`, the build's configuration."""
    parser = argparse.ArgumentParser(prog="build.py bench", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--json", nargs="?", const="-", metavar="PATH", help="write the results as JSON")
    parser.add_argument("--no-docs", action="store_true",
                        help="do not write docs/benchmarks.json and docs/benchmarks.md (a full run does)")
    parser.add_argument("--render", type=Path, metavar="JSON",
                        help="no measurement: docs/benchmarks.md's tables from this results file")
    parser.add_argument("--quick", action="store_true", help="fewer repeats (a smoke test)")
    parser.add_argument("--sweep-cases", type=int, default=60)
    parser.add_argument("--sweep-rounds", type=int, default=3)
    args = parser.parse_args(argv)
    if args.render:
        try:
            update_docs(json.loads(args.render.read_text()), results_file=DOCS_JSON)
        except (OSError, ValueError, KeyError, BuildError) as e:
            print(f"[bench] error: {e}", file=sys.stderr)
            return 1
        return 0

    with contextlib.redirect_stdout(sys.stderr):   # stdout is for the table or the JSON
        if build_all() != 0:
            return 1
    OUT.mkdir(parents=True, exist_ok=True)
    try:
        config = configure()
        exe = compile_bench(config)
    except (BuildError, subprocess.CalledProcessError) as e:
        print(f"[bench] error: {e}", file=sys.stderr)
        return 1
    repeats = 5 if args.quick else 21
    say("C benchmark: derivatives, co-simulation, RK4")
    results = {"machine": machine(config), "c": run_bench(exe, repeats)}
    say("callgrind: instructions per call")
    results["callgrind"] = count_instructions(exe)
    say("FMPy end to end")
    results["fmpy"] = fmpy_end_to_end(config.dist / "CartPole.fmu", 1 if args.quick else 3)
    say("sweep throughput")
    results["sweep"] = sweep_throughput(8 if args.quick else args.sweep_cases, rounds=1 if args.quick else args.sweep_rounds)

    (OUT / "results.json").write_text(json.dumps(results, indent=2))
    table = markdown(results)
    if args.json == "-":
        print(json.dumps(results, indent=2))
    else:
        print(table)
        if args.json:
            Path(args.json).write_text(json.dumps(results, indent=2))
    if args.quick:
        say("--quick results are not written to docs/")
    elif not args.no_docs:
        update_docs(results)
    return 0
