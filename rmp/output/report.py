"""REPORT.md: the reproduction's numbers beside the paper's, and where they differ."""

from __future__ import annotations

from pathlib import Path
from typing import Mapping

import numpy as np
import pandas as pd

from rmp.config.paper import PAPER_FRACTION, PAPER_SHARES, paper_gains
from rmp.control.laws import GAIN_KEYS
from rmp.output import ablation_text, files, verdict
from rmp.world.maze import corridor_masks

pct = verdict.pct


def _gains(cfg) -> tuple[float, ...]:
    return tuple(float(getattr(cfg.gains, k)) for k in GAIN_KEYS)


def corridor_fractions(runs: Mapping[Path, pd.DataFrame], out: Path, stem: str, maze) -> pd.DataFrame:
    """Per corridor (of the preconditioned body's position): fraction of samples with the
    lower position and velocity error for the preconditioned law. ``runs``: the run CSVs'
    frames in full precision, by path (the files' 10 digits would tie some samples)."""
    data = Path(out) / files.DATA
    pre = runs[data / files.run_csv(stem, "preconditioned", files.ERRORS)]
    euc = runs[data / files.run_csv(stem, "euclidean", files.ERRORS)]
    traj = runs[data / files.run_csv(stem, "preconditioned", files.TRAJECTORY)]
    n = min(len(pre), len(euc))
    corridor = maze.corridor_index(traj[["q_x", "q_y", "q_z"]].to_numpy()[:n]) + 1
    rows = []
    for label, mask in corridor_masks(corridor):
        if mask.any():
            rows.append(
                {
                    "corridor": label,
                    "share of time": mask.mean(),
                    "precond. lower position error": np.mean((pre.pos_err[:n] < euc.pos_err[:n])[mask]),
                    "precond. lower velocity error": np.mean((pre.vel_err[:n] < euc.vel_err[:n])[mask]),
                }
            )
    return pd.DataFrame(rows)


def markdown_table(frame: pd.DataFrame) -> str:
    """``frame`` as a Markdown table, floats to 4 significant digits."""
    head = "| " + " | ".join(frame.columns) + " |"
    rule = "|" + "---|" * len(frame.columns)
    body = ["| " + " | ".join(_cell(v) for v in row) + " |" for row in frame.itertuples(index=False)]
    return "\n".join([head, rule] + body)


def _cell(v) -> str:
    if isinstance(v, float):
        return f"{v:.4g}"
    return str(v)


def report_markdown(
    out: Path,
    summaries: dict,
    tables: dict,
    finals: dict,
    ablation: dict[str, pd.DataFrame],
    ctx: verdict.Context,
    runs: Mapping[Path, pd.DataFrame],
    maze,
) -> str:
    """The text of REPORT.md; ``ablation``: the paired ablation's tables (rmp compare), whose
    verdict opens it; ``runs``: the frames of the run CSVs by path, in full precision; ``maze``
    places them in corridors."""
    tied = _tied(ablation["protocol"], ctx.lam)
    lines = _opening(ablation, ctx) + _protocol(summaries, tied)
    lines += _against_paper(summaries, ablation["protocol"]) + _selected_gains(tables, finals)
    for e, stem in zip(("exact", "inexact"), files.PAPER_STEMS):
        lines += _experiment(out, e, stem, summaries, runs, maze, tied)
    return "\n".join(lines + _closing(tables))


def _opening(ablation: dict[str, pd.DataFrame], ctx: verdict.Context) -> list[str]:
    """The title, how the numbers were made, and the paired ablation's verdict."""
    return [
        "# Reproduction of *Riemannian Metric Preconditioning for Trajectory Tracking*",
        "",
        "Written by `rmp reproduce`. Every number below is computed from the flights whose files are in",
        "this folder, in full precision (the figures' CSVs hold 10 significant digits); the choices",
        "behind them are in the project's `docs/`.",
        "",
        "## Does preconditioning help? The paired ablation",
        "",
        "Each gain set (the paper's and this sweep's, for both laws) is flown twice on each experiment:",
        "with the preconditioner and without it (λ = 0, the Euclidean law), so that the preconditioner",
        "is the only change (docs/compare.md; tables `compare_*.csv`; per corridor, after the transient,",
        "the paper's protocol and why: COMPARE.md).",
        "",
        *ablation_text.report_section(ablation, ctx),
        "",
        "![paired ablation](figures/compare_lambda.png)",
        "",
    ]


