"""Paired differences drawn the same way in every study that judges them (compare, robustness):
the verdict markers, the colours of the gain sets, the tensors' line styles, one legend."""

from __future__ import annotations

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.lines import Line2D


def scaled(lines: pd.DataFrame, scale: str) -> tuple[np.ndarray, np.ndarray]:
    """The differences and their bands in mm, or in % of the baseline."""
    unit = 1000.0 if scale == "mm" else 100.0 / np.maximum(np.abs(lines["base"].to_numpy()), 1e-300)
    return lines["diff"].to_numpy() * unit, lines["band"].to_numpy() * unit


def ablation_points(ax, lines: pd.DataFrame, colour, scale: str, x: np.ndarray, size: float) -> None:
    """Differences at ``x``: the bands as error bars, the verdicts as markers, a failed
    comparison as × at the top edge."""
    y, band = scaled(lines, scale)
    verdicts = lines["verdict"].to_numpy()
    flown = verdicts != "failed"
    ax.errorbar(x[flown], y[flown], yerr=band[flown], fmt="none", ecolor=colour, capsize=size / 3, lw=0.7)
    for verdict, (marker, filled) in VERDICT_MARKERS.items():
        at = flown & (verdicts == verdict)
        ax.plot(x[at], y[at], marker, ls="none", ms=size, mec=colour, mfc=colour if filled else "white")
    if (~flown).any():
        top = np.full((~flown).sum(), 0.97)
        ax.plot(x[~flown], top, "x", ms=size + 2, mew=2, color=colour, transform=ax.get_xaxis_transform())


VERDICT_MARKERS = {
    "better": ("v", True),
    "tie": ("o", False),
    "worse": ("^", True),
    "unresolved": ("D", False),
}


VERDICT_LEGEND = {
    "better": "clearly better",
    "tie": "tied (within the band, the bar)",
    "worse": "clearly worse",
    "unresolved": "unresolved (ends otherwise at the finer rate)",
}


SET_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:purple", "tab:brown", "tab:olive")  # no red


TENSOR_WORDS = {"exact": "corrected Lemma", "as_printed": "Lemma as printed"}


TENSOR_STYLES = {"exact": "-", "as_printed": "--"}


def ablation_line(ax, lines: pd.DataFrame, colour, tensor: str, scale: str, spread: float) -> tuple:
    """One gain set's and tensor's differences against λ: the line, then :func:`ablation_points`;
    the flown points' (x, difference, band)."""
    x = lines["lam"].to_numpy() * spread
    y, band = scaled(lines, scale)
    flown = lines["verdict"].to_numpy() != "failed"
    ax.plot(x[flown], y[flown], TENSOR_STYLES.get(tensor, ":"), color=colour, lw=1)
    ablation_points(ax, lines, colour, scale, x, 6)
    return x[flown], y[flown], band[flown]


OUTLIER = 3.0  # the k largest |differences| are clipped when the k-th is this many times the next


def outliers(y: np.ndarray) -> np.ndarray:
    """Which of ``y`` are clipped: the k largest in size (k at most a tenth of them, at least
    one) when the k-th is more than OUTLIER times the (k+1)-th; none else."""
    size = np.abs(np.asarray(y, dtype=float))
    order = np.argsort(-size)
    clipped = np.zeros(len(size), dtype=bool)
    for k in range(1, max(1, len(size) // 10) + 1):
        if k < len(size) and size[order[k - 1]] > OUTLIER * max(size[order[k]], 1e-12):
            clipped[order[:k]] = True
            break
    return clipped


def clip_outliers(ax, points: list[tuple]) -> None:
    """Limit a linear axis to the differences of ``points`` ((x, y, band, colour) each) but
    their :func:`outliers`, with the bands, and draw each clipped point as an arrow at the
    edge it lies beyond, its value written beside it: one point no longer sets the range."""
    x, y, band = (np.concatenate([p[i] for p in points]) if points else np.array([]) for i in range(3))
    colours = [c for p in points for c in [p[3]] * len(p[1])]
    clipped = outliers(y)
    if not clipped.any():
        return
    lo = min(0.0, (y - band)[~clipped].min())
    hi = max(0.0, (y + band)[~clipped].max())
    pad = 0.08 * (hi - lo) or 1.0
    ax.set_ylim(lo - pad, hi + pad)
    for i in np.flatnonzero(clipped):
        edge, away = (hi + pad, -16) if y[i] > 0 else (lo - pad, 16)
        ax.annotate(
            f"{y[i]:.3g} beyond",
            xy=(x[i], edge),
            xytext=(0, away),
            textcoords="offset points",
            ha="center",
            va="center",
            fontsize=7,
            color=colours[i],
            arrowprops={"arrowstyle": "->", "color": colours[i]},
            annotation_clip=False,
        )


def compare_legend(
    fig: Figure,
    sets: list[str],
    tensors: set[str],
    failed: str = "a flight failed (collided, left the maze, diverged)",
    ncol: int = 2,
) -> None:
    """The gain sets' colours, the tensors' line styles, the verdicts' markers."""
    from rmp.output.verdict import gains_text

    handles = [Line2D([], [], color=SET_COLOURS[k % len(SET_COLOURS)], lw=2) for k in range(len(sets))]
    labels = [gains_text(name) for name in sets]
    for tensor, style in TENSOR_STYLES.items():
        if tensor in tensors:
            handles.append(Line2D([], [], color="gray", ls=style))
            labels.append(TENSOR_WORDS[tensor])
    for verdict, (marker, filled) in VERDICT_MARKERS.items():
        handles.append(
            Line2D([], [], marker=marker, ls="none", mec="gray", mfc="gray" if filled else "white")
        )
        labels.append(VERDICT_LEGEND[verdict])
    handles.append(Line2D([], [], marker="x", ls="none", color="gray", mew=2))
    labels.append(failed)
    fig.legend(handles, labels, loc="outside lower center", ncol=ncol, fontsize=8)
