"""What a drawn figure must not do (docs/outputs.md, Figures): a legend on data, an axis without
its label or a quantity's axis without its unit, offset tick labels, a flat quantity drawn steep.

The rules, read from the drawn artists:

- **Legends.** No legend's frame (an axes' or the figure's) meets a data artist of any axes:
  a line's segments or markers, a bar or other patch, a collection's paths or points (error
  bars, scatter, quiver), an image. Guides drawn across a whole axes (``axhline``,
  ``axvline``) are not data.
- **Labels and units.** Every visible axes that draws data labels its x and y axes (and z).
  An axis whose tick labels are numbers shows a quantity and names its unit in square
  brackets: ``[m]``, ``[%]``, ``[1]`` for a pure number (λ, a share, a correlation), ``[count]``
  for a count. An axis of categories (tick labels that are words) or without ticks (a
  heatmap's rows) needs its label only. A colourbar needs a label.
- **Tick labels.** No axis shows an offset or a multiplier (``1e-5+1.141e-1``): each tick
  says its value.
- **Flat is flat.** A linear axis spans at least :data:`FLAT` of its largest magnitude, so a
  change of 10 µm on 0.114 m is drawn as the flat line it is.
"""

from __future__ import annotations

import re

import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import Collection, LineCollection, PathCollection, PolyCollection
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.path import Path
from matplotlib.quiver import Quiver
from matplotlib.transforms import Bbox

FLAT = 0.01  # a linear axis spans at least this share of its largest |value|
UNIT = re.compile(r"\[[^\]]+\]")
NUMBER = re.compile(r"^[-+]?(\d+\.?\d*|\.\d+)([eE×x·]?[-+]?\d+)*%?$")


def problems(fig: Figure) -> list[str]:
    """Every rule the drawn ``fig`` breaks, one line each (empty: none)."""
    renderer = _drawn(fig)
    axes = [ax for ax in fig.axes if ax.get_visible() and ax.axison]  # an axes turned off draws a note
    found = []
    for ax in axes:
        name = _name(ax)
        found += [f"{name}: {text}" for text in _offsets(ax)]
        if hasattr(ax, "_colorbar"):
            long = ax.yaxis if ax._colorbar.orientation == "vertical" else ax.xaxis
            found += [] if long.get_label_text().strip() else [f"{name}: a colourbar without a label"]
            continue
        if not _data(ax):
            found.append(f"{name}: draws nothing")
            continue
        found += [f"{name}: {text}" for text in _labels(ax) + _flat(ax)]
    legends = [ax.get_legend() for ax in axes if ax.get_legend() is not None] + list(fig.legends)
    for legend in legends:
        if not legend.get_visible():
            continue
        frame = legend.get_window_extent(renderer)
        words = ", ".join(t.get_text() for t in legend.get_texts()[:2])
        for ax in axes:
            if not hasattr(ax, "_colorbar") and _covers(frame, ax, renderer):
                found.append(f"the legend ({words}, ...) covers data of {_name(ax)}")
    return found


