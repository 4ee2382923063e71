"""The paired ablation in words, at length: the one-minute answer, then the details (per λ,
per corridor, why, the paper's protocol), as COMPARE.md, REPORT.md's section and the terminal's
lines; every sentence and number read off the tables rmp.studies.compare computes."""

from __future__ import annotations

import numpy as np
import pandas as pd

from rmp.output.verdict import (
    SHORT,
    TITLES,
    WORDS,
    Context,
    by_lambda,
    lead,
    mm,
    pct,
    row_gains,
    signed,
    summary,
    summary_table,
    when,
)


def details(tabs: dict[str, pd.DataFrame], ctx: Context) -> list[str]:
    """Per experiment: ΔRMS position error and Δeffort by gain set, tensor and λ; after the
    transient and by corridor at the law's λ; the paper's protocol; why."""
    paired, protocol, why = tabs["paired"], tabs["protocol"], tabs["why"]
    lines = []
    for e in dict.fromkeys(paired["experiment"]):
        part = paired[paired["experiment"] == e]
        whole = part[part["segment"] == "all"]
        title = TITLES.get(e, e)
        lines += [f"### {title[0].upper() + title[1:]} (`{e}`)", ""] + _lambda_table(whole)
        failed = whole[(whole["verdict"] == "failed") & (whole["measure"] == "pos_rms")]
        for r in failed.itertuples():
            lines.append(
                f"- {r.gain_set} gains, {r.tensor} tensor, λ = {r.lam:g}: {r.status} / λ = 0 {r.base_status}."
            )
        lines += _segment_lines(part, ctx)
        lines += _protocol_lines(protocol[protocol["experiment"] == e], whole, ctx, e)
        lines += [_why_line(r, ctx) for r in why[why["experiment"] == e].itertuples()] + [""]
    return lines


def _lambda_table(whole: pd.DataFrame) -> list[str]:
    """Whole flights: ΔRMS position error and Δ‖u‖²_L2 with their verdicts, by gain set and
    tensor (rows) and λ (columns)."""
    lines = ["Whole flight, preconditioned − λ = 0: ΔRMS position error, Δ‖u‖²_L2 and their verdicts:", ""]
    lams = sorted(whole["lam"].unique())
    lines += ["| gain set (kR, kq, kv, kΩ) | tensor | " + " | ".join(f"λ = {v:g}" for v in lams) + " |"]
    lines += ["|" + "---|" * (2 + len(lams))]
    for (label, tensor), group in whole.groupby(["gain_set", "tensor"], sort=False):
        cells = []
        for v in lams:
            at = group[group["lam"] == v].set_index("measure")
            if at.empty:
                cells.append("")
                continue
            pos, u2 = at.loc["pos_rms"], at.loc["u2_l2"]
            effort = f"{signed(100 * u2['rel_diff'])} % ({WORDS[u2['verdict']]})"
            cells.append(f"{mm(pos['diff'])} ({WORDS[pos['verdict']]}), {effort}")
        lines.append(f"| {label} {row_gains(group.iloc[0])} | {tensor} | " + " | ".join(cells) + " |")
    return lines + [""]


def _segment_lines(part: pd.DataFrame, ctx: Context) -> list[str]:
    """At the law's λ and first tensor: the position error after the transient, and ΔRMS by
    corridor of p_d, per gain set."""
    here = (part["lam"] == ctx.lam) & (part["tensor"] == ctx.tensors[0]) & (part["measure"] == "pos_rms")
    lines = [
        f"- {r.gain_set} gains at λ = {ctx.lam:g}, after the transient (from t = {r.split_time:.2f} s, "
        f"when the λ = 0 flight's ‖e_q‖ first falls below {1000 * ctx.transient_tol:g} mm): the "
        f"preconditioned flight's position error is clearly lower {pct(r.share_better)}, tied "
        f"{pct(r.share_tie)} and clearly higher {pct(r.share_worse)} of the time "
        f"(ΔRMS {mm(r.diff)}, {WORDS[r.verdict]})."
        for r in part[here & (part["segment"] == "rest")].itertuples()
    ]
    corridors = part[here & part["segment"].str.startswith("corridor")]
    for label, group in corridors.groupby("gain_set", sort=False):
        cells = ", ".join(f"{r.segment[-1]}: {mm(r.diff)} ({WORDS[r.verdict]})" for r in group.itertuples())
        lines.append(f"- {label} gains at λ = {ctx.lam:g}, ΔRMS by corridor of p_d: {cells}.")
    return lines


def _why_line(r, ctx: Context) -> str:
    """The damping the preconditioner adds along the reference beside the fitted decay rates."""
    return (
        f"- Why, {r.gain_set} gains: along the reference the preconditioner at λ = {r.lam:g} adds "
        f"damping from {r.added_damping_min:+.3f} to {r.added_damping_max:+.3f} /s (median "
        f"{r.added_damping_median:+.3f}), at most {pct(r.added_damping_max_over_kv)} of k_v = {r.kv:g}; "
        f"the slow root of s² + k_v s + k_q decays at {r.slow_rate:.3f} /s, and log‖e_q‖ on "
        f"{ctx.fit_window[0]:g}–{ctx.fit_window[1]:g} s decays at {_rate(r.decay_rate_lam0)} (λ = 0) "
        f"and {_rate(r.decay_rate)} (λ = {r.lam:g})."
    )


