#!/usr/bin/env python3
"""Simulate dist/CartPole.fmu with FMPy, in Model Exchange (FMPy's CVode) and in
Co-Simulation (the FMU's own integrator), from the default start just off upright:
the pendulum falls and swings. Prints a summary and writes out/cartpole.png.

    python examples/simulate.py [--fmu dist/CartPole.fmu] [--stop-time 10] [--out out]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from fmpy import simulate_fmu  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SIGNALS = [("q1", "cart position [m]"), ("q2", "pole angle [rad], 0 = upright"),
           ("qd1", "cart velocity [m/s]"), ("qd2", "pole rate [rad/s]"), ("E", "energy [J]")]


def simulate(fmu: Path, stop_time: float, step: float, start_values: dict | None = None) -> dict:
    """Both interfaces of the FMU over the same interval, as FMPy result arrays."""
    outputs = [name for name, _ in SIGNALS]
    return {
        "Model Exchange (FMPy CVode)": simulate_fmu(
            str(fmu), fmi_type="ModelExchange", stop_time=stop_time, output_interval=step,
            relative_tolerance=1e-12, start_values=start_values or {}, output=outputs),
        "Co-Simulation (integrator in the FMU)": simulate_fmu(
            str(fmu), fmi_type="CoSimulation", stop_time=stop_time, output_interval=step,
            start_values=start_values or {}, output=outputs),
    }


def summarize(results: dict) -> None:
    for label, r in results.items():
        energy_lost = r["E"][0] - r["E"][-1]
        print(f"{label}:")
        print(f"  final state at t = {r['time'][-1]:g} s: q1 = {r['q1'][-1]:+.6f} m, q2 = {r['q2'][-1]:+.6f} rad, "
              f"qd1 = {r['qd1'][-1]:+.6f} m/s, qd2 = {r['qd2'][-1]:+.6f} rad/s")
        print(f"  cart travel {np.ptp(r['q1']):.4f} m, energy {r['E'][0]:.6f} J -> {r['E'][-1]:.6f} J "
              f"({energy_lost:.6f} J lost to friction)")
    me, cs = results.values()
    gap = max(np.max(np.abs(me[n] - cs[n])) for n in ("q1", "q2", "qd1", "qd2"))
    print(f"largest difference between the two interfaces: {gap:.2e}")


def plot(results: dict, path: Path) -> None:
    fig, axes = plt.subplots(len(SIGNALS), 1, sharex=True, figsize=(8, 10))
    for (label, r), style in zip(results.items(), ("-", "--")):
        for ax, (name, title) in zip(axes, SIGNALS):
            ax.plot(r["time"], r[name], style, label=label)
            ax.set_ylabel(name)
            ax.set_title(title, fontsize=9, loc="left")
            ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=8)
    axes[-1].set_xlabel("time [s]")
    fig.suptitle("CartPole FMU: released just off upright")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--fmu", type=Path, default=ROOT / "dist" / "CartPole.fmu")
    parser.add_argument("--stop-time", type=float, default=10.0)
    parser.add_argument("--step", type=float, default=0.01, help="output / communication step [s]")
    parser.add_argument("--out", type=Path, default=ROOT / "out")
    args = parser.parse_args()

    results = simulate(args.fmu, args.stop_time, args.step)
    summarize(results)
    png = args.out / "cartpole.png"
    plot(results, png)
    print(f"wrote {png}")


if __name__ == "__main__":
    main()
