"""Paired comparisons (rmp.studies.paired, docs/compare.md): the band from a measured numerical
error, verdicts per measure and per comparison, the wording built from them."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from rmp.output import verdict as text
from rmp.studies import paired as pr

MEASURED = pr.BandRule("measured", 4, 0.001, 0.01, 0.1)


def test_richardsons_estimate_is_the_error_of_a_first_order_measure():
    """m(T) = m0 + c T: the flight at T/4 gives |m(T) - m(T/4)| 4/3 = |c| T, the error itself."""
    m0, c, T = 0.1141, 0.016, 0.002
    for refine in (2, 4, 8):
        rule = pr.BandRule("measured", refine, 0, 0, 0)
        assert rule.error(m0 + c * T, m0 + c * T / refine) == pytest.approx(abs(c) * T, rel=1e-12)


@pytest.mark.parametrize("gap", [0.4, 0.9, 1.1, 3.0])
def test_a_difference_inside_the_measured_band_ties_and_outside_it_does_not(gap):
    """Two synthetic flights whose measures carry known first-order errors: the band is the sum
    of both errors, and the verdict is a tie exactly when the true difference plus the errors'
    difference stays within it."""
    T = 0.002
    a0, ca, cb = 0.100, 0.02, -0.01
    band = (abs(ca) + abs(cb)) * T
    b0 = a0 + gap * band  # the preconditioned flight a is lower by gap bands in truth
    a, b = a0 + ca * T, b0 + cb * T
    af, bf = a0 + ca * T / 4, b0 + cb * T / 4
    errors = MEASURED.error(a, af), MEASURED.error(b, bf)
    measured = MEASURED.band("pos_rms", a, b, *errors)
    assert measured == pytest.approx(band + pr.ROUNDING * max(a, b), rel=1e-9)
    expected = "tie" if abs(a - b) <= band else "better"
    assert pr.judge("pos_rms", a, b, float(measured)) == expected


def test_the_success_test_needs_both_rates_and_higher_is_better():
    ok_both = MEASURED.band("success", 1.0, 0.0, MEASURED.error(1.0, 1.0), MEASURED.error(0.0, 0.0))
    assert pr.judge("success", 1.0, 0.0, float(ok_both)) == "better"
    assert pr.judge("success", 0.0, 1.0, float(ok_both)) == "worse"
    only_coarse = MEASURED.band("success", 1.0, 0.0, MEASURED.error(1.0, 0.0), MEASURED.error(0.0, 0.0))
    assert pr.judge("success", 1.0, 0.0, float(only_coarse)) == "tie"


def test_the_fixed_band_is_the_earlier_releases():
    fixed = pr.BandRule("fixed", 4, 0.001, 0.01, 0.1)
    assert fixed.band("pos_rms", 0.0050, 0.0054) == pytest.approx(0.001)
    assert fixed.band("pos_rms", 0.100, 0.200) == pytest.approx(0.02)
    assert fixed.band("u2_l2", 100.0, 200.0) == pytest.approx(20.0)  # effort: relative only
    assert pr.judge("pos_rms", 0.090, 0.101, 0.0101) == "better"
    assert pr.judge("pos_rms", 0.095, 0.101, 0.0101) == "tie"


def test_per_sample_shares_with_a_pointwise_band():
    a = np.array([0.0, 0.010, 0.100, 0.200, 0.011])
    b = np.array([0.0005, 0.0125, 0.200, 0.100, 0.010])
    band = np.array([1e-3, 1e-3, 1e-2, 1e-2, 2e-3])
    assert pr.shares(a, b, band) == pytest.approx((0.4, 0.4, 0.2))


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
    ctx = text.Context("", 1.0, ("exact",), 0.01, (2.0, 5.0))
    words = " ".join(
        [
            text._counts(v["outcome"]),
            *text.terminal(v, paired, ctx, "COMPARE.md"),
            *text.when(v, paired, "exact"),
        ]
    )
    assert "better" not in words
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

    from rmp.studies.paired import benjamini_hochberg, holm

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
    from rmp.studies.sensitivity import null_by_construction

    assert null_by_construction("alt_field.v0", "field")  # the exact experiment never reads alt_field
    assert not null_by_construction("alt_field.v0", "alt_field")
    assert not null_by_construction("field.gamma", "field") and not null_by_construction(
        "field.gamma", "alt_field"
    )
    assert not null_by_construction("reference.t_max", "field")
