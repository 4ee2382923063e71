"""rmp study geodesics' figure: where g_λ-geodesics go as λ grows."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib import colormaps
from matplotlib.figure import Figure

from rmp.output import files
from rmp.output.files import read_table
from rmp.output.style import legend_beside, subplots


def geodesics_figure(
    paths: pd.DataFrame, curves: pd.DataFrame, summary: pd.DataFrame, walls: pd.DataFrame
) -> Figure:
    """rmp study geodesics: (a) from the first start, the geodesics at the smallest, a middle and
    the largest lambda, along X and at the largest angle, over the maze and the integral curve
    of X; (b) their distance to that curve along the arc length (along X); (c) the median final
    distance and (d) the share ending against X, per angle, against lambda."""
    fig, axes = subplots(2, 2, figsize=(11, 9), layout="constrained")
    (a, b), (c, d) = axes
    lams = sorted(summary["lam"].unique())
    shown = sorted({lams[0], lams[len(lams) // 2], lams[-1]})
    angles = sorted(summary["angle_deg"].unique())
    colour = dict(zip(shown, colormaps["viridis"](np.linspace(0.0, 0.85, len(shown)))))
    first = paths[paths["start"] == paths["start"].min()]
    for w in walls.itertuples():
        a.plot([w.x0, w.x1], [w.y0, w.y1], color="black", lw=2)
    curve = curves[curves["start"] == paths["start"].min()]
    a.plot(curve.x, curve.y, color="gray", lw=3, alpha=0.5, label="integral curve of X through the start")
    for lam in shown:
        for angle, style in ((angles[0], "-"), (angles[-1], "--")):
            part = first[(first["lam"] == lam) & (first["angle_deg"] == angle)]
            a.plot(part.x, part.y, style, color=colour[lam], label=f"λ = {lam:g}, {angle:g}° to X")
    a.plot(first.x.iloc[0], first.y.iloc[0], "ko", label="start")
    a.set_aspect("equal")
    a.set_xlabel("x [m]")
    a.set_ylabel("y [m]")
    legend_beside(a, fontsize=7)
    a.set_title("(a) geodesics from the first start (xy projection)", fontsize=10)
    for lam in lams:
        part = first[(first["lam"] == lam) & (first["angle_deg"] == angles[0]) & (first["s"] > 0)]
        b.plot(part.s, part.distance, label=f"λ = {lam:g}")
    b.set_yscale("log")
    b.set_xlabel("Euclidean arc length s [m]")
    b.set_ylabel("distance to the integral curve [m]")
    b.set_title(f"(b) from the first start, {angles[0]:g}° to X (s > 0)", fontsize=10)
    b.legend(fontsize=7)
    for angle in angles:
        part = summary[summary["angle_deg"] == angle]
        c.plot(part["lam"], part["dist_final_median"], "o-", label=f"{angle:g}° to X")
        d.plot(part["lam"], 100 * part["share_against_X"], "o-", label=f"{angle:g}° to X")
    for ax in (c, d):
        ax.set_xscale("symlog", linthresh=1.0)
        ax.set_xlabel("λ (symmetric log scale) [1]")
        ax.legend(fontsize=7)
    c.set_yscale("log")
    c.set_ylabel("median final distance [m]")
    c.set_title("(c) distance to the integral curve at the end, median over the starts", fontsize=10)
    d.set_ylabel("ending against X [% of starts]")
    d.set_ylim(-5, 105)
    d.set_title("(d) geodesics whose final velocity points against X", fontsize=10)
    fig.suptitle(
        "Where g_λ-geodesics go as λ grows (unit Euclidean start speed; the remark after eq. g-lambda)"
    )
    return fig


def figures(folder: Path) -> list[tuple[str, Figure]]:
    """The geodesics figure from the folder's tables and walls."""
    walls = read_table(folder / files.DATA / files.WALLS, files.WALL_COLUMNS)
    paths = read_table(
        folder / files.GEODESIC_PATHS, ("start", "angle_deg", "lam", "s", "x", "y", "distance")
    )
    curves = read_table(folder / files.GEODESIC_CURVES, ("start", "x", "y"))
    summary = read_table(folder / files.GEODESICS_SUMMARY, ("angle_deg", "lam", "dist_final_median"))
    return [("geodesics", geodesics_figure(paths, curves, summary, walls))]
