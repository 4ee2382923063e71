"""The verdict's words (issue 41): a lost success test is worse whatever else improves; a real
difference within the practical threshold is negligible, never better or worse, and the
threshold is stated; the counts say what they count; docs point at the numbers the reports
compute."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from rmp.config.paper import paper_gains
from rmp.infra import paired as pr
from rmp.output import verdict as text

ROOT = Path(__file__).resolve().parents[1]
RULE = pr.BandRule("paired", 4, 0.001, 0.01, 0.1, practical=0.01)


def test_losing_the_success_test_is_worse_whatever_else_improves():
    """Better tracking and effort, but the success test lost that λ = 0 passes: worse."""
    measures = {"pos_rms": "better", "vel_rms": "better", "u2_l2": "better", "success": "worse"}
    assert pr.outcome(measures) == "worse"
    kinds = {"tracking": "better", "effort": "better", "success": "worse"}
    assert pr.category(kinds) == "worse"
    v = pd.Series({"experiment": "exact", "gain_set": "preconditioned", "lam": 5.0, "outcome": "worse"})
    v = pd.concat([v, pd.Series({"kR": 1.0, "kq": 1.0, "kv": 1.0, "kOmega": 1.0})])
    rows = pd.DataFrame(
        [
            {"measure": "u2_l2", "base": 600.0, "value": 100.0, "diff": -500.0, "verdict": "better"},
            {"measure": "success", "base": 1.0, "value": 0.0, "diff": -1.0, "verdict": "worse"},
        ]
    )
    said = text.sentence(v, rows)
    assert "worse, as it loses the success test" in said and "trade-off" not in said


def test_a_real_difference_below_the_practical_threshold_is_negligible():
    """+0.0068 % RMS beyond a band of 1e-9: real, but within 1 % of the value: negligible; 2 %
    beyond the band: worse; the success test has no practical threshold."""
    a, b = 0.114107 * (1 + 6.8e-5), 0.114107
    fine = (a, b)  # the same difference at the finer rate: a band of rounding only
    assert RULE.judge("pos_rms", a, b, *fine).verdict == "negligible"
    assert pr.BandRule("paired", 4, 0.001, 0.01, 0.1).judge("pos_rms", a, b, *fine).verdict == "worse"
    assert RULE.judge("pos_rms", 1.02 * b, b, 1.02 * b, b).verdict == "worse"
    assert RULE.judge("success", 0.0, 1.0, 0.0, 1.0).verdict == "worse"
    assert pr.kind_verdict(["negligible", "tie"]) == "negligible"
    assert pr.kind_verdict(["negligible", "worse"]) == "worse"
    assert pr.outcome({"pos_rms": "negligible", "u2_l2": "tie", "success": "tie"}) == "negligible"
    assert pr.category({"tracking": "negligible", "effort": "tie", "success": "tie"}) == "negligible"


def _tables(verdict: str, practical: float = 0.01):
    """One experiment, one gain set, λ = 1: its verdicts and paired rows."""
    v = pd.DataFrame(
        [
            {
                "experiment": "exact",
                "gain_set": "preconditioned",
                "tensor": "exact",
                "lam": 1.0,
                "outcome": verdict,
                "category": verdict,
                "success": "tie",
                "kR": 5.75,
                "kq": 5.75,
                "kv": 5.05,
                "kOmega": 5.05,
            }
        ]
    )
    rows = [
        {"measure": m, "verdict": verdict if m == "pos_rms" else "tie", "diff": 7.8e-6, "rel_diff": 6.8e-5}
        for m in ("pos_rms", "vel_rms", "pos_settled", "u2_l2", "u2_peak", "success")
    ]
    paired = pd.DataFrame(rows).assign(
        experiment="exact",
        gain_set="preconditioned",
        tensor="exact",
        lam=1.0,
        segment="all",
        base=0.114107,
        value=0.114107 + 7.8e-6,
        band_rule="paired",
        practical=practical,
    )
    return v, paired


def test_the_one_minute_answer_states_the_threshold_and_says_negligible_not_worse():
    v, paired = _tables("negligible")
    lines = text.summary(v, paired, ("exact",), "COMPARE.md")
    assert "negligible < 1 %" in lines[0], lines
    words = " ".join(lines)
    assert "worse" not in words and "higher" not in words and "hurts" not in words, lines
    assert "negligible 1" in words, lines
    sentence = text.sentence(v.iloc[0], paired)
    assert "real but negligible" in sentence and "raises the RMS position error" in sentence


def test_the_verdict_tables_say_they_count_gain_sets():
    from rmp.output.ablation_text import report_section

    v, paired = _tables("tie")
    tabs = {"verdicts": v, "paired": paired}
    ctx = text.Context("the band", RULE.practical_text(), 1.0, ("exact",), 0.01, (2.0, 5.0))
    section = "\n".join(report_section(tabs, ctx))
    assert "the number of gain sets by verdict" in section
    assert "within 1 % of the larger value (compare.practical) is real but negligible" in section


def test_docs_quote_no_share_of_the_report_and_their_roots_follow_from_the_gains():
    """docs/experiment.md points at REPORT.md's sections for the shares (the headings the report
    writes) and its decay roots are those of s² + k_v s + k_q for the paper's gains."""
    doc = (ROOT / "docs" / "experiment.md").read_text()
    section = doc.split("## What the default run shows")[1].split("What was tried")[0]
    report = (ROOT / "rmp" / "output" / "report.py").read_text()
    for heading in ("The paper's protocol", "Where this reproduction differs from the paper"):
        assert f'"{heading}"' in section and f"## {heading}" in report
    assert not re.search(r"(?<!about )\b\d+ %", section), "a share of the report quoted in the docs"

    def slow_root(e: str, law: str) -> float:
        _, kq, kv, _ = paper_gains()[e, law]
        return float(-max(np.roots([1.0, kv, kq]).real))

    quoted = [float(x) for x in re.findall(r"(\d\.\d\d) /s", section)]
    computed = [slow_root("exact", "preconditioned"), slow_root("exact", "euclidean")]
    computed.append(slow_root("inexact", "preconditioned"))
    assert quoted == pytest.approx(computed, abs=0.005)


def test_the_terminal_names_gain_sets_in_words_not_by_their_labels():
    from rmp.output.terminal import table

    frame = pd.DataFrame(
        {"gain_set": ["selected_preconditioned", "euclidean+preconditioned"], "lam": [1.0, 2.0]}
    )
    shown = table(frame)
    assert "selected_" not in shown and "sweep's preconditioned" in shown, shown
    assert "paper's Euclidean = paper's preconditioned" in shown, shown
