"""The tasks study's answer as a distribution and its predictor: per lambda and measure the
shares of tasks better / tied / worse / failed with Wilson intervals and the effect sizes;
per feature its rank correlation with the outcome and the best one-feature threshold rule,
fitted on some tasks and judged on the others (the held-out ones, never fitted on)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from rmp.config.schema import TasksConfig
from rmp.infra import paired as pr
from rmp.infra.paired import MEASURES, wilson
from rmp.output.report import markdown_table

FEATURES = ("misalignment_max", "misalignment_mean", "speed_mean", "curvature_max", "thrust_margin")
UNITS = {
    "misalignment_max": "deg",
    "misalignment_mean": "deg",
    "speed_mean": "m/s",
    "curvature_max": "1/m",
    "thrust_margin": "",
}
WORDS = {
    "misalignment_max": "the largest angle between the reference's velocity and X",
    "misalignment_mean": "the mean angle between the reference's velocity and X",
    "speed_mean": "the reference's mean speed",
    "curvature_max": "the reference's largest curvature",
    "thrust_margin": "the thrust margin the reference leaves",
}
RULE_COLUMNS = ["lam", "measure", "feature", "fitted", "held_out", "spearman", "p_value", "threshold", "side"]
RULE_COLUMNS += ["fit_accuracy", "held_out_accuracy", "majority_accuracy", "majority"]
GOLDEN = 0.6180339887498949  # held-out tasks: frac(task * GOLDEN) < holdout, spread over the draw order


def held_out(task: np.ndarray, holdout: float) -> np.ndarray:
    """Whether each task is held out (the rule is judged on it, never fitted on it)."""
    return np.mod(np.asarray(task, dtype=float) * GOLDEN, 1.0) < holdout


def relative(part: pd.DataFrame) -> pd.Series:
    """The difference in per cent of lambda = 0's value (the difference itself where that is 0)."""
    base = part["base"].abs()
    return np.where(base > 0, 100.0 * part["diff"] / base.where(base > 0, 1.0), part["diff"])


def shares(paired: pd.DataFrame) -> pd.DataFrame:
    """Per family (and ``all``), lambda and measure: the tasks, the share of each verdict
    (better, tie, worse, failed, unresolved), Wilson 95 % intervals of the better and worse
    shares, and the median and quartiles of the relative difference [%] over the tasks both
    sides flew."""
    rows = []
    parts = [("all", paired)] + [(f, p) for f, p in paired.groupby("family", sort=True)]
    for family, whole in parts:
        for (lam, measure), part in whole.groupby(["lam", "measure"], sort=True):
            n = len(part)
            row = {"family": family, "lam": lam, "measure": measure, "tasks": n}
            for v in pr.VERDICTS:
                k = int((part["verdict"] == v).sum())
                row[f"share_{v}"] = k / n
                if v in ("better", "worse", "tie"):
                    lo, hi = wilson(k, n)
                    row |= {f"share_{v}_lo": float(lo), f"share_{v}_hi": float(hi)}
            flown = part[~part["verdict"].isin(["failed", "unresolved"])]
            rel = relative(flown)
            q = np.percentile(rel, [25, 50, 75]) if len(flown) else [np.nan] * 3
            row |= {"flown": len(flown), "rel_q25": q[0], "rel_median": q[1], "rel_q75": q[2]}
            rows.append(row)
    order = {m: i for i, m in enumerate(MEASURES)}
    table = pd.DataFrame(rows).assign(rank=lambda f: f["measure"].map(order))
    ranked = table.sort_values(["family", "lam", "rank"], kind="stable")
    return ranked.drop(columns="rank").reset_index(drop=True)


def _threshold(x: np.ndarray, y: np.ndarray) -> tuple[float, str, float]:
    """The rule "helps when x <= theta" (or >= theta) of the highest accuracy on (x, y): theta
    a midpoint between sorted values, the direction, the accuracy. Ties keep the lower theta."""
    values = np.unique(x)
    cuts = (values[:-1] + values[1:]) / 2 if len(values) > 1 else values
    best = (np.nan, "<=", -1.0)
    for side in ("<=", ">="):
        for theta in cuts:
            guess = x <= theta if side == "<=" else x >= theta
            accuracy = float(np.mean(guess == y))
            if accuracy > best[2]:
                best = (float(theta), side, accuracy)
    return best


