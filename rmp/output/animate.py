"""A GIF of the bodies flying the maze, one per law in DIR/data (matplotlib + pillow)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from PIL import Image

from rmp.errors import UserError
from rmp.output import files
from rmp.output.files import atomic_path
from rmp.output.plots import COLORS, LABELS, experiment_stems, load_experiment, mark_ends, read_table

AXIS_COLORS = ("tab:purple", "tab:brown", "tab:cyan")  # body axes b1, b2, b3: not the laws' colours
ROTATION = [f"r{i}{j}" for i in (1, 2, 3) for j in (1, 2, 3)]


MIN_FPS, MAX_FPS, MAX_FRAMES = 0.01, 1000.0, 5000  # a GIF of at most 5000 frames


def animate(folder: Path, experiment: str = "exact", fps: float = 10.0, axis_length: float = 0.15) -> Path:
    """Write ``folder``/figures/{stem}.gif: positions, body axes (xy projection), trails. The
    still scene is drawn once and each frame draws only what moves over it (blitting), in the
    palette of the first and last frames (:class:`Palette`; docs/outputs.md)."""
    d, runs, times = _flights(Path(folder) / "data", experiment, fps)
    fig, artists, title = _scene(d, runs)
    moving = [title, *(a for trail, body, axes in artists.values() for a in (trail, body, *axes))]
    for artist in moving:
        artist.set_animated(True)
    fig.canvas.draw()
    still = fig.canvas.copy_from_bbox(fig.bbox)

    def frame(k: int) -> np.ndarray:
        pose(d.stem, runs, artists, title, times[k], axis_length)
        fig.canvas.restore_region(still)
        for artist in moving:
            fig.draw_artist(artist)
        return np.array(fig.canvas.buffer_rgba())[..., :3]  # a copy: the next frame redraws the buffer

    palette = Palette(np.concatenate([frame(0), frame(len(times) - 1)]))
    images = [palette.image(frame(k)) for k in range(len(times))]
    target = Path(folder) / "figures" / f"{d.stem}.gif"
    with atomic_path(target) as tmp:
        duration = int(round(1000 / fps))
        images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:], duration=duration, loop=0)
    return target


def pose(stem: str, runs: dict, artists: dict, title, t: float, axis_length: float) -> None:
    """Set each law's trail, body and body axes, and the title, to time ``t`` of the flights."""
    for c, (ts, qx, qy, Rs) in runs.items():
        i = int(np.searchsorted(ts, t, side="right") - 1)
        trail, body, axes = artists[c]
        trail.set_data(qx[: i + 1], qy[: i + 1])
        x, y, R = qx[i], qy[i], Rs[i]
        body.set_data([x], [y])
        for j, line in enumerate(axes):
            line.set_data([x, x + axis_length * R[0, j]], [y, y + axis_length * R[1, j]])
    title.set_text(f"{stem}   t = {t:4.1f} s")


class Palette:
    """A GIF's 256 colours: the commonest of ``sample`` (h, w, 3 uint8), each one exact; any
    other colour is drawn as its nearest of them, found once and kept in a table by colour."""

    def __init__(self, sample: np.ndarray) -> None:
        codes, counts = np.unique(self._codes(sample), return_counts=True)
        codes = codes[np.argsort(-counts, kind="stable")[:256]]
        self.rgb = self._rgb(codes)
        self.colours = self.rgb.astype(np.uint8).ravel().tolist()  # as putpalette takes them
        self.index = np.full(1 << 24, -1, dtype=np.int16)
        self.index[codes] = np.arange(len(codes))

    @staticmethod
    def _codes(rgb: np.ndarray) -> np.ndarray:
        rgb = rgb.astype(np.int32)
        return (rgb[..., 0] << 16) | (rgb[..., 1] << 8) | rgb[..., 2]

    @staticmethod
    def _rgb(codes: np.ndarray) -> np.ndarray:
        return np.stack([codes >> 16, (codes >> 8) & 255, codes & 255], axis=-1)

    def image(self, rgb: np.ndarray) -> Image.Image:
        """``rgb`` as an image of palette indices."""
        codes = self._codes(rgb)
        found = self.index[codes]
        if (found < 0).any():
            new = np.unique(codes[found < 0])
            self.index[new] = ((self._rgb(new)[:, None, :] - self.rgb[None]) ** 2).sum(axis=-1).argmin(axis=1)
            found = self.index[codes]
        image = Image.fromarray(found.astype(np.uint8), mode="P")
        image.putpalette(self.colours)
        return image


