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
    # the controller's force limit, both signs, labelled above the upper and below the lower line
    for sign in (1, -1):
        axes[2].axhline(sign * u_max, color="tab:red", lw=0.7, ls=":")
        axes[2].annotate(f"{'+' if sign > 0 else '−'}u_max = {'+' if sign > 0 else '−'}{u_max:g} N", (0.995, sign * u_max),
                         xycoords=("axes fraction", "data"), xytext=(0, 2 * sign), textcoords="offset points",
                         ha="right", va="bottom" if sign > 0 else "top", fontsize=8, color="tab:red")
    axes[2].set_ylim(-1.35 * u_max, 1.35 * u_max)
    axes[-1].set_xlabel("time [s]" + (f"   (dashed: caught upright at {caught:.2f} s)" if caught is not None else ""))
    fig.suptitle(title)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)


# GIF frame colours: palette slots after the background's
CART, ROD, TIP, TEXT, BALANCE = (31, 119, 180), (0, 0, 0), (214, 39, 40), (0, 0, 0), (44, 160, 44)


def _font(size: int):
    """matplotlib's own DejaVu Sans, so the GIF's text matches the plot's, at a legible size."""
    from PIL import ImageFont
    return ImageFont.truetype(str(Path(matplotlib.get_data_path()) / "fonts" / "ttf" / "DejaVuSans.ttf"), size)


def animate(result: np.ndarray, l: float, path: Path, fps: int = 20, width: int = 800) -> int:
    """The cart and the pole, one frame every 1/fps s, as a GIF `width` pixels wide.

    matplotlib draws the still parts once (axes in m, the rail, the grid); each frame is that
    picture with the cart, rod, tip and time drawn on it by Pillow in fixed palette colours, so a
    frame costs a copy and four shapes instead of a matplotlib render and a colour quantization."""
    from PIL import Image, ImageDraw
    t = result["time"]
    # the first sample at each frame time (to within 1 ns: the times are sums of steps)
    frames = np.searchsorted(t, np.arange(t[0], t[-1] + 1e-9, 1.0 / fps) - 1e-9)
    q1, q2, mode = result["plant.q1"], result["plant.q2"], result["controller.mode"]
    span = max(1.0, float(np.max(np.abs(q1))) + l + 0.2)
    dpi = 100
    fig, ax = plt.subplots(figsize=(width / dpi, width / dpi / 2), dpi=dpi)
    ax.set_xlim(-span, span)
    ax.set_ylim(-l - 0.3, l + 0.3)
    ax.set_aspect("equal")
    ax.axhline(0, color="gray", lw=1)
    ax.grid(True, alpha=0.3)
    ax.set_xlabel("position along the rail [m]")
    ax.set_ylabel("height above the pivot [m]")
    fig.tight_layout()
    fig.canvas.draw()
    rgba = np.asarray(fig.canvas.buffer_rgba())
    size = (rgba.shape[1], rgba.shape[0])
    to_pixels = ax.transData.transform
    bbox = ax.get_window_extent()
    plt.close(fig)

    # the background with few enough colours that the moving parts get palette slots of their own
    background = Image.fromarray(rgba[..., :3]).quantize(colors=250, dither=Image.Dither.NONE)
    palette = background.getpalette()[:250 * 3]
    colours = [CART, ROD, TIP, TEXT, BALANCE]
    palette += [c for colour in colours for c in colour]
    background.putpalette(palette)
    cart_i, rod_i, tip_i, text_i, balance_i = range(250, 250 + len(colours))

    def px(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        p = to_pixels(np.column_stack([x, y]))
        return p[:, 0], size[1] - p[:, 1]   # Pillow counts rows from the top

    scale = (to_pixels([[1.0, 0.0]]) - to_pixels([[0.0, 0.0]]))[0, 0]   # pixels per metre
    cart_x, cart_y = px(q1[frames], np.zeros(len(frames)))
    tip_x, tip_y = px(q1[frames] + l * np.sin(q2[frames]), l * np.cos(q2[frames]))
    half_w, half_h, radius = 0.15 * scale, 0.075 * scale, max(4.0, 0.04 * scale)
    rod_w = max(4, round(0.02 * scale))
    font = _font(max(14, width // 45))
    clip = (bbox.x0, size[1] - bbox.y1, bbox.x1, size[1] - bbox.y0)   # the axes, in Pillow's rows

    images = []
    for k, i in enumerate(frames):
        image = background.copy()
        draw = ImageDraw.Draw(image)
        cx, cy, tx, ty = cart_x[k], cart_y[k], tip_x[k], tip_y[k]
        draw.rectangle([cx - half_w, cy - half_h, cx + half_w, cy + half_h], fill=cart_i)
        draw.line([(cx, cy), (tx, ty)], fill=rod_i, width=rod_w)
        draw.ellipse([tx - radius, ty - radius, tx + radius, ty + radius], fill=tip_i)
        balancing = bool(mode[i])
        draw.text((clip[0] + 10, clip[1] + 6), f"t = {t[i]:5.2f} s", fill=text_i, font=font)
        draw.text((clip[0] + 10 + font.getlength("t = 00.00 s   "), clip[1] + 6),
                  "balance" if balancing else "swing-up", fill=balance_i if balancing else text_i, font=font)
        images.append(image)
    path.parent.mkdir(parents=True, exist_ok=True)
    images[0].save(path, save_all=True, append_images=images[1:], duration=round(1000 / fps), loop=0)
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
