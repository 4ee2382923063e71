"""rmp study peer's figure: rmp's Euclidean law beside rotorpy's SE3Control."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from rmp.output import files
from rmp.output.files import read_table
from rmp.output.plots import COLORS
from rmp.output.style import subplots


def peer_figure(traces: pd.DataFrame) -> Figure:
    """rmp study peer, a panel per experiment: the position error of rmp's Euclidean law and of
    rotorpy's SE3Control (matched gains, its gains) on rotorpy's vehicle, log scale."""
    experiments = list(dict.fromkeys(traces["experiment"]))
    fig, axes = subplots(
        1, len(experiments), figsize=(6 * len(experiments), 3.8), squeeze=False, layout="constrained"
    )
    styles = {"rmp euclidean": (COLORS["euclidean"], "-"), "SE3Control, matched gains": ("black", "--")}
    for ax, e in zip(axes[0], experiments):
        for name, run in traces[traces["experiment"] == e].groupby("controller", sort=False):
            colour, line = styles.get(name, ("0.5", ":"))
            ax.semilogy(run["t"], np.maximum(run["pos_err"], 1e-6), line, color=colour, label=name)
        ax.set_title(e, fontsize=10)
        ax.set_xlabel("t [s]")
        ax.set_ylabel("‖e_q‖ [m]")
    axes[0][-1].legend(fontsize=8)
    fig.suptitle("Lee et al.'s law on rotorpy's vehicle: rmp's and rotorpy's SE3Control", fontsize=10)
    return fig


def figures(folder: Path) -> list[tuple[str, Figure]]:
    """rmp's and rotorpy's SE3Control from the folder's peer_traces.csv."""
    return [("peer", peer_figure(read_table(folder / files.PEER_TRACES, ("t", "pos_err"))))]