def _tied(protocol: pd.DataFrame, lam: float):
    """(experiment, 0 selected | 1 paper's gains) -> the protocol's share of time in which the
    two laws' flights tie within the band, as text."""

    def tied(e: str, which: int) -> str:
        label = ("selected_preconditioned", "preconditioned")[which]
        at = (protocol["experiment"] == e) & (protocol["precond_gains"] == label) & (protocol["lam"] == lam)
        return pct(protocol[at].iloc[0]["tie"])

    return tied


def _protocol(summaries: dict, tied) -> list[str]:
    """The paper's protocol, each law with its own gains: the share of the flight in which the
    preconditioned law has the lower position error, beside the paper's."""

    def share(e: str, which: int) -> str:
        lower = summaries[(e, which)]["comparison"]["preconditioned"]["pos_err_lower_fraction"]
        return f"{pct(lower)} (tied {tied(e, which)})"

    summary = pd.DataFrame(
        [
            {
                "experiment": e,
                "paper": PAPER_SHARES[e][1],
                "here, selected gains": share(e, 0),
                "here, paper's gains": share(e, 1),
            }
            for e in ("exact", "inexact")
        ]
    )
    return [
        "## The paper's protocol: each law with its own gains",
        "",
        "This is how the paper compares the laws. It mixes two effects, the preconditioner and the",
        "two gain sets, which the ablation above separates. Fraction of the flight in which the",
        "preconditioned law has the lower position error, and in brackets the fraction in which the two",
        "flights tie within the ablation's band (a lower error there is no evidence):",
        "",
        markdown_table(summary),
        "",
        "Each experiment is flown with the gains this reproduction's sweep selects (the files of",
        "`data/`, the figures) and with the gains the paper reports (`paper_gains/data/`). The set-up",
        "behind them (fields, initial state, success test) is the project's own choice, as the",
        "paper does not report it.",
        "",
    ]


def _against_paper(summaries: dict, protocol: pd.DataFrame) -> list[str]:
    """Where the share with the paper's gains differs from the paper's, by how much and why: the
    same gains flown with λ = 0 (no preconditioner) give the share the gain sets alone make."""
    lines = []
    for e in ("exact", "inexact"):
        paper, words = PAPER_SHARES[e]
        here = summaries[(e, 1)]["comparison"]["preconditioned"]["pos_err_lower_fraction"]
        bare = protocol[(protocol["experiment"] == e) & (protocol["precond_gains"] == "preconditioned")]
        bare = bare[bare["lam"] == 0]
        if abs(here - paper) < 0.05 or bare.empty:
            continue
        zero = float(bare.iloc[0]["lower_fraction"])
        why = (
            f"the same gains flown with λ = 0, with no preconditioner at all, give {pct(zero)}: the share is "
            "made by the two gain sets, not by the preconditioner"
            if abs(zero - here) < 0.05
            else f"the same gains flown with λ = 0 give {pct(zero)}: the preconditioner itself moves the "
            f"share by {100 * (here - zero):+.0f} points and the gain sets make the rest"
        )
        name = verdict.SHORT[e]
        lines.append(
            f"- {name[0].upper()}{name[1:]}: this reproduction differs from the paper. "
            f"With the paper's gains the preconditioned law has the lower position error {pct(here)} of the "
            f"time, where the paper reports {words} ({100 * (here - paper):+.0f} points). Why: {why}."
        )
    return ["## Where this reproduction differs from the paper", "", *lines, ""] if lines else []


