"""Beyond the paper: lambda as a batch axis, the lambda study, the hybrid law's hysteresis."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from rmp.config import compose
from rmp.control import Switch
from rmp.experiments import closed_loop_batch
from tests.conftest import assert_refused, run_rmp

SHORT = ["sim.duration=2"]
GAINS = np.array([[5.75, 5.75, 5.05, 5.05]])


def _series(result):
    return np.concatenate([result.series.p.ravel(), result.series.tau.ravel(), result.series.f.ravel()])


def test_lambda_zero_is_the_euclidean_law_exactly():
    euclidean = closed_loop_batch(compose(["controller=euclidean"] + SHORT), GAINS, record=True)
    zero = closed_loop_batch(compose(["controller=preconditioned"] + SHORT), GAINS, record=True, lam=[0.0])
    one = closed_loop_batch(compose(["controller=preconditioned"] + SHORT), GAINS, record=True, lam=[1.0])
    assert np.array_equal(_series(euclidean), _series(zero))
    assert not np.allclose(_series(euclidean), _series(one))  # lambda does act


def test_a_batch_of_lambdas_equals_each_lambda_alone():
    lams = [0.0, 0.5, 3.0]
    cfg = compose(["controller=preconditioned"] + SHORT)
    batch = closed_loop_batch(cfg, np.repeat(GAINS, 3, axis=0), record=True, lam=lams)
    for i, lam in enumerate(lams):
        alone = closed_loop_batch(compose(["controller=preconditioned", f"controller.lam={lam}"] + SHORT), GAINS,
                                  record=True)
        np.testing.assert_allclose(batch.series.p[i], alone.series.p[0], rtol=0, atol=1e-12)


def test_lambda_study_writes_the_curve_with_lambda_zero_equal_to_euclidean(tmp_path):
    out = tmp_path / "lam"
    run_rmp(["study", "lambda", "--quiet", "--workers", "1", "--out", str(out), "experiment=exact",
             "study.lam.curve=0,2", "study.lam.joint=0,1", "sweep.grid.kR=5.75", "sweep.grid.kq=5.75,10.5",
             "sweep.grid.kv=5.05", "sweep.grid.kOmega=5.05"] + SHORT)
    curve = pd.read_csv(out / "lambda_study.csv")
    joint = pd.read_csv(out / "lambda_joint.csv")
    assert list(curve["lam"]) == [0.0, 2.0] and len(joint) == 4
    gains = curve.loc[0, ["kR", "kq", "kv", "kOmega"]].to_numpy(float)[None]
    euclidean = closed_loop_batch(compose(["controller=euclidean"] + SHORT), gains)
    assert curve.loc[0, "pos_rms"] == pytest.approx(euclidean.metrics["pos_rms"][0], rel=1e-12)
    assert curve.loc[0, "effort_l2"] == pytest.approx(euclidean.metrics["u2_l2"][0], rel=1e-12)
    best = pd.read_csv(out / "lambda_joint_best.csv")
    assert list(best["lam"]) == [0.0, 1.0] and (best["successes"] <= 2).all()
    assert (out / "figures" / "lambda_study.png").stat().st_size > 0


def _switches(modes):
    return int(np.count_nonzero(np.diff(modes.astype(int))))


def test_hysteresis_switches_once_across_a_noisy_threshold():
    """An error decaying noisily through the band [q_on, q_off]: one switch; without the band, many."""
    rng = np.random.default_rng(7)
    t = np.linspace(0, 1, 400)
    q = 0.1 * np.exp(-3 * t) + 0.006 * rng.standard_normal(t.size)  # crosses 0.02..0.05 noisily
    e_q = np.stack([q, 0 * q, 0 * q], -1)[:, None]
    e_v = np.zeros_like(e_q)

    def modes(switch):
        on, out = np.zeros(1, dtype=bool), []
        for k in range(t.size):
            on = switch.update(on, e_q[k], e_v[k])
            out.append(on[0])
        return np.array(out)

    with_band = modes(Switch(q_on=0.02, q_off=0.05, v_on=1, v_off=2))
    no_band = modes(Switch(q_on=0.03, q_off=0.03, v_on=1, v_off=2))
    assert _switches(with_band) == 1 and with_band[-1]
    assert _switches(no_band) > 5  # the same signal chatters without the band


def test_hybrid_law_switches_once_and_matches_its_two_limits():
    hybrid = closed_loop_batch(compose(["controller=hybrid", "sim.duration=5"]), GAINS, record=True)
    assert hybrid.status == ("ok",) and hybrid.metrics["switches"][0] == 1
    on = hybrid.series.on[0]
    assert not on[0] and on[-1] and _switches(on) == 1
    never = ["controller=hybrid", "controller.switch.q_on=0"] + SHORT
    always = ["controller=hybrid", "controller.switch.q_on=1e3", "controller.switch.q_off=2e3",
              "controller.switch.v_on=1e3", "controller.switch.v_off=2e3", "controller.switch.ramp=0"] + SHORT
    for overrides, law in ((never, "euclidean"), (always, "preconditioned")):
        pure = closed_loop_batch(compose([f"controller={law}"] + SHORT), GAINS, record=True)
        assert np.array_equal(_series(closed_loop_batch(compose(overrides), GAINS, record=True)), _series(pure)), law


@pytest.mark.parametrize("args, fragment", [
    (["study", "lambda", "study.lam.curve=-1,1"], "controller.lam must be >= 0; got -1"),
    (["study", "lambda", "controller=euclidean"], "needs controller=preconditioned or controller=hybrid"),
    (["simulate", "controller=hybrid", "controller.lam=-0.5"], "controller.lam must be >= 0; got -0.5"),
    (["simulate", "controller=hybrid", "controller.switch.q_on=0.1"], "controller.switch.q_on must be < controller.switch.q_off"),
    (["simulate", "controller=hybrid", "controller.switch.v_off=0.01"], "controller.switch.v_on must be < controller.switch.v_off"),
])
def test_bad_study_and_hybrid_input_is_refused(tmp_path, args, fragment):
    out = tmp_path / "out"
    assert_refused(args[:1 + (args[0] == "study")] + ["--out", str(out)] + args[1 + (args[0] == "study"):], fragment, out)
