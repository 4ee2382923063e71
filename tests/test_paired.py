"""Paired comparisons (rmp.infra.paired, docs/compare.md): the band from a measured numerical
error, verdicts per measure and per comparison, the wording built from them."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from hypothesis import given
from hypothesis import strategies as st

from rmp.infra import paired as pr
from rmp.output import verdict as text

PAIRED = pr.BandRule("paired", 4, 0.001, 0.01, 0.1)
SUM = pr.BandRule("sum", 4, 0.001, 0.01, 0.1)


def test_richardsons_estimate_is_the_error_of_a_first_order_measure():
    """m(T) = m0 + c T: the flight at T/4 gives |m(T) - m(T/4)| 4/3 = |c| T, the error itself,
    and (4 m(T/4) - m(T))/3 = m0, the value at T -> 0."""
    m0, c, T = 0.1141, 0.016, 0.002
    for refine in (2, 4, 8):
        rule = pr.BandRule("paired", refine, 0, 0, 0)
        assert rule.error(m0 + c * T, m0 + c * T / refine) == pytest.approx(abs(c) * T, rel=1e-12)
        assert rule.extrapolated(m0 + c * T, m0 + c * T / refine) == pytest.approx(m0, rel=1e-12)


def _pair(a0, b0, ca, cb, T=0.002, r=4):
    """Two flights' measure at T and T/r with first-order errors ca T and cb T."""
    return a0 + ca * T, b0 + cb * T, a0 + ca * T / r, b0 + cb * T / r


@pytest.mark.parametrize("gap", [0.4, 0.9, 1.1, 3.0])
def test_the_sum_band_adds_both_flights_errors(gap):
    """compare.band=sum: the band is |ca| T + |cb| T, and the verdict is a tie exactly when the
    difference at T stays within it."""
    T, ca, cb = 0.002, 0.02, -0.01
    band = (abs(ca) + abs(cb)) * T
    a, b, fa, fb = _pair(0.100, 0.100 + gap * band, ca, cb, T)
    assert SUM.band("pos_rms", a, b, fa, fb) == pytest.approx(band + pr.ROUNDING * max(a, b), rel=1e-9)
    assert SUM.judge("pos_rms", a, b, fa, fb).verdict == ("tie" if abs(a - b) <= band else "better")


def test_a_pair_whose_errors_move_together_is_judged_by_its_differences_own_error():
    """Two flights whose measures move together with the rate (the effort of the issue's first
    example, 589.5 -> 682.8 in truth, both carrying about +75 at T): the paired band is the
    difference's error |ca - cb| T, far below the sum |ca| T + |cb| T that called it a tie, and
    the extrapolated difference is the true one."""
    T, ca, cb = 0.002, 37_000.0, 32_000.0  # errors of +74 and +64 at T
    a, b, fa, fb = _pair(682.8, 589.5, ca, cb, T)
    paired, total = PAIRED.judge("u2_l2", a, b, fa, fb), SUM.judge("u2_l2", a, b, fa, fb)
    assert paired.band == pytest.approx(abs(ca - cb) * T + pr.ROUNDING * a, rel=1e-9)
    assert total.band == pytest.approx((ca + cb) * T + pr.ROUNDING * a, rel=1e-9)
    assert (paired.verdict, total.verdict) == ("worse", "tie")
    assert paired.diff_extrapolated == pytest.approx(682.8 - 589.5, rel=1e-9)
    assert paired.diff_fine == pytest.approx(fa - fb)


@given(
    st.floats(-1.0, 1.0),
    st.floats(-1.0, 1.0),
    st.floats(-1.0, 1.0),
    st.floats(-1.0, 1.0),
    st.sampled_from([2, 4, 8]),
)
def test_beyond_the_paired_band_a_difference_keeps_its_sign_at_both_rates(a, b, fa, fb, refine):
    rule = pr.BandRule("paired", refine, 0, 0, 0)
    step = int(rule.direction("pos_rms", a, b, fa, fb))
    if step:
        assert np.sign(a - b) == np.sign(fa - fb) == step


