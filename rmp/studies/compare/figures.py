"""rmp compare's figure: the paired differences against λ (docs/compare.md)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from rmp.output import files
from rmp.output.files import read_table
from rmp.output.paired_figures import (
    SET_COLOURS,
    ablation_line,
    clip_outliers,
    compare_legend,
)
from rmp.output.style import subplots

EFFORT_LINEAR = 10.0  # [%]: effort changes and bands within it are drawn on a linear axis, beyond it symlog


COMPARE_ROWS = (  # measure, y label, scale of the difference (mm, or % of the baseline)
    ("pos_rms", "ΔRMS position error [mm]", "mm"),
    ("pos_settled", "Δ settled position error [mm]", "mm"),
    ("u2_l2", r"Δ effort $\|u\|^2_{L^2}$ [% of λ = 0]", "percent"),
)


def compare_figure(paired: pd.DataFrame) -> Figure:
    """The paired ablation against λ, whole flight: per experiment the change of the RMS and of
    the settled position error and of the effort, per gain set (colour) and tensor (line); the
    bar on each point is the band its verdict used, and the marker is the verdict (▼ better,
    ○ tied, ▲ worse, × failed at the top edge); a millimetre panel's outliers are arrows at its
    edge with their values (paired_figures.clip_outliers). Below zero the preconditioner is
    better."""
    whole = paired[paired["segment"] == "all"]
    experiments = list(dict.fromkeys(whole["experiment"]))
    fig, axes = subplots(
        len(COMPARE_ROWS),
        len(experiments),
        figsize=(max(5.8 * len(experiments), 9.0), 10.5),
        layout="constrained",
        squeeze=False,
    )
    sets = list(dict.fromkeys(whole["gain_set"]))
    for col, e in enumerate(experiments):
        for row, (measure, label, scale) in enumerate(COMPARE_ROWS):
            ax = axes[row, col]
            ax.axhline(0, color="black", lw=0.8)
            part = whole[(whole["experiment"] == e) & (whole["measure"] == measure)]
            points = []
            for k, name in enumerate(sets):
                colour = SET_COLOURS[k % len(SET_COLOURS)]
                for tensor, lines in part[part["gain_set"] == name].groupby("tensor", sort=False):
                    spread = 1.04 ** (k - (len(sets) - 1) / 2)  # the gain sets side by side
                    drawn = ablation_line(ax, lines.sort_values("lam"), colour, tensor, scale, spread)
                    points.append((*drawn, colour))
            ax.set_xscale("log")
            if scale == "percent" and np.abs(ax.dataLim.intervaly).max() > EFFORT_LINEAR:
                ax.set_yscale("symlog", linthresh=EFFORT_LINEAR)  # changes from 1 % to thousands of %
            elif scale == "mm":
                clip_outliers(ax, points)
            lams = sorted(part["lam"].unique())
            ax.set_xticks(lams, [f"{v:g}" for v in lams])
            ax.minorticks_off()
            ax.set_xlabel("λ [1]")
            ax.set_ylabel(label)
            ax.set_title(f"{e}: preconditioned − λ = 0, same gains (below 0: better)", fontsize=9)
    compare_legend(fig, sets, set(whole["tensor"]))
    fig.suptitle("Paired ablation: what the preconditioner changes at equal gains")
    return fig


def figures(folder: Path) -> list[tuple[str, Figure]]:
    """The paired differences against λ, from the folder's compare_paired.csv."""
    paired = read_table(folder / files.COMPARE_FILES["paired"], ("lam", "diff", "band"))
    return [("compare_lambda", compare_figure(paired))]
