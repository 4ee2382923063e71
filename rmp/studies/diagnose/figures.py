"""rmp diagnose's figures: the frozen-time diagnostic over the maze and over time."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from rmp.output import files
from rmp.output.files import read_table
from rmp.output.style import legend_beside


def diagnose_figure(table: pd.DataFrame, walls: pd.DataFrame | None, experiment: str, law: str) -> Figure:
    """The diagnostic of the preconditioned law's form ``law`` over the maze (damping added along
    the motion) and over time: spectral abscissae, added damping and stiffness, tracking errors."""
    fig = Figure(figsize=(12, 8.5), layout="constrained")
    grid = fig.add_gridspec(3, 2, width_ratios=(1, 1.6))
    ax = fig.add_subplot(grid[:, 0])
    if walls is not None:
        for w in walls.itertuples():
            ax.plot([w.x0, w.x1], [w.y0, w.y1], color="black", lw=2)
    column = f"{law}_damping_t"
    limit = max(float(np.abs(table[column]).max()), 1e-6)
    dots = ax.scatter(
        table["x"], table["y"], c=table[column], cmap="coolwarm_r", vmin=-limit, vmax=limit, s=6
    )
    fig.colorbar(dots, ax=ax, label="damping added along the motion [1/s] (blue: adds)", shrink=0.6)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title("(a) over the maze")
    t = table["t"]
    a1 = fig.add_subplot(grid[0, 1])
    forms = (("euclidean", "red", "Euclidean"), ("section5", "blue", "preconditioned, Section V's form"))
    for name, color, label in forms + (("full", "tab:cyan", "preconditioned, full form"),):
        a1.plot(t, table[f"{name}_abscissa"], color=color, lw=1.2, label=label)
    a1.set_ylabel("max Re(eig A) [1/s]")
    a1.set_title("(b) spectral abscissa of the 6x6 error matrix (below 0: decaying)")
    a1.set_xlabel("t [s]")
    legend_beside(a1)
    a2 = fig.add_subplot(grid[1, 1], sharex=a1)
    for column, color, label in (
        ("section5_damping_t", "blue", "damping added, Section V's form [1/s]"),
        ("full_damping_t", "tab:cyan", "damping added, full form [1/s]"),
        ("full_stiffness_t", "purple", "stiffness added, full form [1/s²]"),
    ):
        a2.plot(t, table[column], color=color, lw=1.2, label=label)
    a2.axhline(0, color="gray", lw=0.8)
    a2.set_ylabel("[1/s], [1/s²]")
    a2.set_title("(c) what the preconditioner adds along the motion, t'ΔD t and t'ΔK t")
    a2.set_xlabel("t [s]")
    legend_beside(a2)
    a3 = fig.add_subplot(grid[2, 1], sharex=a1)
    if "pos_err_euclidean" in table.columns:
        for name, color, label in (
            ("euclidean", "red", "Euclidean law"),
            ("preconditioned", "blue", "preconditioned law"),
        ):
            a3.plot(t, table[f"pos_err_{name}"], color=color, lw=1.2, label=label)
        a3.set_yscale("log")
    top = a3.get_ylim()[1] if a3.lines else 1
    a3.fill_between(
        t,
        0,
        top,
        where=table["helps"] == 1,
        color="blue",
        alpha=0.08,
        step="mid",
        label="the Remark says it helps",
    )
    legend_beside(a3)
    a3.set_ylabel("‖e_q‖ [m]")
    a3.set_title("(d) simulated position error, same gains; shaded: the preconditioner helps", fontsize=10)
    a3.set_xlabel("t [s]")
    fig.suptitle(f"Frozen-time diagnostic, {experiment} experiment")
    return fig


def figures(folder: Path) -> list[tuple[str, Figure]]:
    """The diagnostic of each experiment in the folder's diagnose_summary.csv."""
    walls = folder / files.DATA / files.WALLS
    summary = read_table(folder / files.DIAGNOSE_SUMMARY, ("share_of_time",))
    figures = []
    for experiment, law in summary.groupby("experiment", sort=False)["law"].first().items():
        table = read_table(
            folder / files.DATA / files.diagnose_csv(experiment), ("t", "x", "y", "helps", f"{law}_damping_t")
        )
        figures.append(
            (
                f"diagnose_{experiment}",
                diagnose_figure(
                    table, read_table(walls, files.WALL_COLUMNS) if walls.is_file() else None, experiment, law
                ),
            )
        )
    return figures
