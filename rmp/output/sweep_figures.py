"""A sweep's figures: the least objective against one axis, or as heatmaps over pairs of axes."""

from __future__ import annotations

from typing import Mapping

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from rmp.errors import UserError
from rmp.output.style import quantity_units, subplots

AXIS_LABELS = {"kR": "$k_R$", "kq": "$k_q$", "kv": "$k_v$", "kOmega": r"$k_\Omega$", "lam": r"$\lambda$"}


PAIRS = [("gains.kR", "gains.kq"), ("gains.kv", "gains.kOmega"), ("controller.lam", "gains.kq")]


def sweep_axes(table: pd.DataFrame) -> list[str]:
    """The grid's axes that take more than one value (the columns between index and success)."""
    columns = list(table.columns)
    axes = columns[columns.index("index") + 1 : columns.index("success")]
    return [a for a in axes if table[a].nunique() > 1]


def sweep_pairs(axes: list[str]) -> list[tuple[str, str]]:
    """The heatmaps of a grid of three or more axes: the paper's pairs (k_R, k_q), (k_v, k_Ω)
    and (λ, k_q) where the grid has them, the other axes two by two in grid order (an odd
    one out with the first axis)."""
    pairs = [p for p in PAIRS if all(k in axes for k in p)]
    rest = [a for a in axes if not any(a in p for p in pairs)]
    pairs += list(zip(rest[::2], rest[1::2]))
    if len(rest) % 2:
        pairs.append((rest[-1], next(a for a in axes if a != rest[-1])))
    return pairs


def _label(axis: str, units: Mapping[str, str]) -> str:
    """A grid axis's symbol and unit: '$k_q$ [1/s²]'."""
    key = axis.split(".")[-1]
    return f"{AXIS_LABELS.get(key, axis)} {units.get(key, '[as configured]')}"


SELECTED = {"marker": "o", "mfc": "none", "mec": "white", "ms": 18, "mew": 2, "ls": "none"}


def sweep_figure(
    table: pd.DataFrame,
    name: str,
    paper: dict[str, float] | None = None,
    units: Mapping[str, str] | None = None,
) -> Figure:
    """The least objective over the sweep's other axes: against the one axis of a 1-D grid,
    as a heatmap over the two of a 2-D grid, as one heatmap per pair (:func:`sweep_pairs`)
    of a larger one; x: no success there, o: the selected point (white, outlined in black, so
    that it shows on every colour and in the legend below the maps), ★: ``paper``'s point
    (the paper's gains) where it lies on the grid; on a λ axis, the successes per λ on top."""
    from matplotlib import patheffects

    units = units or quantity_units()
    axes = sweep_axes(table)
    if not axes:
        raise UserError(f"{name}: the sweep has a single point; there is nothing to map")
    ok = table[table["success"]]
    chosen = ok.sort_values(["objective", "index"]).head(1)
    if len(axes) == 1:
        return _sweep_line(table, ok, chosen, axes[0], name, units)
    known = [p for p in PAIRS if set(p) == set(axes)]  # a 2-D grid of a known pair keeps its orientation
    pairs = (known or [(axes[0], axes[1])]) if len(axes) == 2 else sweep_pairs(axes)
    fig, grid = subplots(1, len(pairs), figsize=(5.5 * len(pairs), 4.8), layout="constrained", squeeze=False)
    for ax, (kx, ky) in zip(grid[0], pairs):
        xs, ys = np.sort(table[kx].unique()), np.sort(table[ky].unique())
        best = ok.groupby([ky, kx])["objective"].min().unstack().reindex(index=ys, columns=xs)
        values = best.to_numpy(dtype=float)
        image = ax.imshow(np.log10(values), origin="lower", cmap="viridis", aspect="auto")
        fig.colorbar(image, ax=ax, label="log10 least objective")
        none = np.argwhere(np.isnan(values))
        ax.plot(none[:, 1], none[:, 0], "x", color="red", ms=10, ls="none", label="none succeeds")
        if len(chosen):
            row = chosen.iloc[0]
            at = (list(xs).index(row[kx]), list(ys).index(row[ky]))
            outline = [patheffects.withStroke(linewidth=4, foreground="black")]
            ax.plot(*at, **SELECTED, path_effects=outline, label="selected")
        if paper and kx in paper and ky in paper and paper[kx] in xs and paper[ky] in ys:
            at = (list(xs).index(paper[kx]), list(ys).index(paper[ky]))
            ax.plot(*at, "*", color="orange", mec="black", ms=16, ls="none", label="the paper's gains")
        ax.set_xticks(range(len(xs)), [f"{v:g}" for v in xs])
        ax.set_yticks(range(len(ys)), [f"{v:g}" for v in ys])
        if kx == "controller.lam":  # the number of successful gain sets at each lambda, on top
            counts = ok.groupby(kx).size().reindex(xs, fill_value=0)
            top = ax.secondary_xaxis("top")
            top.set_xticks(range(len(xs)), [str(n) for n in counts], fontsize=7)
            top.set_xlabel("successful gain sets [count]", fontsize=8)
        ax.set_xlabel(_label(kx, units))
        ax.set_ylabel(_label(ky, units))
        ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=3, markerscale=0.6)
    fig.suptitle(f"{name}: least objective over the other axes")
    return fig


def _sweep_line(
    table: pd.DataFrame,
    ok: pd.DataFrame,
    chosen: pd.DataFrame,
    axis: str,
    name: str,
    units: Mapping[str, str],
) -> Figure:
    """A 1-D grid: the least objective at each value of its axis; x where none succeeds."""
    fig, ax = subplots(figsize=(6.5, 4.2), layout="constrained")
    xs = np.sort(table[axis].unique())
    best = ok.groupby(axis)["objective"].min().reindex(xs)
    ax.plot(xs, best.to_numpy(), "o-", color="tab:blue", label="least objective")
    none = xs[best.isna().to_numpy()]
    ax.plot(
        none,
        np.full(len(none), 0.95),
        "x",
        color="red",
        ms=10,
        transform=ax.get_xaxis_transform(),
        label="none succeeds",
    )
    if len(chosen):
        ax.plot(
            chosen.iloc[0][axis],
            chosen.iloc[0]["objective"],
            "o",
            mfc="none",
            mec="black",
            ms=14,
            label="selected",
        )
    if best.notna().any():
        ax.set_yscale("log")
    ax.set_xlabel(_label(axis, units))
    ax.set_ylabel(r"$\|u\|^2_{L^2} + \frac{1}{4}\max\|u\|^2$" + f" {units['objective']}", fontsize=8)
    ax.legend(fontsize=8)
    fig.suptitle(f"{name}: the objective along {axis}")
    return fig


def paper_point(name: str) -> dict[str, float] | None:
    """The paper's gains for a sweep named sweep_{experiment}_{law}, as grid axes."""
    from rmp.config.paper import paper_gains

    gains = paper_gains().get(tuple(name.removeprefix("sweep_").split("_", 1)))
    return None if gains is None else dict(zip(("gains.kR", "gains.kq", "gains.kv", "gains.kOmega"), gains))
