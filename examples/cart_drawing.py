"""The figures and animations of examples/swingup.py and examples/double.py. The animations: matplotlib draws the still parts
of the picture once (axes in m, the rail, the grid); each frame is a copy of it with the moving
parts drawn by Pillow in fixed palette colours, so a frame costs a copy and a few shapes instead
of a matplotlib render and a colour quantization."""

from __future__ import annotations

from pathlib import Path

import matplotlib
import matplotlib.pyplot as plt
import numpy as np


def font(size: int):
    """matplotlib's own DejaVu Sans, so the GIF's text matches the plot's, at a legible size."""
    from PIL import ImageFont
    return ImageFont.truetype(str(Path(matplotlib.get_data_path()) / "fonts" / "ttf" / "DejaVuSans.ttf"), size)


def frame_indices(t: np.ndarray, fps: int) -> np.ndarray:
    """The first sample at each frame time (to within 1 ns: the times are sums of steps)."""
    return np.searchsorted(t, np.arange(t[0], t[-1] + 1e-9, 1.0 / fps) - 1e-9)


class Stage:
    """The still picture: axes over xlim x ylim (equal aspect, the rail at height 0), drawn by
    matplotlib at figsize (inches, 100 dpi), quantized to 250 colours so that `colours` (RGB)
    get palette slots of their own, 250, 251, ..., in their order (`slots`)."""

    def __init__(self, xlim, ylim, figsize, ylabel: str, colours):
        dpi = 100
        fig, ax = plt.subplots(figsize=figsize, dpi=dpi)
        ax.set_xlim(*xlim)
        ax.set_ylim(*ylim)
        ax.set_aspect("equal")
        ax.axhline(0, color="gray", lw=1)
        ax.grid(True, alpha=0.3)
        ax.set_xlabel("position along the rail [m]")
        ax.set_ylabel(ylabel)
        fig.tight_layout()
        fig.canvas.draw()
        rgba = np.asarray(fig.canvas.buffer_rgba())
        self.size = (rgba.shape[1], rgba.shape[0])
        self._to_pixels = ax.transData.transform
        bbox = ax.get_window_extent()
        plt.close(fig)

        from PIL import Image
        self.background = Image.fromarray(rgba[..., :3]).quantize(colors=250, dither=Image.Dither.NONE)
        palette = self.background.getpalette()[:250 * 3]
        palette += [c for colour in colours for c in colour]
        self.background.putpalette(palette)
        self.slots = range(250, 250 + len(colours))
        self.scale = (self._to_pixels([[1.0, 0.0]]) - self._to_pixels([[0.0, 0.0]]))[0, 0]   # pixels per metre
        self.corner = (bbox.x0 + 10, self.size[1] - bbox.y1 + 6)   # the axes' top left, inside, in Pillow's rows

    def px(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pixel columns and rows of the points (x, y) in m."""
        p = self._to_pixels(np.column_stack([x, y]))
        return p[:, 0], self.size[1] - p[:, 1]   # Pillow counts rows from the top


def save_gif(images: list, path: Path, fps: int) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    images[0].save(path, save_all=True, append_images=images[1:], duration=round(1000 / fps), loop=0)


def save_figure(fig, title: str, path: Path) -> None:
    """The figure with its title as a PNG at 90 dpi, closed."""
    fig.suptitle(title)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)