def test_the_success_test_needs_both_rates_and_higher_is_better():
    for rule in (PAIRED, SUM):
        assert rule.judge("success", 1.0, 0.0, 1.0, 0.0).verdict == "better"
        assert rule.judge("success", 0.0, 1.0, 0.0, 1.0).verdict == "worse"
        assert rule.judge("success", 1.0, 0.0, 0.0, 0.0).verdict == "tie"  # passes at one rate only
        assert rule.judge("success", 1.0, 1.0, 1.0, 1.0).verdict == "tie"


def test_the_fixed_band_is_the_earlier_releases():
    fixed = pr.BandRule("fixed", 4, 0.001, 0.01, 0.1)
    assert fixed.band("pos_rms", 0.0050, 0.0054) == pytest.approx(0.001)
    assert fixed.band("pos_rms", 0.100, 0.200) == pytest.approx(0.02)
    assert fixed.band("u2_l2", 100.0, 200.0) == pytest.approx(20.0)  # effort: relative only
    assert fixed.judge("pos_rms", 0.090, 0.101).verdict == "better"
    assert fixed.judge("pos_rms", 0.095, 0.101).verdict == "tie"
    assert np.isnan(fixed.judge("pos_rms", 0.095, 0.101).diff_fine)


def test_per_sample_shares_with_a_pointwise_band():
    """Per sample, the paired band of each sample's difference: the samples whose difference
    moves with the rate by more than it is tie."""
    a = np.array([0.0, 0.010, 0.100, 0.200, 0.011])
    b = np.array([0.0005, 0.0125, 0.200, 0.100, 0.010])
    fa = a + np.array([0.0, 0.0, 0.0, 0.0, 0.0])
    fb = b + np.array([0.0, 0.002, 0.0, -0.09, 0.0])  # sample 1: d -0.0025 -> -0.0045; 3: +0.1 -> +0.19
    step = PAIRED.direction("pos_rms", a, b, fa, fb)
    assert list(step) == [-1, 0, -1, 0, 1]
    assert pr.shares(step) == pytest.approx((0.4, 0.4, 0.2))


@pytest.mark.parametrize(
    "verdicts, outcome, category",
    [
        ({"pos_rms": "tie", "u2_l2": "tie"}, "tie", "tie"),
        ({"pos_rms": "tie", "u2_l2": "better"}, "better", "effort"),
        ({"pos_rms": "better", "u2_l2": "worse"}, "trade-off", "trade-off"),
        ({"pos_rms": "better", "u2_l2": "better"}, "better", "both"),
        ({"pos_rms": "worse", "u2_l2": "tie"}, "worse", "worse"),
        ({"pos_rms": "failed", "u2_l2": "better"}, "failed", "failed"),
    ],
)
def test_outcome_and_category_of_a_comparison(verdicts, outcome, category):
    assert pr.outcome(verdicts) == outcome
    kinds = {
        "tracking": pr.kind_verdict([verdicts["pos_rms"]]),
        "effort": pr.kind_verdict([verdicts["u2_l2"]]),
        "success": "tie",
    }
    assert pr.category(kinds) == category


def _verdicts(outcomes, lam=10.0, experiment="inexact"):
    rows = []
    for k, outcome in enumerate(outcomes):
        rows.append(
            {
                "experiment": experiment,
                "gain_set": f"set{k}",
                "tensor": "exact",
                "lam": lam,
                "outcome": outcome,
                "category": outcome,
                "tracking": outcome,
                "effort": "tie",
                "success": "tie",
                "plant": "the ideal body",
            }
            | {"kR": 1.0, "kq": 2.0, "kv": 3.0, "kOmega": 4.0, "status": "ok", "base_status": "ok"}
        )
    return pd.DataFrame(rows)