def rules(paired: pd.DataFrame, tasks: pd.DataFrame, flights: pd.DataFrame, t: TasksConfig) -> pd.DataFrame:
    """Per lambda and feature, over the tasks whose lambda = 0 flight flew to the end: the
    threshold rule for "``t.measure`` is clearly better" (a failed flight at lambda is not),
    fitted on the fitted tasks, with its threshold, direction, fitted accuracy, held-out
    accuracy and the held-out accuracy of always answering the fitted tasks' majority; and,
    over the fitted tasks both sides flew, the Spearman correlation of the feature with the
    relative difference in ``t.measure``."""
    measured = flights[(flights["refine"] == 1) & (flights["lam"] == 0)].set_index("task")
    rows = []
    for lam, part in paired[paired["measure"] == t.measure].groupby("lam", sort=True):
        judged = part[(part["base_status"] == "ok") & (part["verdict"] != "unresolved")]
        x_all = measured.loc[judged["task"]]
        held = held_out(judged["task"].to_numpy(), t.holdout)
        y = (judged["verdict"] == "better").to_numpy()
        flew = (judged["verdict"] != "failed").to_numpy()
        rel = np.asarray(relative(judged), dtype=float)
        majority = bool(np.mean(y[~held]) >= 0.5) if (~held).any() else False
        for name in FEATURES:
            x = x_all[name].to_numpy(dtype=float)
            row = {"lam": lam, "measure": t.measure, "feature": name}
            row |= {"fitted": int((~held).sum()), "held_out": int(held.sum())}
            fit_flown = ~held & flew
            test = pr.rank_correlation(x[fit_flown], rel[fit_flown]) or {
                "spearman": np.nan,
                "p_value": np.nan,
            }
            row |= {"spearman": test["spearman"], "p_value": test["p_value"]}
            if (~held).sum() >= 2 and held.any():
                theta, side, fit = _threshold(x[~held], y[~held])
                guess = x[held] <= theta if side == "<=" else x[held] >= theta
                row |= {"threshold": theta, "side": side, "fit_accuracy": fit}
                row |= {"held_out_accuracy": float(np.mean(guess == y[held]))}
                row |= {"majority_accuracy": float(np.mean(y[held] == majority)), "majority": majority}
            rows.append(row)
    return pd.DataFrame(rows, columns=RULE_COLUMNS)


def leading(rules_table: pd.DataFrame, lam: float) -> pd.Series | None:
    """The rule of the feature with the best fitted accuracy at ``lam`` (then the larger |rho|)."""
    part = rules_table[(rules_table["lam"] == lam)].dropna(subset=["fit_accuracy"])
    if part.empty:
        return None
    ranked = part.assign(strength=part["spearman"].abs().fillna(0))
    return ranked.sort_values(["fit_accuracy", "strength"], ascending=False, kind="stable").iloc[0]


def _pct(x: float) -> str:
    return f"{100 * x:.0f} %"


def rule_sentence(rule: pd.Series) -> str:
    """The rule in one sentence, with its held-out accuracy beside the majority answer's; where
    it does no better than the majority on the held-out tasks, that is what the sentence says."""
    unit = UNITS[rule["feature"]]
    theta = f"{rule['threshold']:.3g}{' ' + unit if unit else ''}"
    words = "at most" if rule["side"] == "<=" else "at least"
    measure = MEASURES[rule["measure"]].label
    right, held, majority = (
        _pct(rule["held_out_accuracy"]),
        int(rule["held_out"]),
        _pct(rule["majority_accuracy"]),
    )
    answer = "it lowers it" if rule["majority"] else "it does not lower it"
    if rule["held_out_accuracy"] <= rule["majority_accuracy"]:
        return (
            f"At λ = {rule['lam']:g} no task feature predicts whether the preconditioner lowers the "
            f"{measure}: the best fitted rule ({rule['feature']} {rule['side']} {theta}) is right on "
            f"{right} of {held} held-out tasks, always answering '{answer}' on {majority}."
        )
    return (
        f"At λ = {rule['lam']:g} the preconditioner lowers the {measure} when {WORDS[rule['feature']]} "
        f"is {words} {theta}: right on {right} of {held} held-out tasks (always answering "
        f"'{answer}': {majority})."
    )


def report(shares_table: pd.DataFrame, rules_table: pd.DataFrame, t: TasksConfig) -> str:
    """TASKS.md: the rule and the shares with intervals first, then the tables."""
    lines = ["# When does the preconditioner help? The tasks study", ""]
    head = []
    for lam in sorted(shares_table["lam"].unique()):
        rule = leading(rules_table, lam)
        if rule is not None:
            head.append(rule_sentence(rule))
        row = shares_table[(shares_table["family"] == "all") & (shares_table["lam"] == lam)]
        row = row[row["measure"] == t.measure].iloc[0]
        better = (
            f"{_pct(row['share_better'])} [{_pct(row['share_better_lo'])}, {_pct(row['share_better_hi'])}]"
        )
        worse = f"{_pct(row['share_worse'])} [{_pct(row['share_worse_lo'])}, {_pct(row['share_worse_hi'])}]"
        head.append(
            f"λ = {lam:g}, {MEASURES[t.measure].label}: better in {better}, negligible "
            f"{_pct(row['share_negligible'])}, tied {_pct(row['share_tie'])}, "
            f"worse {worse}, failed {_pct(row['share_failed'])} of {int(row['tasks'])} tasks; "
            f"median change {row['rel_median']:+.3g} %."
        )
    lines += ["\n".join(head), "", "## Shares per family, lambda and measure", ""]
    lines += [markdown_table(shares_table), "", "## The features and the rules", ""]
    lines += [markdown_table(rules_table), ""]
    return "\n".join(lines)
