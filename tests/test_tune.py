"""rmp tune (docs/tune.md): the smooth extremes, the gradient against central differences, the
optimiser lowering the objective, and strict judging of what it finds."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest
import yaml
from scipy.special import logsumexp

from rmp.config.compose import compose
from rmp.config.values import replaced
from rmp.flights.experiment import Experiment
from rmp.sim.engine import simulate
from rmp.sim.step import Smoothing
from tests.conftest import assert_provenance, assert_refused, run_rmp

SHORT = ["sim.duration=1", "sweep.success.settle_time=0.5"]
EASY = ["sweep.success.final_tol=1", "sweep.success.settle_tol=1", "sweep.success.settle_att_tol=2"]


@pytest.mark.parametrize("engine", ["numpy", "jax"])
def test_the_soft_extremes_are_log_sum_exp_of_the_recorded_samples(engine):
    cfg = compose(["controller=preconditioned", "sim.duration=0.5", f"sim.engine={engine}"])
    smooth = Smoothing(peak=2.0, position=0.01, attitude=0.02, clearance=0.05)
    args = Experiment.build(cfg).setup(None, settle_time=0.2, record=True, smooth=smooth)
    result = simulate(*args)
    s, m = result.series, {k: v[0] for k, v in result.metrics.items()}
    u2 = s.f[0] ** 2 + (s.tau[0] ** 2).sum(-1)
    settled = result.t >= 0.2 - 1e-12
    pos = np.linalg.norm(s.e_q[0], axis=-1)
    assert m["u2_soft"] == pytest.approx(2.0 * logsumexp(u2 / 2.0), rel=1e-12)
    assert m["tau2_soft"] == pytest.approx(2.0 * logsumexp((s.tau[0] ** 2).sum(-1) / 2.0), rel=1e-12)
    assert m["pos_settled_soft"] == pytest.approx(0.01 * logsumexp(pos[settled] / 0.01), rel=1e-12)
    n = len(result.t)
    assert m["pos2_l2"] == pytest.approx(np.sum(pos[:-1] ** 2) * (result.t[1] - result.t[0]), rel=1e-12)
    assert m["u2_peak"] <= m["u2_soft"] <= m["u2_peak"] + 2.0 * np.log(n)
    assert m["pos_max_settled"] <= m["pos_settled_soft"] <= m["pos_max_settled"] + 0.01 * np.log(n)
    assert m["att_max_settled"] <= m["att_settled_soft"] <= m["att_max_settled"] + 0.02 * np.log(n)
    assert m["min_clearance"] - 0.05 * np.log(n) <= m["clearance_soft"] <= m["min_clearance"]
    plain = simulate(*args[:5], replace(args[5], smooth=None))  # the strict metrics do not change
    for k, v in plain.metrics.items():
        assert v[0] == pytest.approx(m[k], rel=1e-12, abs=1e-15), k


@pytest.mark.slow
def test_the_gradient_matches_central_differences_with_the_penalties_active():
    from rmp.studies.tune.work import objective_and_gradient

    cfg = compose(
        ["controller=preconditioned", "tune.lam=true", *SHORT, "sweep.success.settle_tol=0.05"]
        + ["sweep.success.final_tol=0.05", "sweep.success.settle_att_tol=2"]
    )
    evaluate, theta0, names = objective_and_gradient(Experiment.build(cfg))
    assert names == ["log_kR", "log_kq", "log_kv", "log_kOmega", "lam"]
    value, penalty, grad = evaluate(theta0)
    assert penalty > 0  # the settled and final errors exceed 5 cm: the penalty's gradient is tested too
    h = 1e-5
    central = np.array(
        [(evaluate(theta0 + h * e)[0] - evaluate(theta0 - h * e)[0]) / (2 * h) for e in np.eye(len(theta0))]
    )
    np.testing.assert_allclose(grad, central, rtol=1e-4, atol=1e-6 * abs(value))


@pytest.mark.slow
def test_rmp_tune_lowers_the_objective_and_judges_every_iterate(tmp_path):
    run_rmp(["tune", "--quiet", "--out", str(tmp_path), *SHORT, *EASY, "tune.iterations=3"])
    path = pd.read_csv(tmp_path / "tune_path.csv")
    assert path["smooth_objective"].iloc[-1] < path["smooth_objective"].iloc[0]
    assert len(path) >= 2 and path["success"].dtype == bool
    assert not path.drop(columns=["objective", "tune_objective"]).isna().any().any()
    compare = pd.read_csv(tmp_path / "tune_comparison.csv")
    assert list(compare["point"])[:2] == ["start", "optimiser's last iterate"]
    best = yaml.safe_load((tmp_path / "best_tuned_exact_preconditioned.yaml").read_text())
    chosen = path[path["success"]].sort_values("objective").iloc[0]
    assert best["kq"] == chosen["gains.kq"] and best["context"]["source"] == "tune_path.csv"
    assert (tmp_path / "figures" / "tune.png").stat().st_size > 0
    assert (
        json.loads((tmp_path / "provenance.json").read_text())["overrides"][-1] == "controller=preconditioned"
    )
    assert_provenance(tmp_path, "tune")


@pytest.mark.slow
def test_the_tracking_objective_adds_the_weighted_integral_of_the_position_error():
    """Smooth and strict alike: J_track - J = w * sum_k ||e_q||^2 T, the last from the recorded
    series of the same flight (a successful one: a failed flight has no objective)."""
    from rmp.studies.tune.work import _judge, objective_and_gradient

    tracking = ["tune.objective=tracking", "tune.tracking_weight=500"]
    experiment = Experiment.build(compose(["controller=preconditioned", *SHORT, *EASY, *tracking]))
    paper = Experiment.build(replaced(experiment.cfg, {"tune.objective": "paper"}))
    evaluate, theta0, _ = objective_and_gradient(experiment)
    value, penalty, _ = evaluate(theta0)
    plain = objective_and_gradient(paper)[0](theta0)
    flown = experiment.fly(None, record=True)
    pos = np.linalg.norm(flown.series.e_q[0], axis=-1)
    integral = np.sum(pos[:-1] ** 2) * (flown.t[1] - flown.t[0])
    assert value - plain[0] == pytest.approx(500 * integral, rel=1e-9) and penalty == plain[1]
    path = pd.DataFrame([{"gains.kR": 5.75, "gains.kq": 5.75, "gains.kv": 5.05, "gains.kOmega": 5.05}])
    path["controller.lam"] = 1.0
    judged = _judge(experiment, path).iloc[0]
    assert judged["success"], judged["reason"]
    assert judged["tune_objective"] - judged["objective"] == pytest.approx(500 * integral, rel=1e-9)


def test_a_path_without_a_strict_success_writes_no_gains_file():
    from rmp.studies.tune.work import outputs

    cfg = compose(["controller=preconditioned"])
    path = pd.DataFrame(
        {
            "iteration": [0, 1],
            "gains.kR": [5.0, 6.0],
            "gains.kq": [5.0, 6.0],
            "gains.kv": [5.0, 6.0],
            "gains.kOmega": [5.0, 6.0],
            "controller.lam": [1.0, 1.0],
            "smooth_objective": [90.0, 80.0],
            "penalty": [0.0, 0.0],
            "grad_norm": [1.0, 0.5],
            "success": [False, False],
            "reason": ["final position error 0.2 m > 0.1", "final position error 0.3 m > 0.1"],
        }
        | {k: [1.0, 1.0] for k in ("status", "objective", "effort_l2", "effort_peak_quarter", "pos_rms")}
        | {k: [1.0, 1.0] for k in ("tune_objective", "pos2_l2")}
        | {k: [1.0, 1.0] for k in ("pos_final", "pos_max_settled", "att_max_settled", "min_clearance")}
    )
    out = outputs(cfg, path)
    assert not [p for p in out if p.name.startswith("best_")]
    comparison = out[next(p for p in out if p.name == "tune_comparison.csv")]
    assert len(comparison) == 2 and not comparison["success"].any()
    assert comparison["reason"].str.startswith("final position error").all()


@pytest.mark.parametrize(
    "override, fragment",
    [
        ("sim.engine=numpy", "rmp tune differentiates the jax engine's flight: it needs sim.engine=jax"),
        ("experiment.initial.attitude=desired", "must not depend on the gains"),
        ("tune.bounds.gains=[0,10]", "tune.bounds.gains must be [low, high] with 0 < low < high"),
        ("tune.iterations=0", "tune.iterations must be > 0"),
    ],
)
def test_bad_tune_input_is_refused_before_anything_flies(tmp_path, override, fragment):
    out = tmp_path / "out"
    assert_refused(["tune", "--out", out, override], fragment, out)
    assert_refused(
        ["tune", "--out", out, "controller=euclidean", "tune.lam=true"], "needs a preconditioned", out
    )