def _paired(verdicts, diff=-0.011, base=0.121):
    rows = []
    for _, v in verdicts.iterrows():
        for name in pr.MEASURES:
            verdict = {"tie": "tie", "worse": "worse", "better": "better"}.get(v["outcome"], "tie")
            rows.append(
                v.to_dict()
                | {"segment": "all", "measure": name, "base": base, "value": base + diff, "diff": diff}
                | {"rel_diff": diff / base, "band": 1e-4, "verdict": verdict if name == "pos_rms" else "tie"}
            )
    return pd.DataFrame(rows)


def test_mixed_outcomes_with_none_better_never_say_better():
    """tied, tied, worse, tied: the cell, the terminal and the sentences say worse and tied."""
    v = _verdicts(["tie", "tie", "worse", "tie"])
    paired = _paired(v, diff=+0.004)
    ctx = text.Context("", "", 1.0, ("exact",), 0.01, (2.0, 5.0))
    words = " ".join(
        [
            text._counts(v["outcome"]),
            *text.summary(v, paired, ctx.tensors, "COMPARE.md"),
            *text.when(v, paired, "exact"),
        ]
    )
    assert "better" not in words
    lines = text.summary(v, paired, ctx.tensors, "COMPARE.md")  # one experiment: five lines
    assert len(lines) == 5 and sum("COMPARE.md" in line for line in lines) == 1, lines
    assert "worse 1" in text._counts(v["outcome"]) and "tied 3" in text._counts(v["outcome"])
    assert "raises the RMS position error by 4 mm" in words


def test_a_sentence_names_a_trade_off_and_the_unchanged_kind():
    base = {"experiment": "exact", "gain_set": "preconditioned", "lam": 5.0, "outcome": "trade-off"}
    v = pd.Series(
        base | {"kR": 5.75, "kq": 5.75, "kv": 5.05, "kOmega": 5.05, "status": "ok", "base_status": "ok"}
    )
    rows = pd.DataFrame(
        [
            {"measure": "pos_rms", "base": 0.114107, "value": 0.114204, "diff": 0.000097, "verdict": "worse"},
            {"measure": "u2_l2", "base": 663.26, "value": 126.78, "diff": -536.48, "verdict": "better"},
            {"measure": "u2_peak", "base": 1e4, "value": 659.2, "diff": -9340.8, "verdict": "tie"},
        ]
    )
    said = text.sentence(v, rows)
    assert "cuts the effort ‖u‖²_L2 by 81 % (663 → 127)" in said
    assert "raises the RMS position error by 0.097 mm (0.085 %)" in said and "a trade-off" in said
    rows.loc[0, "verdict"] = "tie"
    said = text.sentence(pd.Series(v.to_dict() | {"outcome": "better"}), rows)
    assert said.endswith("at unchanged tracking.") and "trade-off" not in said


def test_holm_and_benjamini_hochberg_on_a_fixed_table():
    """Against scipy.stats' false discovery control and Holm's definition written out."""
    from scipy.stats import false_discovery_control

    from rmp.infra.paired import benjamini_hochberg, holm

    p = np.array([0.004, 0.03, 0.0001, 0.2, 0.04, 0.011, 0.9, 0.004])
    np.testing.assert_allclose(benjamini_hochberg(p), false_discovery_control(p, method="bh"), rtol=1e-12)
    m, order = len(p), np.argsort(p, kind="stable")
    expected = np.empty(m)
    for rank, i in enumerate(order):
        expected[i] = min(1.0, max((m - j) * p[order[j]] for j in range(rank + 1)))
    np.testing.assert_allclose(holm(p), expected, rtol=1e-12)
    assert (
        holm(p)[2] == pytest.approx(0.0008)
        and holm(p)[3] == pytest.approx(0.4)
        and holm(p)[6] == pytest.approx(0.9)
    )


def test_pairs_null_by_construction_are_left_out():
    from rmp.studies.sensitivity.work import null_by_construction

    assert null_by_construction("alt_field.v0", "field")  # the exact experiment never reads alt_field
    assert not null_by_construction("alt_field.v0", "alt_field")
    assert not null_by_construction("field.gamma", "field") and not null_by_construction(
        "field.gamma", "alt_field"
    )
    assert not null_by_construction("reference.t_max", "field")
