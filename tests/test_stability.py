"""rmp study stability: the flight map's Jacobian against finite differences of re-flown starts
(on the numpy engine), the windowed exponents of a linear system against its eigenvalues, the
Euclidean law's exponent against the slow root where nothing saturates, and the study's files."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from scipy.linalg import expm

from rmp.config.compose import compose
from rmp.flights.experiment import Experiment
from rmp.geometry import so3
from rmp.sim.compiled import start_jacobian
from rmp.sim.engine import prepare, simulate
from rmp.studies.stability.work import attitude_root, slow_root, window_rates
from rmp.world.body import State
from tests.conftest import assert_refused, run_rmp

GAINS = np.array([[5.75, 5.75, 7.525, 2.575]])  # the paper's Euclidean gains on the integral curve


def _moved(x0: State, delta: np.ndarray) -> State:
    """The start moved by delta (12,) in the error coordinates of start_jacobian."""
    R = x0.R @ so3.exp(delta[6:9])
    pdot = np.einsum("bij,bj->bi", x0.R, x0.v) + delta[3:6]
    return State(R, x0.p + delta[:3], np.einsum("bji,bj->bi", R, pdot), x0.Omega + delta[9:])


def test_the_jacobian_equals_finite_differences_of_re_flown_starts(rng):
    cfg = compose(["controller=preconditioned", "controller.lam=5", "sim.duration=1.0"])
    experiment = Experiment.build(cfg)
    setup = experiment.setup(GAINS, record=True)
    flight, refs, _, t = prepare(*setup)
    J = start_jacobian(flight, setup[4], refs).J[:, 0]
    assert np.abs(J[0] - np.eye(12)).max() < 1e-14  # the start is the identity's
    h, k = 1e-6, np.array([50, 250, 500])
    for _ in range(3):
        d = rng.normal(size=12)
        runs = [simulate(*setup[:4], _moved(setup[4], s * h * d), setup[5]).series for s in (1, -1)]
        plus, minus = runs
        diff = np.concatenate(
            [
                (plus.p - minus.p)[0, k],
                (plus.pdot - minus.pdot)[0, k],
                so3.log(np.einsum("kji,kjl->kil", minus.R[0, k], plus.R[0, k])),
                (plus.Omega - minus.Omega)[0, k],
            ],
            axis=-1,
        ) / (2 * h)
        predicted = J[k] @ d
        assert np.abs(diff - predicted).max() < 1e-5 * np.abs(predicted).max()


def test_windowed_exponents_of_a_linear_system_are_its_eigenvalues_real_parts():
    """J(t) = exp(A t) for a non-normal A: the transient grows first, then every window's
    exponent tends to the largest real part of A's eigenvalues."""
    A = np.array([[-0.5, 8.0, 0.0], [0.0, -3.0, 1.0], [0.0, -2.0, -3.0]])
    t = np.linspace(0.0, 20.0, 2001)
    J = np.stack([expm(A * s) for s in t])
    rates = window_rates(J, t, 100)
    assert rates[0] > 0  # non-normal growth in the first window
    assert np.abs(rates[10:] - np.linalg.eigvals(A).real.max()).max() < 1e-9  # the gap closes as e^{-2.5 t}


def test_the_roots():
    assert slow_root(5.75, 7.525) == pytest.approx(np.roots([1, 7.525, 5.75]).real.max())
    assert slow_root(5.75, 5.05) == pytest.approx(np.roots([1, 5.05, 5.75]).real.max())
    assert slow_root(16.0, 2.0) == pytest.approx(-1.0)  # complex pair: -k_v / 2
    J = [0.082, 0.0845, 0.1377]
    assert attitude_root(5.75, 5.05, J, "moment") == pytest.approx(
        max(np.roots([j, 5.05, 5.75]).real.max() for j in J)
    )
    assert attitude_root(5.75, 5.05, J, "acceleration") == pytest.approx(slow_root(5.75, 5.05))


def test_the_study_and_the_euclidean_law_at_the_slow_root(tmp_path):
    """Paper's Euclidean gains, exact experiment, nothing saturated: after the start's transient
    the tracking error contracts at the slow root of s^2 + k_v s + k_q (the attitude loop's,
    -2.4/s, is faster)."""
    out = tmp_path / "stab"
    run_rmp(
        ["study", "stability", "--quiet", "--out", str(out), "experiment=exact", "sim.duration=4"]
        + ["study.stability.lams=[5]", "compare.gain_sets=[euclidean]"]
    )
    table = pd.read_csv(out / "stability.csv")
    assert set(table["lam"]) == {0.0, 5.0} and (table["status"] == "ok").all()
    euclid = table[(table["lam"] == 0) & (table["t_start"] >= 1.5)]
    assert (euclid["saturated"] == 0).all() and len(euclid) >= 4
    assert np.abs(euclid["ftle_tracking"] - slow_root(5.75, 7.525)).max() < 0.02
    summary = pd.read_csv(out / "stability_summary.csv")
    assert len(summary) == 2 and (out / "figures" / "stability.png").is_file()


def test_bad_stability_settings_are_refused(tmp_path):
    out = tmp_path / "bad"
    assert_refused(
        ["study", "stability", "--out", out, "study.stability.window=0.001"], "study.stability.window", out
    )
    assert_refused(
        ["study", "stability", "--out", out, "study.stability.lams=[0]"], "study.stability.lams", out
    )


def test_a_window_is_faster_or_slower_only_beyond_its_differences_numerical_error():
    """Exponents at T and at T/4 (first order in T): the paired band is the difference's own
    error |d - d_fine| 4/3, and a window is clear only when d keeps its sign at both rates; the
    sum band adds both exponents' errors and ties the window whose errors move together."""
    from rmp.infra.paired import BandRule
    from rmp.studies.stability.work import contraction_verdicts

    rows = [  # (lam, window, exponent at T, at T/4): lambda = 0 moves by 0.04 with the rate
        (0.0, 0, -1.0, -1.03),
        (0.0, 1, -1.0, -1.03),
        (0.0, 2, -1.0, -1.03),
        (5.0, 0, -1.05, -1.08),  # d = -0.05 at both rates, error 0: faster (sum band 0.08: tie)
        (5.0, 1, -0.99, -1.04),  # d = +0.01, d_fine = -0.01: the sign flips, a tie
        (5.0, 2, -0.9, -0.96),  # d = +0.1, d_fine = +0.07, error 0.04: slower (sum 0.12: tie)
    ]
    table = pd.DataFrame(rows, columns=["lam", "window", "ftle_tracking", "ftle_tracking_fine"])
    table = table.assign(experiment="exact", gain_set="euclidean")
    paired, total = (BandRule(mode, 4, 0.0, 0.0, 0.0) for mode in ("paired", "sum"))
    assert list(contraction_verdicts(table, paired)) == ["", "", "", "faster", "tie", "slower"]
    assert list(contraction_verdicts(table, total)) == ["", "", "", "tie", "tie", "tie"]
