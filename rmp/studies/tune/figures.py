"""rmp tune's figure: the descent of the smoothed objective."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from rmp.output import files
from rmp.output.files import read_table
from rmp.output.plots import folder_units
from rmp.output.style import quantity_units, subplots


def tune_figure(path: pd.DataFrame, units: dict[str, str] | None = None) -> Figure:
    """rmp tune: the objective at each iterate, smooth (what L-BFGS-B minimises) and strict (the
    sweep's), beside the start's; x: the effort of an iterate that fails the strict test (it
    has no strict objective)."""
    fig, ax = subplots(figsize=(7, 4), layout="constrained")
    ax.plot(path["iteration"], path["smooth_objective"], "o-", color="gray", ms=3, label="smooth objective")
    ax.plot(path["iteration"], path["objective"], "o-", color="blue", ms=4, label="strict objective")
    failed = path[~path["success"].astype(bool)]
    if len(failed):
        effort = failed["effort_l2"] + failed["effort_peak_quarter"]
        ax.plot(
            failed["iteration"],
            effort,
            "x",
            color="red",
            ms=9,
            mew=2,
            label="fails the strict test (its effort)",
        )
    start = path["objective"].iloc[0]
    if np.isfinite(start):
        ax.axhline(start, color="black", ls="--", lw=1, label="start")
    ax.set_xlabel("L-BFGS-B iteration [count]")
    unit = (units or quantity_units())["objective"]
    ax.set_ylabel(r"$\|u\|^2_{L^2} + \frac{1}{4}\max\|u\|^2$" + f" {unit}", fontsize=8)
    ax.legend(fontsize=8)
    fig.suptitle("rmp tune: the objective along the optimiser's path")
    return fig


def figures(folder: Path) -> list[tuple[str, Figure]]:
    """The descent from the folder's tune_path.csv."""
    path = read_table(folder / files.TUNE_PATH, ("iteration", "smooth_objective", "effort_l2"))
    return [("tune", tune_figure(path, folder_units(folder)))]