def _drawn(fig: Figure):
    """Draw ``fig`` on an Agg canvas (the layout as its PNG gets it); its renderer."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = fig.canvas if isinstance(fig.canvas, FigureCanvasAgg) else FigureCanvasAgg(fig)
    canvas.draw()
    return canvas.get_renderer()


def _name(ax: Axes) -> str:
    title = ax.get_title() or ax.get_title("left") or ax.get_ylabel() or "untitled"
    return f"axes '{title[:60]}'"


def _axes_of(ax: Axes) -> list:
    return [ax.xaxis, ax.yaxis] + ([ax.zaxis] if hasattr(ax, "zaxis") else [])


def _offsets(ax: Axes) -> list[str]:
    return [
        f"offset tick labels '{axis.get_offset_text().get_text()}' on {axis.axis_name}"
        for axis in _axes_of(ax)
        if axis.get_offset_text().get_visible() and axis.get_offset_text().get_text().strip()
    ]


def _data(ax: Axes) -> list:
    """The artists of ``ax`` that draw data (not guides across the whole axes)."""
    lines = [line for line in ax.lines if line.get_visible() and not _guide(line, ax)]
    shown = [a for a in (*ax.patches, *ax.collections, *ax.images) if a.get_visible()]
    return lines + shown


def _guide(line: Line2D, ax: Axes) -> bool:
    """An axhline or axvline: two points, one coordinate in axes units."""
    return len(line.get_xdata()) == 2 and line.get_transform() in (
        ax.get_xaxis_transform("grid"),
        ax.get_yaxis_transform("grid"),
    )


def _numeric(text: str) -> bool:
    plain = re.sub(r"\\mathdefault|\\times|[${}^\\\s]", "", text).replace("−", "-")
    return bool(NUMBER.match(plain.replace("10-", "10e-")) or NUMBER.match(plain))


def _labels(ax: Axes) -> list[str]:
    """A label on every axis; a unit on each axis of a quantity."""
    found = []
    for axis in _axes_of(ax):
        label = axis.get_label_text().strip()
        ticks = [t.get_text() for t in axis.get_ticklabels() if t.get_visible() and t.get_text().strip()]
        if not label:
            found.append(f"no {axis.axis_name} label")
        elif ticks and all(_numeric(t) for t in ticks) and not UNIT.search(label):
            found.append(f"{axis.axis_name} label '{label}' has no unit in [brackets]")
    return found


def _flat(ax: Axes) -> list[str]:
    """A linear axis narrower than FLAT of its largest magnitude."""
    found = []
    for axis, (lo, hi) in ((ax.xaxis, ax.get_xlim()), (ax.yaxis, ax.get_ylim())):
        size = max(abs(lo), abs(hi))
        if axis.get_scale() == "linear" and size > 0 and abs(hi - lo) < FLAT * size * (1 - 1e-9):
            found.append(
                f"{axis.axis_name} spans {abs(hi - lo):.3g} at {size:.3g}: a flat quantity drawn steep"
            )
    return found


def _covers(frame: Bbox, ax: Axes, renderer) -> bool:
    """Whether any data artist of ``ax`` is drawn inside ``frame`` (display units)."""
    clipped = Bbox.intersection(frame, ax.bbox)
    for artist in _data(ax):
        box = clipped if artist.get_clip_on() else frame
        if (
            box is not None
            and box.width > 1
            and box.height > 1
            and _inside(artist, box.shrunk(0.98, 0.98), renderer)
        ):
            return True
    return False


def _inside(artist, box: Bbox, renderer) -> bool:
    """Whether ``artist`` draws inside ``box``."""
    if isinstance(artist, Line2D):
        xy = artist.get_transform().transform(
            np.column_stack([np.asarray(artist.get_xdata(), float), np.asarray(artist.get_ydata(), float)])
        )
        drawn = artist.get_linestyle() not in ("None", "none", "", " ") and _path_meets(xy, box)
        marker = artist.get_marker() not in (None, "None", "none", "", " ")
        pad = artist.get_markersize() * renderer.points_to_pixels(1.0) / 2
        return drawn or (marker and _points_in(xy, box.expanded(1, 1).padded(pad)))
    if isinstance(artist, (Quiver, PathCollection)):
        return _points_in(artist.get_offset_transform().transform(artist.get_offsets()), box)
    if isinstance(artist, (LineCollection, PolyCollection)):
        transform = artist.get_transform()
        return any(_path_meets(transform.transform(p.vertices), box) for p in artist.get_paths())
    if isinstance(artist, Collection) and not len(artist.get_paths()):
        return False
    extent = artist.get_window_extent(renderer)
    return extent.width > 0.5 and extent.height > 0.5 and extent.overlaps(box)


def _points_in(xy: np.ndarray, box: Bbox) -> bool:
    x, y = xy[:, 0], xy[:, 1]
    return bool(((x >= box.x0) & (x <= box.x1) & (y >= box.y0) & (y <= box.y1)).any())


def _path_meets(xy: np.ndarray, box: Bbox) -> bool:
    """Whether the polyline ``xy`` (NaN breaks it) meets ``box``."""
    finite = np.isfinite(xy).all(axis=1)
    runs = np.split(np.arange(len(xy)), np.flatnonzero(np.diff(finite.astype(int))) + 1)
    for run in runs:
        if finite[run[0]] and len(run) and Path(xy[run]).intersects_bbox(box, filled=False):
            return True
        if finite[run[0]] and len(run) == 1 and box.contains(*xy[run[0]]):
            return True
    return False
