#!/usr/bin/env python3
"""The double inverted pendulum on a cart, balanced and falling.

Balanced: the closed loop of dist/CartDoublePoleLoop.ssp (CartDoublePole + its LQR
controller CartDoublePoleController, 10 ms steps, from q2 = 0.15, q3 = -0.1 rad), co-simulated
by the FMPy master of examples/cosim.py. Falling: the plant alone (FMPy's simulate_fmu,
Co-Simulation, the FMU's own integrator), no force, from the same state: both poles fall and
swing chaotically. Prints the balance figures (when both angles stay within 0.01 rad, the
largest cart excursion and force) and writes

    out/double.png           q2, q3, q1 and tau1 of the balance; q2, q3, q1 and E of the fall
    out/double_balance.gif   an animation of the balance (20 fps, 800 px wide, axes in m)
    out/double_fall.gif      an animation of the free fall, with the trace of the second pole's end

    python examples/double.py [--stop-time 10] [--fall-time 10] [--coupling gauss-seidel|jacobi]
                              [--start plant.q2=0.1 ...] [--out out]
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
from cartpole_fmu.loops import DOUBLE_POLE_LOOP  # noqa: E402

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

DEFAULT_SSP = ROOT / "dist" / "CartDoublePoleLoop.ssp"
SETTLE_ANGLE = DOUBLE_POLE_LOOP.catch.angle_limit   # rad: both angles within this count as settled
STATE = ("q1", "q2", "q3", "qd1", "qd2", "qd3")


def settle_time(result: np.ndarray) -> float | None:
    """The first time from which the loop's catch criterion holds to the end (cartpole_fmu/loops.py:
    both angles within 0.01 rad, the criterion examples/cosim.py prints for this loop too)."""
    return DOUBLE_POLE_LOOP.catch.catch_time(result)


def fall(plant_fmu: Path, start: dict, parameters: dict, stop_time: float) -> np.ndarray:
    """The plant alone, no force, from `start`: columns time, q1 ... qd3, E (simulate_fmu, CS, 10 ms)."""
    from fmpy import simulate_fmu
    return simulate_fmu(str(plant_fmu), fmi_type="CoSimulation", stop_time=stop_time, output_interval=0.01,
                        start_values={**parameters, **start}, output=[*STATE, "E"])


def _panels(axes, t: np.ndarray, result: np.ndarray, rows) -> None:
    """One column of the figure: rows of (series [(name, legend)], y label, title)."""
    for ax, (series, label, what) in zip(axes, rows):
        for name, legend in series:
            ax.plot(t, result[name], label=legend)
        ax.set_ylabel(label)
        ax.set_title(what, fontsize=9, loc="left")
        ax.grid(True, alpha=0.3)
        if len(series) > 1:
            ax.legend(fontsize=8)


def plot(balance: np.ndarray, falling: np.ndarray, settled: float | None, path: Path, title: str) -> None:
    fig, axes = plt.subplots(3, 2, sharex="col", figsize=(11, 7.5))
    _panels(axes[:, 0], balance["time"], balance, [
        ([("plant.q2", "q2"), ("plant.q3", "q3")], "angle [rad]", "balance: q2 (first pole, 0 = upright), "
                                                                   "q3 (second pole, relative to the first)"),
        ([("plant.q1", "q1")], "q1 [m]", "balance: cart position"),
        ([("plant.tau1", "tau1")], "tau1 [N]", "balance: force on the cart"),
    ])
    if settled is not None:
        for ax in axes[:, 0]:
            ax.axvline(settled, color="tab:green", ls="--", lw=1)
    axes[0, 0].axhspan(-SETTLE_ANGLE, SETTLE_ANGLE, color="tab:green", alpha=0.15, lw=0)
    axes[-1, 0].set_xlabel("time [s]" + (f"   (dashed: within {SETTLE_ANGLE} rad from {settled:.2f} s)"
                                         if settled is not None else ""))
    _panels(axes[:, 1], falling["time"], falling, [
        ([("q2", "q2"), ("q3", "q3")], "angle [rad]", "free fall, no force: the same start (unwrapped)"),
        ([("q1", "q1")], "q1 [m]", "free fall: cart position"),
        ([("E", "E")], "E [J]", "free fall: mechanical energy (friction takes it)"),
    ])
    axes[-1, 1].set_xlabel("time [s]")
    save_figure(fig, title, path)


# GIF frame colours: palette slots after the background's
CART, ROD, TIP, TEXT, TRACE = (31, 119, 180), (0, 0, 0), (214, 39, 40), (0, 0, 0), (255, 160, 60)


def animate(t, q1, q2, q3, l2: float, l3: float, path: Path, label: str, trace: float = 0.0, fps: int = 20,
            width: int = 800) -> int:
    """The cart and both poles, one frame every 1/fps s, as a GIF `width` pixels wide; with
    trace > 0 the path of the second pole's end over the last `trace` seconds.

    As examples/swingup.py does (examples/cart_drawing.py): the still parts drawn once, the moving
    ones on copies."""
    from PIL import ImageDraw
    frames = frame_indices(t, fps)
    elbow = (q1 + l2 * np.sin(q2), l2 * np.cos(q2))
    end = (elbow[0] + l3 * np.sin(q2 + q3), elbow[1] + l3 * np.cos(q2 + q3))
    reach = l2 + l3
    span = max(1.0, float(np.max(np.abs(q1))) + reach + 0.2)
    low = -reach - 0.2 if np.min(end[1]) < 0 else -0.3
    height = width * (reach + 0.3 - low) / (2 * span)
    stage = Stage((-span, span), (low, reach + 0.3), (width / 100, max(2.5, height / 100 + 0.8)),
                  "height above the hinge [m]", [CART, ROD, TIP, TEXT, TRACE])
    cart_i, rod_i, tip_i, text_i, trace_i = stage.slots

    scale = stage.scale
    cart = stage.px(q1, np.zeros(len(q1)))
    elbow_px, end_px = stage.px(*elbow), stage.px(*end)
    half_w, half_h, radius = 0.15 * scale, 0.075 * scale, max(4.0, 0.035 * scale)
    rod_w = max(4, round(0.02 * scale))
    text_font = font(max(14, width // 45))
    history = int(round(trace / (t[1] - t[0]))) if trace > 0 else 0

    images = []
    for i in frames:
        image = stage.background.copy()
        draw = ImageDraw.Draw(image)
        if history:
            k0 = max(0, i - history)
            draw.line(list(zip(end_px[0][k0:i + 1], end_px[1][k0:i + 1])), fill=trace_i, width=2)
        cx, cy = cart[0][i], cart[1][i]
        ex, ey, tx, ty = elbow_px[0][i], elbow_px[1][i], end_px[0][i], end_px[1][i]
        draw.rectangle([cx - half_w, cy - half_h, cx + half_w, cy + half_h], fill=cart_i)
        draw.line([(cx, cy), (ex, ey), (tx, ty)], fill=rod_i, width=rod_w, joint="curve")
        for x, y in ((ex, ey), (tx, ty)):
            draw.ellipse([x - radius, y - radius, x + radius, y + radius], fill=tip_i)
        draw.text(stage.corner, f"t = {t[i]:5.2f} s   {label}", fill=text_i, font=text_font)
        images.append(image)
    save_gif(images, path, fps)
    return len(frames)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--ssp", type=Path, default=DEFAULT_SSP, help="default: dist/CartDoublePoleLoop.ssp")
    parser.add_argument("--stop-time", type=float, default=10.0, help="of the balance [s]")
    parser.add_argument("--fall-time", type=float, default=10.0, help="of the free fall [s]")
    parser.add_argument("--coupling", choices=cosim.COUPLINGS, default="gauss-seidel")
    parser.add_argument("--start", action="append", default=[], metavar="NAME=VALUE",
                        help="start value override of the loop, repeatable: plant.q2=0.1 (the fall starts there too)")
    parser.add_argument("--out", type=Path, default=ROOT / "out")
    args = parser.parse_args(argv)
    try:
        if not args.ssp.exists():
            raise FileNotFoundError(f"{args.ssp} not found: run build.py first")
        starts = cosim.parse_start(args.start)
        balance = cosim.run_fmpy(args.ssp, args.stop_time, None, starts, args.coupling)
    except (cosim.SspError, cosim.CoSimulationError, ValueError, FileNotFoundError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1

    # the plant's values in the loop (SSP, overrides applied), for the fall and the drawing
    description = cosim.load_ssp(args.ssp)
    try:
        plant = description.component_with_model("CartDoublePole")
        values = {name: v.start for name, v in plant.variables.items()}
        values.update(plant.start_values)
        for qualified, value in starts.items():
            component, variable, converted = description.start_value(qualified, value)
            if component is plant:
                values[variable.name] = converted
        parameters = {n: values[n] for n in ("m1", "m2", "m3", "m_rod2", "m_rod3", "l2", "l3", "g", "fp", "fa2",
                                             "fa3")}
        start = {n: values[f"{n}_start"] for n in STATE}
        plant_fmu = plant.fmu
        label = f"FMPy master ({args.coupling})"
        falling = fall(plant_fmu, start, parameters, args.fall_time)
    finally:
        description.close()

    t = balance["time"]
    settled = settle_time(balance)
    print(f"{label}: from q2 = {start['q2']:g}, q3 = {start['q3']:g} rad: "
          + (f"{DOUBLE_POLE_LOOP.catch.name} from t = {settled:.2f} s" if settled is not None
             else f"not {DOUBLE_POLE_LOOP.catch.name} at t = {t[-1]:g} s")
          + f", max |q1| = {np.max(np.abs(balance['plant.q1'])):.3f} m, "
            f"max |tau1| = {np.max(np.abs(balance['plant.tau1'])):.2f} N")
    over = np.flatnonzero(np.abs(falling["q2"]) > np.pi / 2)
    print((f"free fall: the first pole passes horizontal at t = {falling['time'][over[0]]:.2f} s" if over.size else
           "free fall: the first pole stays above horizontal")
          + f"; E from {falling['E'][0]:.3f} J to {falling['E'][-1]:.3f} J over {falling['time'][-1]:g} s")

    png = args.out / "double.png"
    plot(balance, falling, settled, png, f"Double inverted pendulum on a cart: LQR balance, {label}, and free fall")
    l2, l3 = parameters["l2"], parameters["l3"]
    gifs = []
    for name, (tt, q1, q2, q3), what, trace in [
        ("double_balance.gif", (t, balance["plant.q1"], balance["plant.q2"], balance["plant.q3"]), "LQR balance", 0.0),
        ("double_fall.gif", (falling["time"], falling["q1"], falling["q2"], falling["q3"]), "free fall", 1.5),
    ]:
        gif = args.out / name
        frames = animate(tt, q1, q2, q3, l2, l3, gif, what, trace=trace)
        gifs.append(f"{gif} ({frames} frames, {gif.stat().st_size // 1024} KiB)")
    print(f"wrote {png}, " + " and ".join(gifs))
    return 0 if settled is not None else 2


if __name__ == "__main__":
    sys.exit(main())
