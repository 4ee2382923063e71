"""rmp study tasks' figure: the distribution of the paired differences per lambda and measure
(an ECDF of the relative change, failures and ties counted), and the outcome against the
leading feature with the rule's threshold."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from rmp.infra.paired import MEASURES
from rmp.output.files import read_table
from rmp.output.paired_figures import VERDICT_MARKERS
from rmp.output.style import legend_beside, subplots
from rmp.studies.tasks import TABLES
from rmp.studies.tasks.predictor import UNITS, WORDS, leading, relative

SHOWN = ("pos_rms", "u2_l2")  # tracking and effort
LAM_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:purple", "tab:brown")


def tasks_figure(paired: pd.DataFrame, rules: pd.DataFrame, tasks: pd.DataFrame) -> Figure:
    """(a, b) ECDF of the relative change [%] of the RMS position error and of the effort over
    the tasks both sides flew, one line per lambda (symlog: the changes span decades), the
    counts of failures in the legend; (c) the leading feature against the position error's
    change at the largest lambda, marked by verdict, with the rule's threshold."""
    fig, axes = subplots(1, 3, figsize=(14, 4.2), layout="constrained")
    lams = sorted(paired["lam"].unique())
    for ax, measure in zip(axes[:2], SHOWN):
        for colour, lam in zip(LAM_COLOURS, lams):
            part = paired[(paired["lam"] == lam) & (paired["measure"] == measure)]
            flown = part[~part["verdict"].isin(["failed", "unresolved"])]
            rel = np.sort(np.asarray(relative(flown), dtype=float))
            failed = int((part["verdict"] == "failed").sum())
            label = f"λ = {lam:g} ({len(rel)} flown, {failed} failed)"
            ax.step(
                rel, np.arange(1, len(rel) + 1) / max(len(part), 1), where="post", color=colour, label=label
            )
        ax.axvline(0.0, color="0.5", lw=0.8)
        ax.set_xscale("symlog", linthresh=1.0)
        ax.set_xlabel(f"change of the {MEASURES[measure].label} vs λ = 0 [%]")
        ax.set_ylabel("share of tasks [1]")
        ax.legend(fontsize=8, loc="upper center", bbox_to_anchor=(0.5, -0.2))
    c = axes[2]
    rule = leading(rules, lams[-1])
    if rule is not None:
        measure = rule["measure"]
        part = paired[(paired["lam"] == lams[-1]) & (paired["measure"] == measure)]
        flown = part[~part["verdict"].isin(["failed", "unresolved"])]
        x = tasks.set_index("task").loc[flown["task"], rule["feature"]].to_numpy(dtype=float)
        rel = np.asarray(relative(flown), dtype=float)
        for verdict, marker in VERDICT_MARKERS.items():
            mine = (flown["verdict"] == verdict).to_numpy()
            if mine.any():
                c.scatter(
                    x[mine],
                    rel[mine],
                    marker=marker[0],
                    s=22,
                    label=verdict,
                    color="0.2" if verdict != "better" else "tab:green",
                )
        c.axvline(
            rule["threshold"], color="tab:red", ls="--", label=f"rule: {rule['side']} {rule['threshold']:.3g}"
        )
        c.set_yscale("symlog", linthresh=1.0)
        unit = UNITS[rule["feature"]]
        c.set_xlabel(f"{WORDS[rule['feature']]}{f' [{unit}]' if unit else ' [1]'}", fontsize=9)
        c.set_ylabel(f"change of the {MEASURES[measure].label} at λ = {lams[-1]:g} [%]")
        legend_beside(c)
    else:  # no feature predicts the change: say so instead of an empty panel
        c.set_axis_off()
        c.text(
            0.5, 0.5, f"no rule predicts the change at λ = {lams[-1]:g}", ha="center", transform=c.transAxes
        )
    fig.suptitle("The preconditioner over many tasks: the paired change, and what predicts it")
    return fig


def figures(folder: Path) -> list[tuple[str, Figure]]:
    """The tasks figure from the folder's tables."""
    paired = read_table(folder / TABLES["paired"], ("task", "lam", "diff", "base"))
    rules = pd.read_csv(folder / TABLES["predictor"])
    tasks = pd.read_csv(folder / TABLES["tasks"])
    return [("tasks", tasks_figure(paired, rules, tasks))]
