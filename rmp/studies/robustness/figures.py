"""rmp study robustness' figures: the paired protocol's differences, or each law at its own gains."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from rmp.output import files
from rmp.output.files import read_table
from rmp.output.paired_figures import (
    SET_COLOURS,
    ablation_points,
    compare_legend,
)
from rmp.output.plots import COLORS, LABELS
from rmp.output.style import legend_beside, quantity_units, subplots


def own_gains_figure(table: pd.DataFrame) -> Figure:
    """The own-gains protocol, per experiment: the distribution (empirical CDF) of the RMS
    position error and of the effort over the Monte-Carlo samples, one curve per law and
    Omega_d method (autodiff dashed); failed runs end the curve early."""
    experiments = list(dict.fromkeys(table["experiment"]))
    fig, axes = subplots(
        len(experiments), 2, figsize=(10, 3.6 * len(experiments)), layout="constrained", squeeze=False
    )
    for e, row in zip(experiments, axes):
        for (c, o), part in table[table["experiment"] == e].groupby(["controller", "omega_d"], sort=False):
            n = len(part)
            method = r", autodiff $\Omega_d$" if o == "autodiff" else ""
            for ax, column in zip(row, ("pos_rms", "u2_l2")):
                values = np.sort(part.loc[part["status"] == "ok", column].to_numpy())
                ax.step(
                    values,
                    np.arange(1, len(values) + 1) / n,
                    where="post",
                    color=COLORS.get(c, "gray"),
                    linestyle="--" if o == "autodiff" else "-",
                    label=f"{LABELS.get(c, c)}{method} ({part['success'].mean():.0%} succeed)",
                )
        row[0].set_xlabel(r"RMS position error [m]")
        row[1].set_xlabel(r"$\|u\|^2_{L^2}$ " + quantity_units()["effort"])  # the ideal body only
        for ax in row:
            ax.set_ylabel("share of samples [1]")
            ax.set_title(f"{e}", fontsize=10)
            legend_beside(ax)
    fig.suptitle(
        "Robustness, each law at its own gains (mixes the gains and the preconditioner): start offsets, "
        "mass and inertia errors, a constant force, measurement noise",
        fontsize=10,
    )
    return fig


OUTCOME_COLOURS = {
    "better": "tab:green",
    "trade-off": "tab:olive",
    "negligible": "darkgray",
    "tie": "lightgray",
    "worse": "tab:purple",
    "failed": "black",
    "unresolved": "tab:brown",
}


def robustness_figure(paired: pd.DataFrame, summary: pd.DataFrame) -> Figure:
    """The paired protocol, per experiment: the share of samples with each outcome per gain set
    and lambda; per sample the difference of the RMS position error and of the effort against
    the same draw at lambda = 0, with its band and verdict; each side's failure rate with its
    95 % interval."""
    from rmp.output.verdict import gains_text

    groups = list(dict.fromkeys(zip(summary["experiment"], summary["omega_d"])))
    fig, axes = subplots(len(groups), 4, figsize=(17, 3.8 * len(groups)), layout="constrained", squeeze=False)
    sets = list(dict.fromkeys(summary["gain_set"]))
    for (e, o), row in zip(groups, axes):
        part = summary[(summary["experiment"] == e) & (summary["omega_d"] == o)]
        labels = [f"{gains_text(g)}, λ = {lam:g}" for g, lam in zip(part["gain_set"], part["lam"])]
        left = np.zeros(len(part))
        for outcome, colour in OUTCOME_COLOURS.items():
            column = f"share_{outcome.replace('-', '_')}"  # a folder of an earlier release may lack one
            share = part[column].to_numpy() if column in part else np.zeros(len(part))
            first = (e, o) == groups[0]
            row[0].barh(labels, share, left=left, color=colour, label=outcome if first else None)
            left += share
        row[0].set_xlabel("share of samples (outcome over every measure) [1]")
        row[0].set_ylabel("gain set, λ", fontsize=8)
        row[0].invert_yaxis()
        for ax, (measure, ylabel, scale) in zip(row[1:3], ROBUSTNESS_ROWS):
            lines = paired[
                (paired["experiment"] == e) & (paired["omega_d"] == o) & (paired["measure"] == measure)
            ]
            for k, g in enumerate(sets):
                mine = lines[lines["gain_set"] == g]
                jitter = (k - (len(sets) - 1) / 2) * 0.12 + 0.05 * np.sin(mine["sample"].to_numpy())
                x = mine["lam"].to_numpy() + jitter
                ablation_points(ax, mine, SET_COLOURS[k % len(SET_COLOURS)], scale, x, 4)
            ax.axhline(0, color="black", lw=0.6)
            ax.set_xlabel("λ (each against the same draw at λ = 0) [1]")
            ax.set_ylabel(ylabel + " (below 0: λ better)")
        for k, g in enumerate(sets):
            mine = part[part["gain_set"] == g]
            x = np.concatenate([[0.0], mine["lam"].to_numpy()]) + 0.1 * k
            rate = np.concatenate([mine["lambda_0_failed"].to_numpy()[:1], mine["lambda_failed"].to_numpy()])
            lo = np.concatenate(
                [mine["lambda_0_failed_lo"].to_numpy()[:1], mine["lambda_failed_lo"].to_numpy()]
            )
            hi = np.concatenate(
                [mine["lambda_0_failed_hi"].to_numpy()[:1], mine["lambda_failed_hi"].to_numpy()]
            )
            share = rate / mine["samples"].to_numpy()[0]
            colour = SET_COLOURS[k % len(SET_COLOURS)]
            row[3].errorbar(
                x, share, yerr=np.maximum([share - lo, hi - share], 0), fmt="o-", color=colour, capsize=3
            )
        row[3].set_ylim(-0.02, 1.02)
        row[3].set_xlabel("λ [1]")
        row[3].set_ylabel("failed (collided, left, diverged)\nshare of samples, 95 % interval [1]")
        for ax in row:
            ax.set_title(f"{e}, Ω_d by {o.replace('_', ' ')}", fontsize=10)
    compare_legend(fig, sets, set(), "a side failed (collided, left the maze, diverged)", ncol=4)
    legend_beside(axes[0][0], fontsize=7, title="outcome", title_fontsize=7)  # not on the bars
    fig.suptitle(
        "Robustness, paired: each perturbation draw flown at λ = 0 and at λ with the same gains "
        "(start offsets, mass and inertia errors, a constant force, measurement noise)",
        fontsize=10,
    )
    return fig


ROBUSTNESS_ROWS = (
    ("pos_rms", "ΔRMS position error [mm]", "mm"),
    ("u2_l2", r"Δ effort $\|u\|^2_{L^2}$ [% of λ = 0]", "percent"),
)


def _robustness_from(folder: Path) -> Figure:
    """The paired protocol's figure when the folder has its tables, else the own-gains one."""
    paired = folder / files.ROBUSTNESS_FILES["paired"]
    if paired.is_file():
        return robustness_figure(
            read_table(paired, ("lam", "diff", "band")),
            read_table(folder / files.ROBUSTNESS_SUMMARY, ("lam", "lambda_failed", "lambda_0_failed")),
        )
    return own_gains_figure(read_table(folder / files.ROBUSTNESS, ("pos_rms", "u2_l2")))


def figures(folder: Path) -> list[tuple[str, Figure]]:
    """The robustness figure of the folder's protocol."""
    return [("robustness", _robustness_from(folder))]
