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
each FMU once and reuses the instances with fmi2Reset for all its runs. The code of the
runs (cartpole_fmu/sweep_core.py, which this script drives) travels by value (cloudpickle), so
workers need only fmpy and numpy installed. A distributed run returns exactly the numbers of
a serial run of the same cases.
"""

from __future__ import annotations

import argparse
import csv
import sys
import time
from pathlib import Path

import numpy as np

# the runs themselves (cartpole_fmu/sweep_core.py) and the upright criterion (cartpole_fmu/upright.py); the names
# not used here are this script's API too (tests/test_sweep.py)
from cartpole_fmu.sweep_core import (CONTROLLER_FMU, DEFAULTS, PARAMETERS, PLANT_FMU, RESULT_FIELDS,  # noqa: F401
                                     STATES, TASKS_PER_WORKER, Settings, Simulator, grid_cases, random_cases,
                                     run_distributed, run_serial)
from cartpole_fmu.upright import CATCH_ANGLE, CATCH_RATE, wrap  # noqa: F401

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent


# ---------------------------------------------------------------------------
# cases from the command line, output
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
