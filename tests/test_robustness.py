"""The robustness study's paired protocol: the same draw on every side, lambda = 0 the Euclidean
law's own flight under that draw, tables independent of the worker count, intervals and noise."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from rmp.config.compose import compose
from rmp.flights.experiment import fly
from tests.conftest import run_rmp

PAIRED = [
    "experiment=inexact",
    "sim.duration=1",
    "sim.engine=numpy",
    "study.robustness.samples=3",
    "study.robustness.chunk_size=2",
    "study.robustness.lams=[5]",
    "compare.gain_sets=[preconditioned]",
]
DRAWS = ("offset_", "mass_", "inertia_", "force_", "noise_")
TABLES = (
    "robustness.csv",
    "robustness_paired.csv",
    "robustness_verdicts.csv",
    "robustness_summary.csv",
    "robustness_measures.csv",
    "robustness_drivers.csv",
)


def _study(out, workers: int, extra=()):
    run_rmp(["study", "robustness", "--quiet", "--workers", str(workers), "--out", str(out), *PAIRED, *extra])
    return {name: (out / name).read_text() for name in TABLES}


def test_every_side_flies_the_same_draw_and_lambda_zero_is_the_euclidean_flight(tmp_path):
    from rmp.sim.engine import Noise, Perturbation

    _study(tmp_path, 1)
    runs = pd.read_csv(tmp_path / "robustness.csv")
    assert sorted(set(runs["lam"])) == [0.0, 5.0] and len(runs) == 6
    draws = [c for c in runs.columns if c.startswith(DRAWS)]
    for _, part in runs.groupby("sample"):
        assert (part[draws].nunique() == 1).all()  # the same offset, mass, inertia, force, noise seed
    # the lambda = 0 side is the Euclidean law flown alone under the draw its row records
    cfg = compose(["controller=euclidean", "experiment=inexact", "sim.duration=1", "sim.engine=numpy"])
    n = cfg.study.robustness.noise
    for _, row in runs[runs["lam"] == 0].iterrows():
        col = lambda prefix: np.array([[row[f"{prefix}_{c}"] for c in "xyz"]])  # noqa: E731
        p = Perturbation(
            col("offset"),
            col("inertia_scale"),
            np.array([row["mass_ratio"]]),
            col("force"),
            Noise((n.position, n.velocity, n.rates, n.attitude), np.array([int(row["noise_seed"])])),
        )
        gains = np.array([[row[k] for k in ("kR", "kq", "kv", "kOmega")]])
        alone = fly(cfg, gains, perturbation=p, settle_time=cfg.sweep.success.settle_time)
        assert row["controller"] == "euclidean" and row["status"] == alone.status[0]
        for name in ("pos_rms", "vel_rms", "u2_l2", "u2_peak", "pos_max_settled"):
            assert row[name] == pytest.approx(float(alone.metrics[name][0]), rel=1e-9), name
    verdicts = pd.read_csv(tmp_path / "robustness_verdicts.csv")
    paired = pd.read_csv(tmp_path / "robustness_paired.csv")
    assert len(verdicts) == 3 and len(paired) == 3 * 6  # samples x measures
    # each difference is the lambda = 5 flight's measure minus the lambda = 0 flight's, same sample
    rms = paired[paired["measure"] == "pos_rms"].set_index("sample")["diff"]
    by = runs.pivot(index="sample", columns="lam", values="pos_rms")
    np.testing.assert_allclose(rms.sort_index(), by[5.0] - by[0.0], rtol=0, atol=1e-15)


@pytest.mark.slow
def test_paired_tables_are_identical_for_one_and_two_workers(tmp_path):
    one, two = _study(tmp_path / "one", 1), _study(tmp_path / "two", 2)
    assert one == two
    assert (tmp_path / "two" / "figures" / "robustness.png").stat().st_size > 0


def test_the_fixed_band_flies_no_finer_rate(tmp_path):
    _study(tmp_path, 1, ["compare.band=fixed"])
    runs = pd.read_csv(tmp_path / "robustness.csv")
    assert not any(c.endswith("_fine") for c in runs.columns)
    paired = pd.read_csv(tmp_path / "robustness_paired.csv")
    rms = paired[paired["measure"] == "pos_rms"]
    expected = np.maximum(0.001, 0.1 * np.maximum(rms["base"].abs(), rms["value"].abs()))
    np.testing.assert_allclose(rms["band"], expected, rtol=1e-12)


def test_held_noise_is_the_same_signal_at_a_finer_rate():
    from rmp.sim.engine import Noise

    seeds = np.array([3, 11])
    coarse = Noise((1e-3, 1e-2, 1e-2, 2e-3), seeds).draws(7)
    fine = Noise((1e-3, 1e-2, 1e-2, 2e-3), seeds, hold=4).draws(4 * 6 + 1)
    np.testing.assert_array_equal(fine[:, ::4], coarse)  # at the coarse ticks the same draws
    np.testing.assert_array_equal(fine[:, 1:4], np.repeat(coarse[:, :1], 3, axis=1))  # and held between


@pytest.mark.parametrize("k, n", [(0, 10), (3, 10), (10, 10), (17, 100)])
def test_wilson_interval_matches_scipy(k, n):
    from scipy.stats import binomtest

    from rmp.infra.paired import wilson

    lo, hi = wilson(k, n)
    ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="wilson")
    assert (float(lo), float(hi)) == pytest.approx((ci.low, ci.high), abs=1e-6)
