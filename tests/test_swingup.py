"""examples/swingup.py's animation: drawn frame by frame with Pillow on a background that matplotlib
draws once. Checked on a made-up trajectory whose pictures are known: where the cart and the tip
are drawn, in which colours, how many frames and how large."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

import swingup  # examples/swingup.py

# runs none of the build's C code: the sanitizer suite leaves it out (pyproject.toml's markers)
pytestmark = pytest.mark.python_only


def trajectory(q1, q2, mode, fps=20):
    n = len(q1)
    result = np.zeros(n, dtype=[("time", float), ("plant.q1", float), ("plant.q2", float),
                                ("controller.mode", float)])
    result["time"] = np.arange(n) / fps
    result["plant.q1"], result["plant.q2"], result["controller.mode"] = q1, q2, mode
    return result


def centroid(frame: Image.Image, colour) -> tuple[float, float, int]:
    """Middle of the bounding box of the pixels of that colour (the rod may cover part of the
    cart), and their number."""
    rgb = np.asarray(frame.convert("RGB")).astype(int)
    ys, xs = np.nonzero(np.all(rgb == colour, axis=-1))
    if len(xs) == 0:
        return np.nan, np.nan, 0
    return (xs.min() + xs.max()) / 2, (ys.min() + ys.max()) / 2, len(xs)


@pytest.fixture(scope="module")
def gif(tmp_path_factory):
    # frame 0: upright at 0; 1: tilted +pi/2 (tip toward +q1); 2: hanging, cart at +0.5 m; 3: tilted -pi/2
    result = trajectory(q1=[0.0, 0.0, 0.5, 0.0], q2=[0.0, np.pi / 2, np.pi, -np.pi / 2], mode=[0, 1, 1, 0])
    path = tmp_path_factory.mktemp("gif") / "swingup.gif"
    assert swingup.animate(result, 0.5, path) == 4
    return Image.open(path)


def frame(gif, k):
    gif.seek(k)
    return gif.convert("RGB")


def test_gif_is_legible_size(gif):
    assert gif.n_frames == 4
    assert gif.size[0] >= 640 and gif.size[1] >= 300
    assert gif.info["duration"] == 50          # 20 fps


def test_frames_draw_the_pole_where_the_state_says(gif):
    l = 0.5
    cart0_x, cart0_y, cart_pixels = centroid(frame(gif, 0), swingup.CART)
    assert cart_pixels > 500
    cart_x, cart_y, _ = centroid(frame(gif, 2), swingup.CART)       # cart moved +0.5 m: pixels per metre
    scale = (cart_x - cart0_x) / 0.5
    assert cart_y == cart0_y and scale > 100
    rgb = np.asarray(frame(gif, 0)).astype(int)
    columns = np.nonzero(np.any(np.all(rgb == swingup.CART, axis=-1), axis=0))[0]
    assert (columns.max() - columns.min()) / scale == pytest.approx(0.3, abs=2 / scale)   # 0.3 m wide

    tip_x, tip_y, _ = centroid(frame(gif, 0), swingup.TIP)          # upright: straight above the cart
    assert tip_x == pytest.approx(cart0_x, abs=2)
    assert cart0_y - tip_y == pytest.approx(l * scale, abs=2)

    tip_x, tip_y, _ = centroid(frame(gif, 1), swingup.TIP)          # q2 = +pi/2: toward +q1, pivot height
    assert tip_x - cart0_x == pytest.approx(l * scale, abs=2)
    assert tip_y == pytest.approx(cart0_y, abs=2)

    tip_x, tip_y, _ = centroid(frame(gif, 2), swingup.TIP)
    assert tip_x == pytest.approx(cart_x, abs=2)
    assert tip_y - cart_y == pytest.approx(l * scale, abs=2)

    tip_x, _, _ = centroid(frame(gif, 3), swingup.TIP)              # q2 = -pi/2: toward -q1
    assert cart0_x - tip_x == pytest.approx(l * scale, abs=2)


def test_mode_is_written_in_its_colour(gif):
    """'balance' in green on the frames where the controller balances, not on the others."""
    assert centroid(frame(gif, 1), swingup.BALANCE)[2] > 50
    assert centroid(frame(gif, 2), swingup.BALANCE)[2] > 50
    assert centroid(frame(gif, 0), swingup.BALANCE)[2] == 0
    assert centroid(frame(gif, 3), swingup.BALANCE)[2] == 0
