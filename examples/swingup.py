#!/usr/bin/env python3
"""Swing the pendulum up from hanging at rest and balance it: the closed loop of
dist/CartPoleLoop.ssp (plant + controller, 10 ms steps), co-simulated by the FMPy
master of examples/cosim.py. Prints when the pendulum was caught upright (the first
time from which |wrap(q2)| < 0.02 rad and |qd2| < 0.05 rad/s hold to the end) and writes

    out/swingup.png   q1, q2, tau1 and the controller mode over time
    out/swingup.gif   an animation of the cart and the swinging pole (20 fps)

    python examples/swingup.py [--stop-time 10] [--coupling gauss-seidel|jacobi]
                               [--engine fmpy|libcosim] [--start plant.q2=3.0 ...] [--out out]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.animation import FuncAnimation, PillowWriter  # noqa: E402

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
import cosim  # noqa: E402  (examples/cosim.py)


def plot(result: np.ndarray, caught: float | None, u_max: float, path: Path, title: str) -> None:
    t = result["time"]
    fig, axes = plt.subplots(4, 1, sharex=True, figsize=(8, 8))
    series = [
        ("plant.q1", "q1 [m]", "cart position"),
        ("plant.q2", "q2 [rad]", "pole angle, 0 = upright (unwrapped)"),
        ("plant.tau1", "tau1 [N]", "force on the cart"),
        ("controller.mode", "mode", "controller mode: 0 swing-up, 1 balance"),
    ]
    for ax, (name, label, what) in zip(axes, series):
        if name == "controller.mode":
            ax.step(t, result[name], where="post")
            ax.set_yticks([0, 1])
        else:
            ax.plot(t, result[name])
        ax.set_ylabel(label)
        ax.set_title(what, fontsize=9, loc="left")
        ax.grid(True, alpha=0.3)
        if caught is not None:
            ax.axvline(caught, color="tab:green", ls="--", lw=1)
    low, high = np.min(result["plant.q2"]), np.max(result["plant.q2"])
    for k in range(int(np.ceil(low / (2 * np.pi))), int(np.floor(high / (2 * np.pi))) + 1):
        axes[1].axhline(2 * np.pi * k, color="gray", lw=0.5)   # upright
    axes[2].axhline(u_max, color="tab:red", lw=0.7, ls=":")
    axes[2].axhline(-u_max, color="tab:red", lw=0.7, ls=":")
    axes[-1].set_xlabel("time [s]" + (f"   (dashed: caught upright at {caught:.2f} s)" if caught is not None else ""))
    fig.suptitle(title)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)


def animate(result: np.ndarray, l: float, path: Path, fps: int = 20, dpi: int = 60) -> int:
    t = result["time"]
    frames = np.searchsorted(t, np.arange(t[0], t[-1] + 1e-9, 1.0 / fps))
    q1, q2 = result["plant.q1"], result["plant.q2"]
    span = max(1.0, float(np.max(np.abs(q1))) + l + 0.2)
    fig, ax = plt.subplots(figsize=(6, 3))
    ax.set_xlim(-span, span)
    ax.set_ylim(-l - 0.3, l + 0.3)
    ax.set_aspect("equal")
    ax.axhline(0, color="gray", lw=1)
    cart = plt.Rectangle((0, 0), 0.3, 0.15, color="tab:blue")
    ax.add_patch(cart)
    (rod,) = ax.plot([], [], "-", color="k", lw=2)
    (tip,) = ax.plot([], [], "o", color="tab:red", ms=8)
    label = ax.text(0.02, 0.92, "", transform=ax.transAxes, fontsize=8)
    mode = result["controller.mode"]

    def draw(i):
        x, th = q1[i], q2[i]
        cart.set_xy((x - 0.15, -0.075))
        tx, ty = x + l * np.sin(th), l * np.cos(th)
        rod.set_data([x, tx], [0, ty])
        tip.set_data([tx], [ty])
        label.set_text(f"t = {t[i]:4.2f} s   {'balance' if mode[i] else 'swing-up'}")
        return cart, rod, tip, label

    animation = FuncAnimation(fig, draw, frames=frames, blit=True)
    path.parent.mkdir(parents=True, exist_ok=True)
    animation.save(path, writer=PillowWriter(fps=fps), dpi=dpi)
    plt.close(fig)
    return len(frames)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--ssp", type=Path, default=None, help="default: dist/CartPoleLoop.ssp")
    parser.add_argument("--stop-time", type=float, default=10.0)
    parser.add_argument("--step", type=float, default=None, help="default: the SSP's (0.01 s)")
    parser.add_argument("--coupling", choices=cosim.COUPLINGS, default="gauss-seidel")
    parser.add_argument("--engine", choices=("fmpy", "libcosim"), default="fmpy")
    parser.add_argument("--start", action="append", default=[], metavar="NAME=VALUE")
    parser.add_argument("--out", type=Path, default=HERE.parent / "out")
    args = parser.parse_args(argv)
    try:
        starts = cosim.parse_start(args.start)
        if args.engine == "libcosim":
            result = cosim.run_libcosim(args.ssp, args.stop_time, args.step, starts)
            label = "libcosim (jacobi)"
        else:
            result = cosim.run_fmpy(args.ssp, args.stop_time, args.step, starts, args.coupling)
            label = f"FMPy master ({args.coupling})"
    except (cosim.SspError, cosim.CoSimulationError, ValueError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1

    description = cosim.load_ssp(cosim.ensure_ssp(args.ssp))
    plant = description.component_with_model("CartPole")
    controller = description.component_with_model("CartPoleController")
    l = float(starts.get(f"{plant.name}.l", plant.start_values.get("l", plant.variables["l"].start)))
    u_max = float(starts.get(f"{controller.name}.u_max",
                             controller.start_values.get("u_max", controller.variables["u_max"].start)))
    description.close()

    caught = cosim.catch_time(result)
    print(cosim.summary(result, label))
    if caught is not None:
        print(f"caught upright at t = {caught:.2f} s")
    else:
        print("not caught upright")
    png, gif = args.out / "swingup.png", args.out / "swingup.gif"
    plot(result, caught, u_max, png, f"Cart-pole swing-up from hanging at rest: {label}")
    frames = animate(result, l, gif)
    print(f"wrote {png} and {gif} ({frames} frames, {gif.stat().st_size // 1024} KiB)")
    return 0 if caught is not None else 2


if __name__ == "__main__":
    sys.exit(main())
