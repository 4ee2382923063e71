"""rmp study sensitivity's figure: shares of better/tied/worse and their drivers."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from rmp.output import files
from rmp.output.files import read_table
from rmp.output.style import subplots

VERDICT_COLOURS = {
    "better": "tab:green",
    "negligible": "0.6",
    "tie": "0.8",
    "worse": "tab:purple",
    "failed": "black",
}


MEASURE_WORDS = {
    "pos_rms": "RMS position",
    "vel_rms": "RMS velocity",
    "pos_settled": "settled position",
    "u2_l2": "effort",
    "u2_peak": "peak effort",
    "success": "success test",
}


def sensitivity_figure(summary: pd.DataFrame, drivers: pd.DataFrame) -> Figure:
    """rmp study sensitivity: per claim (experiment, gain set, λ, measure) the shares of the
    design's samples in which the preconditioner is clearly better, tied, clearly worse or
    failed; beside it Spearman's ρ of each parameter with the claim's difference, * where
    Holm's corrected p < 0.05, blank where the pair is null by construction or untestable."""
    keys = ["experiment", "gain_set", "lam", "measure"]
    claims = summary[keys].drop_duplicates()
    labels = [
        f"{e} · {g} · λ={lam:g} · {MEASURE_WORDS.get(m, m)}"
        for e, g, lam, m in claims.itertuples(index=False)
    ]
    parameters = list(dict.fromkeys(drivers["parameter"])) if len(drivers) else []
    height = 1.2 + 0.22 * len(claims)
    fig, (left, right) = subplots(
        1, 2, figsize=(8 + 0.6 * max(len(parameters), 1), height), layout="constrained", width_ratios=(1.1, 1)
    )
    y = np.arange(len(claims))  # row i of the drivers' map: the first claim on top in both
    start = np.zeros(len(claims))
    for verdict, colour in VERDICT_COLOURS.items():
        column = f"share_{verdict}"  # a folder of an earlier release may lack one
        share = summary[column].to_numpy() if column in summary else np.zeros(len(summary))
        left.barh(y, share, left=start, color=colour, label=verdict, height=0.8)
        start = start + share
    left.set_yticks(y, labels, fontsize=7)
    left.set_ylim(len(claims) - 0.5, -0.5)  # the map's rows, without margins
    left.set_ylabel("claim (experiment · gain set · λ · measure)", fontsize=8)
    left.set_xlim(0, 1)
    left.set_xlabel("share of the design's samples [1]")
    left.set_title("the preconditioner against λ = 0, per claim", fontsize=9)
    fig.legend(*left.get_legend_handles_labels(), fontsize=7, ncol=4, loc="outside lower center")
    grid = np.full((len(claims), max(len(parameters), 1)), np.nan)
    marks = np.zeros_like(grid, dtype=bool)
    index = {tuple(k): i for i, k in enumerate(claims.itertuples(index=False))}
    for r in drivers.itertuples():
        i, j = index[(r.experiment, r.gain_set, r.lam, r.measure)], parameters.index(r.parameter)
        grid[i, j], marks[i, j] = r.spearman, r.p_holm < 0.05
    image = right.imshow(grid, cmap="coolwarm", vmin=-1, vmax=1, aspect="auto")
    for i, j in zip(*np.nonzero(marks)):
        right.text(j, i, "*", ha="center", va="center", fontsize=12, weight="bold")
    right.set_yticks([])
    right.set_ylabel("the claims, row by row as on the left", fontsize=8)
    right.set_xticks(range(len(parameters)), parameters, rotation=60, ha="right", fontsize=7)
    right.set_xlabel("parameter", fontsize=8)
    fig.colorbar(image, ax=right, label="Spearman ρ with the difference [1]", shrink=0.5)
    right.set_title("drivers (*: Holm p < 0.05; blank: null or untestable)", fontsize=9)
    fig.suptitle("The paired ablation under the paper's unreported parameters")
    return fig


def figures(folder: Path) -> list[tuple[str, Figure]]:
    """Shares and drivers from the folder's sensitivity tables."""
    summary = read_table(folder / files.SENSITIVITY_SUMMARY, ("lam", "share_better", "share_failed"))
    return [("sensitivity", sensitivity_figure(summary, read_table(folder / files.SENSITIVITY_DRIVERS)))]