def _flights(data: Path, experiment: str, fps: float):
    """(the experiment's data, per law its times, x, y and attitudes, the frames' times), with
    ``fps`` checked against MIN_FPS, MAX_FPS and MAX_FRAMES."""
    stems = [s for s in experiment_stems(data) if s.startswith(experiment + "_")]
    if not stems:
        raise UserError(
            f"{data} has no CSVs of experiment '{experiment}' (*_{{{','.join(COLORS)}}}_trajectory.csv)"
        )
    d = load_experiment(data, stems[0])
    tables = {
        c: read_table(data / files.run_csv(d.stem, c, files.TRAJECTORY), ("t", "q_x", "q_y", *ROTATION))
        for c in d.runs
    }
    t_end = min(r.t.iloc[-1] for r in tables.values())
    if not (np.isfinite(fps) and MIN_FPS <= fps <= MAX_FPS):
        raise UserError(
            f"--fps must be between {MIN_FPS:g} and {MAX_FPS:g} frames per second of flight; got {fps}"
        )
    if t_end * fps > MAX_FRAMES:
        raise UserError(
            f"{t_end:.4g} s of flight at {fps:g} frames per second is {t_end * fps:.3g} frames; a GIF "
            f"holds at most {MAX_FRAMES}: lower --fps"
        )
    runs = {
        c: (r.t.to_numpy(), r.q_x.to_numpy(), r.q_y.to_numpy(), r[ROTATION].to_numpy().reshape(-1, 3, 3))
        for c, r in tables.items()
    }
    return d, runs, np.arange(0.0, t_end + 1e-9, 1.0 / fps)


def _scene(d, runs: dict):
    """(the figure with the maze, the reference and the legend; per law its trail, body and
    body axes, still empty; the title)."""
    fig = Figure(figsize=(6.0, 9.0), dpi=100)
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    for w in d.walls.itertuples():
        ax.plot([w.x0, w.x1], [w.y0, w.y1], color="black", lw=2)
    ax.plot(d.reference.q_ref_x, d.reference.q_ref_y, "k--", lw=1.5, label="reference")
    mark_ends(ax, d.reference, 6)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.grid(alpha=0.3)
    fig.subplots_adjust(0.14, 0.16, 0.97, 0.95)
    artists = {}
    for k, c in enumerate(runs):  # the first law's trail widest and behind: overlapping trails stay visible
        width, style = (4.5, 3.0, 1.5)[min(k, 2)], ("-", "-", "--")[min(k, 2)]
        (trail,) = ax.plot(
            [], [], color=COLORS[c], lw=width, ls=style, alpha=0.55 if k == 0 else 0.9, label=LABELS[c]
        )
        (body,) = ax.plot([], [], "o", color=COLORS[c], ms=6, mec="black")
        artists[c] = (trail, body, [ax.plot([], [], color=col, lw=1.5)[0] for col in AXIS_COLORS])
    for name, col in zip(("b1", "b2", "b3"), AXIS_COLORS):
        ax.plot([], [], color=col, lw=2.5, label=f"body axis {name}")
    # below the maze, where it hides nothing, in a size a GIF viewer shows legibly
    fig.legend(*ax.get_legend_handles_labels(), loc="lower center", ncol=2, fontsize=9, frameon=False)
    return fig, artists, ax.set_title("", fontsize=10)
