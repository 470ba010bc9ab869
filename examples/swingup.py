#!/usr/bin/env python3
"""Swing the pendulum up from hanging at rest and balance it: the closed loop of
dist/CartPoleLoop.ssp (plant + controller, 10 ms steps), co-simulated by the FMPy
master of examples/cosim.py. Prints when the pendulum was caught upright (the first
time from which |wrap(q2)| < 0.02 rad and |qd2| < 0.05 rad/s hold to the end) and writes

    out/swingup.png   q1, q2, tau1 and the controller mode over time
    out/swingup.gif   an animation of the cart and the swinging pole (20 fps, 800 px wide, axes in m)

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

import cosim  # noqa: E402  (examples/cosim.py, beside this script)
from cart_drawing import Stage, font, frame_indices, save_figure, save_gif  # noqa: E402  (examples/cart_drawing.py)

HERE = Path(__file__).resolve().parent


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
    # the controller's force limit, both signs, labelled above the upper and below the lower line
    for sign in (1, -1):
        axes[2].axhline(sign * u_max, color="tab:red", lw=0.7, ls=":")
        axes[2].annotate(f"{'+' if sign > 0 else '−'}u_max = {'+' if sign > 0 else '−'}{u_max:g} N", (0.995, sign * u_max),
                         xycoords=("axes fraction", "data"), xytext=(0, 2 * sign), textcoords="offset points",
                         ha="right", va="bottom" if sign > 0 else "top", fontsize=8, color="tab:red")
    axes[2].set_ylim(-1.35 * u_max, 1.35 * u_max)
    axes[-1].set_xlabel("time [s]" + (f"   (dashed: caught upright at {caught:.2f} s)" if caught is not None else ""))
    save_figure(fig, title, path)


# GIF frame colours: palette slots after the background's
CART, ROD, TIP, TEXT, BALANCE = (31, 119, 180), (0, 0, 0), (214, 39, 40), (0, 0, 0), (44, 160, 44)


def animate(result: np.ndarray, l: float, path: Path, fps: int = 20, width: int = 800) -> int:
    """The cart and the pole, one frame every 1/fps s, as a GIF `width` pixels wide
    (examples/cart_drawing.py: the still parts drawn once, the cart, rod, tip and time on copies)."""
    from PIL import ImageDraw
    t = result["time"]
    frames = frame_indices(t, fps)
    q1, q2, mode = result["plant.q1"], result["plant.q2"], result["controller.mode"]
    span = max(1.0, float(np.max(np.abs(q1))) + l + 0.2)
    stage = Stage((-span, span), (-l - 0.3, l + 0.3), (width / 100, width / 100 / 2), "height above the pivot [m]",
                  [CART, ROD, TIP, TEXT, BALANCE])
    cart_i, rod_i, tip_i, text_i, balance_i = stage.slots

    scale = stage.scale
    cart_x, cart_y = stage.px(q1[frames], np.zeros(len(frames)))
    tip_x, tip_y = stage.px(q1[frames] + l * np.sin(q2[frames]), l * np.cos(q2[frames]))
    half_w, half_h, radius = 0.15 * scale, 0.075 * scale, max(4.0, 0.04 * scale)
    rod_w = max(4, round(0.02 * scale))
    text_font = font(max(14, width // 45))
    x0, y0 = stage.corner

    images = []
    for k, i in enumerate(frames):
        image = stage.background.copy()
        draw = ImageDraw.Draw(image)
        cx, cy, tx, ty = cart_x[k], cart_y[k], tip_x[k], tip_y[k]
        draw.rectangle([cx - half_w, cy - half_h, cx + half_w, cy + half_h], fill=cart_i)
        draw.line([(cx, cy), (tx, ty)], fill=rod_i, width=rod_w)
        draw.ellipse([tx - radius, ty - radius, tx + radius, ty + radius], fill=tip_i)
        balancing = bool(mode[i])
        draw.text((x0, y0), f"t = {t[i]:5.2f} s", fill=text_i, font=text_font)
        draw.text((x0 + text_font.getlength("t = 00.00 s   "), y0),
                  "balance" if balancing else "swing-up", fill=balance_i if balancing else text_i, font=text_font)
        images.append(image)
    save_gif(images, path, fps)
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