def _rate(x: float) -> str:
    return "— (not flown there)" if not np.isfinite(x) else f"{x:.3f} /s"


def _protocol_lines(protocol: pd.DataFrame, whole: pd.DataFrame, ctx: Context, e: str) -> list[str]:
    """The paper's protocol (each law with its own gains), always with its tie share, beside the
    control that removes the preconditioner."""
    lines = []
    for label, group in protocol.groupby("precond_gains", sort=False):
        own, bare = group[group["lam"] == ctx.lam].iloc[0], group[group["lam"] == 0].iloc[0]
        sentence = (
            f"- The paper's protocol, each law with its own gains ({label} against {own.euclid_gains}): the "
            f"preconditioned law has the lower position error {pct(own.lower_fraction)} of the time "
            f"(clearly lower {pct(own.better)}, tied within the band {pct(own.tie)}, clearly higher "
            f"{pct(own.worse)})"
        )
        if e in ctx.paper:
            sentence += f" (the paper reports {ctx.paper[e][1]})"
        if bare.pos_rms == bare.pos_rms_euclid and bare.lower_fraction == 0:
            sentence += (
                f". Both laws' {label.split('_')[0]} gains are the same here, so the protocol compares the "
                "preconditioner alone"
            )
        else:
            at = whole[
                whole["gain_set"].str.split("+").apply(lambda names: label in names)
                & (whole["lam"] == ctx.lam)
                & (whole["tensor"] == ctx.tensors[0])
                & (whole["measure"] == "pos_rms")
            ]
            tied = not at.empty and at.iloc[0]["verdict"] == "tie"
            sentence += (
                f". With the same {label} gains and no preconditioner (λ = 0) the share is "
                f"{pct(bare.lower_fraction)} (tied {pct(bare.tie)})"
            )
            sentence += (
                f": λ = {ctx.lam:g} and λ = 0 tie in RMS position error, so the share measures the two gain "
                "sets, not the preconditioner"
                if tied
                else f"; the preconditioner itself moves the RMS error by {mm(own.pos_rms - bare.pos_rms)}"
            )
        lines.append(sentence + ".")
    return lines


def in_a_minute(tabs: dict[str, pd.DataFrame], ctx: Context) -> list[str]:
    """The one-minute answer as a Markdown block, above the verdict's table."""
    lines = summary(tabs["verdicts"], tabs["paired"], ctx.tensors, "the table and the sentences below")
    return ["**In a minute.**", "", "```text", *lines, "```", ""]


def compare_markdown(tabs: dict[str, pd.DataFrame], ctx: Context) -> str:
    """COMPARE.md: the one-minute answer, the lead, the table, the sentences for every tensor,
    then the details."""
    first = ctx.tensors[0]
    lines = [
        "# Does preconditioning help? The paired ablation",
        "",
        "Written by `rmp compare` (docs/compare.md); every number is computed from the flights whose",
        "tables are the CSVs beside this file (compare_paired.csv: one row per comparison, segment and",
        "measure, with the band used).",
        "",
        *in_a_minute(tabs, ctx),
        lead(ctx),
        "",
        f"Whole flight, {first} tensor, the number of gain sets by verdict:",
        "",
        summary_table(tabs["verdicts"], tabs["paired"], first),
        "",
        "**When it helps**:",
        "",
        *when(tabs["verdicts"], tabs["paired"], first),
        "",
    ]
    for tensor in ctx.tensors[1:]:
        lines += [f"With the {tensor} tensor:", "", *when(tabs["verdicts"], tabs["paired"], tensor), ""]
    return "\n".join(lines + details(tabs, ctx)) + "\n"


def report_section(tabs: dict[str, pd.DataFrame], ctx: Context) -> list[str]:
    """REPORT.md's first screen: the one-minute answer, the lead, the table λ × experiment ×
    measure, the sentences."""
    first = ctx.tensors[0]
    lines = [
        *in_a_minute(tabs, ctx),
        lead(ctx),
        "",
        f"Whole flight, {first} tensor, the number of gain sets by verdict:",
        "",
        summary_table(tabs["verdicts"], tabs["paired"], first),
        "",
        "**When it helps**:",
        "",
    ]
    lines += when(tabs["verdicts"], tabs["paired"], first)
    for tensor in ctx.tensors[1:]:
        part = tabs["verdicts"][tabs["verdicts"]["tensor"] == tensor]
        bits = [f"{SHORT.get(e, e)}: {by_lambda(g)}" for e, g in part.groupby("experiment", sort=False)]
        lines += [f"- With the {tensor} tensor, the outcomes by λ: " + "; ".join(bits) + "."]
    return lines


def terminal_lines(tabs: dict[str, pd.DataFrame], ctx: Context, where: str) -> list[str]:
    """The one-minute answer (:func:`summary`) that ends rmp compare, rmp reproduce and rmp verify."""
    return summary(tabs["verdicts"], tabs["paired"], ctx.tensors, where)


def context_of(tabs: dict[str, pd.DataFrame]) -> Context:
    """The Context the tables imply (for reading a folder back: no band text, no settings)."""
    verdicts, protocol = tabs["verdicts"], tabs["protocol"]
    lams = protocol["lam"][protocol["lam"] > 0]
    lam = float(lams.iloc[0]) if len(lams) else 0.0
    return Context("", "", lam, tuple(dict.fromkeys(verdicts["tensor"])), 0.0, (0.0, 0.0))
