"""rmp study stability's figure: finite-time Lyapunov exponents along the flight."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib import colormaps
from matplotlib.figure import Figure

from rmp.output import files
from rmp.output.files import read_table
from rmp.output.plots import COLORS
from rmp.output.style import legend_beside, subplots


def stability_figure(table: pd.DataFrame) -> Figure:
    """rmp study stability, a panel per experiment and gain set: the finite-time exponent of the
    tracking error per window at lambda = 0 (the Euclidean law, red) and each lambda (blues),
    the frozen-time diagnostic's abscissa for the same flights (dashed), the slow root of
    s^2 + k_v s + k_q (dotted) and the windows with saturated samples (grey)."""
    experiments = list(dict.fromkeys(table["experiment"]))
    sets = list(dict.fromkeys(table["gain_set"]))
    fig, axes = subplots(
        len(experiments),
        len(sets),
        figsize=(6 * len(sets), 3.8 * len(experiments)),
        squeeze=False,
        layout="constrained",
    )
    lams = sorted(table["lam"].unique())
    blues = dict(zip(lams[1:], colormaps["Blues"](np.linspace(0.45, 0.95, max(1, len(lams) - 1)))))
    for row, e in zip(axes, experiments):
        for ax, g in zip(row, sets):
            part = table[(table["experiment"] == e) & (table["gain_set"] == g)]
            for lam, run in part.groupby("lam", sort=True):
                mid = 0.5 * (run["t_start"] + run["t_end"])
                colour = COLORS["euclidean"] if lam == 0 else blues[lam]
                name = "λ = 0 (Euclidean law)" if lam == 0 else f"λ = {lam:g}"
                z = 3 if lam == 0 else 2  # the Euclidean law on top: where the lines coincide, it shows
                ax.plot(
                    mid, run["ftle_tracking"], "o-", ms=3, color=colour, zorder=z, label=f"{name}: flight"
                )
                ax.plot(mid, run["frozen_abscissa"], "--", lw=1, color=colour, label=f"{name}: frozen-time")
                for w in run[run["saturated"] > 0].itertuples():
                    ax.axvspan(w.t_start, w.t_end, color="0.85", zorder=0)
            ax.axhline(
                part["slow_root"].iloc[0], color="black", ls=":", label="slow root of s² + k_v s + k_q"
            )
            ax.axhline(
                part["attitude_root"].iloc[0], color="green", ls=":", label="slow root of J s² + k_Ω s + k_R"
            )
            ax.axhline(0.0, color="0.5", lw=0.5)
            ax.set_title(f"{e}, {g} gains", fontsize=10)
            ax.set_ylabel("exponent of ‖∂(e_q, e_v)/∂x₀‖ [1/s]")
            ax.set_xlabel("window centre t [s]")
    legend_beside(axes[0][-1], fontsize=7)
    fig.suptitle(
        "Finite-time exponents along the flight (below 0: perturbations of the start shrink); "
        "grey: windows with saturated thrust or torque",
        fontsize=10,
    )
    return fig


def figures(folder: Path) -> list[tuple[str, Figure]]:
    """Exponents along the flight from the folder's stability.csv."""
    columns = ("lam", "t_start", "ftle_tracking", "frozen_abscissa")
    return [("stability", stability_figure(read_table(folder / files.STABILITY, columns)))]
