"""The paired ablation (rmp compare): tie band, pairing, lambda = 0 twin, the command."""

from __future__ import annotations

import numpy as np
import pytest

from rmp.setup.build import closed_loop
from rmp.setup.compose import compose
from rmp.studies import compare as cp
from tests.conftest import assert_provenance, assert_refused, run_rmp

SHORT = ["sim.duration=1.0", "compare.lams=[1]", "compare.tensors=[exact]"]


def test_tie_band_shares_on_a_synthetic_pair():
    """Band max(1 mm, 10 %): a tie, two clear wins of a, one clear loss, and a difference
    exactly on the band (a tie)."""
    a = np.array([0.0000, 0.0100, 0.100, 0.200, 0.0110])
    b = np.array([0.0005, 0.0125, 0.200, 0.100, 0.0100])
    assert cp.clear_shares(a, b, 1e-3, 0.1) == pytest.approx((0.4, 0.4, 0.2))
    assert cp.clear_shares(b, a, 1e-3, 0.1) == pytest.approx((0.2, 0.4, 0.4))
    assert cp.verdict(0.090, 0.101, 1e-3, 0.1) == "better"
    assert cp.verdict(0.095, 0.101, 1e-3, 0.1) == "tie"
    assert cp.verdict(0.0104, 0.0100, 1e-3, 0.1) == "tie"
    assert cp.verdict(0.0130, 0.0100, 1e-3, 0.1) == "worse"


def test_slow_root_and_fitted_decay_rate():
    for kq, kv in ((5.75, 7.525), (5.75, 2.575), (20.0, 0.1)):
        roots = np.roots([1.0, kv, kq])
        assert cp.slow_rate(kq, kv) == pytest.approx(-roots.real.max())
    t = np.arange(0, 6, 0.002)
    assert cp.decay_rate(t, 0.3 * np.exp(-0.86 * t), (2.0, 5.0)) == pytest.approx(0.86)
    assert np.isnan(cp.decay_rate(t[t < 4], np.exp(-t[t < 4]), (2.0, 5.0)))  # stopped before the window ends


def _flight(pos, lam, gains=(1.0, 2.0, 3.0, 4.0), status="ok", period=0.01):
    n = len(pos)
    return cp.Flight(
        "exact",
        "exact",
        lam,
        gains,
        status,
        status,
        np.arange(n) * period,
        np.asarray(pos),
        np.asarray(pos) / 2,
        np.ones(n),
        np.repeat([1, 2], [n // 2, n - n // 2]),
        period,
    )


def test_pairing_splits_transient_and_rest_and_judges_each():
    """A flight whose error is half its lambda = 0 twin's until the twin falls below 1 cm, and
    equal after: better in the transient, tied in the rest; the paper-style share of 'lower'
    error would call the rest a win too, where a is lower by 1e-9."""
    t = np.arange(0, 6, 0.01)
    base = 0.2 * np.exp(-t)
    split = t[np.argmax(base < 0.01)]
    pre = np.where(t < split, 0.5 * base, base - 1e-9)
    sets = {"exact": {"g": [1.0, 2.0, 3.0, 4.0]}}
    s = cp.settings(compose(["controller=preconditioned"]))
    tabs = cp.tables([_flight(base, 0.0), _flight(pre, 1.0)], sets, s)
    rows = tabs["paired"].set_index("segment")
    assert rows.loc["transient", "verdict"] == "better" and rows.loc["transient", "pos_better"] == 1.0
    assert rows.loc["rest", "verdict"] == "tie" and rows.loc["rest", "pos_tie"] == 1.0
    assert rows.loc["rest", "split_time"] == pytest.approx(split)
    assert rows.loc["all", "pos_rms"] < rows.loc["all", "pos_rms_base"]
    assert rows.loc["corridor 1", "t_to"] < rows.loc["corridor 2", "t_from"]
    np.testing.assert_allclose(rows.loc["all", "pos_int_base"], base.sum() * 0.01)
    failed = cp.tables([_flight(base, 0.0), _flight(pre[:100], 1.0, status="collided")], sets, s)["paired"]
    assert set(failed["verdict"]) == {"failed"} and failed["t_to"].max() == pytest.approx(0.99)


def test_the_lambda_zero_flight_is_the_euclidean_laws_exactly():
    """Exactly: T vanishes with mu. On the numpy engine, where both laws run the same operations;
    under jax the two laws compile to different programs (equal to rounding)."""
    cfg = compose(["experiment=exact", "controller=preconditioned", "sim.engine=numpy", *SHORT])
    work = cp.tasks([cfg])
    (task,) = work
    result = cp.run_task(task)
    euclid = closed_loop(
        compose(["experiment=exact", "controller=euclidean", "sim.engine=numpy", "sim.duration=1.0"])
    )
    twin = cp.flown_result(
        work, {0: result}, "exact", [float(euclid.gains.__dict__[k][0]) for k in cp.GAIN_KEYS], 0.0, None
    )
    for name in ("p", "R", "Omega", "f", "tau"):
        np.testing.assert_array_equal(getattr(twin.series, name), getattr(euclid.series, name))
    pre = cp.flown_result(work, {0: result}, "exact", task["sets"]["preconditioned"], 1.0, "exact")
    assert np.abs(pre.series.p - twin.series.p).max() > 0  # lambda = 1 does fly another law


def test_rmp_compare_writes_its_files_and_a_computed_verdict(tmp_path):
    out = tmp_path / "cmp"
    run_rmp(["compare", "experiment=inexact", *SHORT, "--workers", "1", "--out", str(out), "--quiet"])
    for name in (*cp.FILES.values(), "COMPARE.md", "config_inexact.yaml", "figures/compare_lambda.png"):
        assert (out / name).is_file(), name
    assert assert_provenance(out, "compare")["config_files"] == ["config_inexact.yaml"]
    import pandas as pd

    paired = pd.read_csv(out / cp.FILES["paired"])
    whole = paired[(paired["segment"] == "all") & (paired["lam"] == 1.0)]
    assert set(whole["gain_set"]) == {"euclidean", "preconditioned"}
    text = (out / "COMPARE.md").read_text()
    for r in whole.itertuples():  # each table cell of the verdict is the CSV's number
        assert f"{1000 * r.d_pos_rms:+.2f} mm ({cp._word(r.verdict)})" in text
    assert not paired.drop(columns=["message"]).isna().any().any()


@pytest.mark.parametrize(
    "override, fragment",
    [
        ("compare.lams=[-1]", "compare.lams"),
        ("compare.lams=[]", "compare.lams"),
        ("compare.tensors=[exact,wrong]", "compare.tensors"),
        ("compare.gain_sets=[mine]", "compare.gain_sets"),
        ("controller=euclidean", "controller=preconditioned"),
    ],
)
def test_bad_compare_input_is_refused_and_nothing_written(tmp_path, override, fragment):
    out = tmp_path / "cmp"
    assert_refused(["compare", override, "--out", str(out)], fragment, out)