def _selected_gains(tables: dict, finals: dict) -> list[str]:
    """Each sweep's successes and selected gains beside the paper's, and how many differ."""
    lines = [
        "## Selected gains",
        "",
        "The sweep (Section V-A; docs/sweep.md) over the paper's 625-point grid, objective",
        "‖u‖²_L2 + ¼ max‖u‖² over the successful runs:",
        "",
    ]
    rows = []
    for (e, c), table in tables.items():
        cfg = next(f for f in finals[e] if f.controller.name == c)
        rows.append(
            {
                "experiment": e,
                "controller": c,
                "successful": f"{int(table['success'].sum())} / {len(table)}",
                "selected (kR, kq, kv, kΩ)": str(_gains(cfg)),
                "paper": str(paper_gains().get((e, c), "none")),
            }
        )
    lines += [markdown_table(pd.DataFrame(rows)), ""]
    differ = [
        r
        for r in rows
        if (r["experiment"], r["controller"]) in paper_gains()
        and r["selected (kR, kq, kv, kΩ)"] != r["paper"]
    ]
    if differ:
        lines += [
            f"The selection differs from the paper's in {len(differ)} of 4 sweeps. The paper does not state",
            "its success test, field parameters or initial state, all of which move the selection",
            "(docs/sweep.md, docs/experiment.md).",
            "",
        ]
    return lines


def _experiment(out: Path, e: str, stem: str, summaries: dict, runs, maze, tied) -> list[str]:
    """One experiment's section: its figure, and with each gain source the shares of lower
    error, the hybrid law's switching, the shares by corridor, the effort and errors."""
    title = (
        "Tracking an integral curve of X" if e == "exact" else "Tracking a curve that is not integral for X"
    )
    lines = [f"## {title} (`{e}`)", "", f"![{stem}](figures/{stem}.png)", ""]
    for which, folder, label in (
        (0, Path(out), "the selected gains"),
        (1, Path(out) / files.PAPER_GAINS, "the paper's gains (Section V), same set-up"),
    ):
        s = summaries[(e, which)]
        frac = s["comparison"]["preconditioned"]
        lines += [
            f"### With {label}",
            "",
            f"- Preconditioned law with the lower position error: "
            f"**{pct(frac['pos_err_lower_fraction'])}** "
            f"of the time; the flights tie within the band {tied(e, which)} of the time "
            f"(paper: {PAPER_FRACTION[e]}).",
            f"- Lower velocity error: **{pct(frac['vel_err_lower_fraction'])}** of the time"
            f"{' (paper: about 75 %)' if e == 'inexact' else ' (paper: similar to the position error)'}.",
            "",
        ]
        if "hybrid" in s["comparison"]:
            lines += [
                f"- Hybrid law (docs/studies.md) with a lower position error than the Euclidean law: "
                f"{pct(s['comparison']['hybrid']['pos_err_lower_fraction'])} of the time; "
                f"preconditioner on "
                f"{pct(s['hybrid']['precond_fraction'])} of the time, "
                f"{int(s['hybrid']['switches'])} switch(es).",
                "",
            ]
        lines += [
            "By corridor (where the preconditioned body is):",
            "",
            markdown_table(corridor_fractions(runs, folder, stem, maze)),
            "",
        ]
        lines += ["Control effort and errors (‖u‖² = f² + ‖τ‖²):", "", markdown_table(_effort(s)), ""]
    return lines


def _effort(s: dict) -> pd.DataFrame:
    """Each law's status, errors and effort of one summary.json."""
    return pd.DataFrame(
        [
            {
                "controller": c,
                "gains": str(tuple(s[c]["gains"].values())),
                "status": s[c]["status"],
                "RMS position error [m]": s[c]["pos_rms"],
                "final position error [m]": s[c]["pos_final"],
                "RMS velocity error [m/s]": s[c]["vel_rms"],
                "‖u‖²_L2": s[c]["u2_l2"],
                "max ‖u‖²": s[c]["u2_peak"],
                "‖τ‖²_L2": s[c]["tau2_l2"],
            }
            for c in s
            if c != "comparison"
        ]
    )


def _closing(tables: dict) -> list[str]:
    """The sweeps' figures, the animation and the erratum."""
    lines = ["## Sweeps", ""]
    for e, c in tables:
        lines += [f"![sweep {e} {c}](figures/sweep_{e}_{c}.png)", ""]
    return lines + [
        "## Animation",
        "",
        f"![exact](figures/{files.PAPER_STEMS[0]}.gif)",
        "",
        "## Erratum",
        "",
        "The difference tensor of Lemma `lemma:new-levi-civita` is corrected (docs/erratum.md);",
        "`data/erratum.csv` compares both forms with the Christoffel symbols of g_μ.",
        "",
    ]
