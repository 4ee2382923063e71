"""rmp study lambda's figures: λ at fixed gains and the map of where the preconditioner helps."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from rmp.output import files
from rmp.output.files import read_table
from rmp.output.plots import folder_units
from rmp.output.style import quantity_units, subplots

EXPERIMENT_STYLE = {"exact": ("black", "o", "integral curve of X"), "inexact": ("purple", "s", "other curve")}


def lambda_figure(
    curve: pd.DataFrame, joint_best: pd.DataFrame | None, units: dict[str, str] | None = None
) -> Figure:
    """Tracking error and control effort against λ, one panel per experiment and measure, each
    with its own y-axis (so the λ effect shows; a change below 1 % of the value is drawn flat,
    by style.finish): at fixed gains and, if run, at the best gains of the joint sweep (λ = 0
    is the Euclidean law); x: fails the success test; ``units``: the folder's (a vehicle's
    thrust is in N)."""
    units = units or quantity_units()
    rows = [("fixed", e, part) for e, part in curve.groupby("experiment", sort=False)]
    if joint_best is not None:
        rows += [("joint", e, part) for e, part in joint_best.groupby("experiment", sort=False)]
    fig, axes = subplots(len(rows), 2, figsize=(10, 3.0 * len(rows)), layout="constrained", squeeze=False)
    measures = (
        ("pos_rms", r"RMS position error $\|e_q\|$ [m]"),
        ("effort_l2", r"$\|u\|^2_{L^2}$ " + units["effort"]),
    )
    for (kind, e, part), row in zip(rows, axes):
        color, marker, name = EXPERIMENT_STYLE.get(e, ("gray", "x", e))
        part = part.sort_values("lam")
        where = "at the configured gains" if kind == "fixed" else "at the best gains of the joint sweep"
        for ax, (column, label) in zip(row, measures):
            ax.plot(part["lam"], pd.to_numeric(part[column], errors="coerce"), marker=marker, color=color)
            if kind == "fixed" and "success" in part.columns:
                failed = part[~part["success"].astype(bool)]
                ax.plot(
                    failed["lam"],
                    failed[column],
                    "x",
                    color="black",
                    ms=8,
                    ls="none",
                    label="fails the success test",
                )
                if len(failed):
                    ax.legend(fontsize=7)
            ax.set_xlabel(r"$\lambda$ [1]")
            ax.set_ylabel(label, fontsize=8)
            ax.set_title(f"{name}: {label.split(' [')[0]} {where}", fontsize=9)
    fig.suptitle(r"The $\lambda$ study: $\mu = \lambda X$")
    return fig


CATEGORY_COLOURS = {
    "both": "tab:green",
    "tracking": "tab:cyan",
    "effort": "tab:olive",
    "negligible": "0.7",
    "tie": "0.85",
    "trade-off": "tab:orange",
    "worse": "tab:purple",
    "failed": "black",
    "unresolved": "0.5",
}


CATEGORY_WORDS = {
    "both": "better in tracking and effort",
    "tracking": "better tracking, effort tied",
    "effort": "less effort, tracking tied",
    "negligible": "real but negligible (compare.practical)",
    "tie": "tied on every measure",
    "trade-off": "trade-off (better and worse)",
    "worse": "worse",
    "failed": "a flight failed",
    "unresolved": "unresolved (ends otherwise at the finer rate)",
}


def lambda_map_figure(points: pd.DataFrame) -> Figure:
    """Where over (λ, gains) the preconditioner helps, per experiment: the share of gain sets in
    each category against λ, and the category of every gain set (rows, ordered by k_q, k_v, k_R,
    k_Ω) at every λ (columns)."""
    from matplotlib.colors import ListedColormap

    experiments = list(dict.fromkeys(points["experiment"]))
    names = list(CATEGORY_COLOURS)
    fig, axes = subplots(
        2, len(experiments), figsize=(5.5 * len(experiments), 9), layout="constrained", squeeze=False
    )
    for col, e in enumerate(experiments):
        part = points[points["experiment"] == e]
        lams = sorted(part["lam"].unique())
        counts = part.groupby("lam")["category"].value_counts().unstack(fill_value=0)
        counts = counts.reindex(index=lams, columns=names, fill_value=0)
        shares = counts.div(counts.sum(axis=1), axis=0)
        bottom = np.zeros(len(lams))
        for name in names:
            axes[0, col].bar(range(len(lams)), shares[name], bottom=bottom, color=CATEGORY_COLOURS[name])
            bottom = bottom + shares[name].to_numpy()
        axes[0, col].set_xticks(range(len(lams)), [f"{v:g}" for v in lams])
        axes[0, col].set_xlabel("λ [1]")
        axes[0, col].set_ylabel("share of the gain sets [1]")
        axes[0, col].set_title(f"{e}: the preconditioner at λ against λ = 0, same gains", fontsize=9)
        grid = part.pivot_table(
            index=["kq", "kv", "kR", "kOmega"], columns="lam", values="category", aggfunc="first"
        )
        codes = grid.apply(lambda c: c.map({n: i for i, n in enumerate(names)})).to_numpy(dtype=float)
        axes[1, col].imshow(
            codes,
            aspect="auto",
            interpolation="nearest",
            cmap=ListedColormap(list(CATEGORY_COLOURS.values())),
            vmin=-0.5,
            vmax=len(names) - 0.5,
        )
        axes[1, col].set_xticks(range(len(grid.columns)), [f"{v:g}" for v in grid.columns])
        axes[1, col].set_xlabel("λ [1]")
        axes[1, col].set_ylabel(f"gain set ({len(grid)}, by k_q, k_v, k_R, k_Ω)")
        axes[1, col].set_yticks([])
    handles = [Rectangle((0, 0), 1, 1, color=CATEGORY_COLOURS[n]) for n in names]
    fig.legend(handles, [CATEGORY_WORDS[n] for n in names], loc="outside lower center", ncol=4, fontsize=8)
    fig.suptitle("Where the preconditioner helps: every measure, each with its band")
    return fig


def _lambda_from(folder: Path) -> Figure:
    joint = folder / files.LAMBDA_JOINT_BEST
    return lambda_figure(
        read_table(folder / files.LAMBDA_STUDY, ("lam", "pos_rms", "effort_l2")),
        read_table(joint, ("lam",)) if joint.is_file() else None,
        folder_units(folder),
    )


def figures(folder: Path) -> list[tuple[str, Figure]]:
    """λ at fixed gains and the map of where the preconditioner helps, for the tables the
    folder holds."""
    drawn = []
    if (folder / files.LAMBDA_STUDY).is_file():
        drawn.append(("lambda_study", _lambda_from(folder)))
    if (folder / files.LAMBDA_MAP_POINTS).is_file():
        points = read_table(folder / files.LAMBDA_MAP_POINTS, ("lam", "kq", "kv"))
        drawn.append(("lambda_map", lambda_map_figure(points)))
    return drawn
