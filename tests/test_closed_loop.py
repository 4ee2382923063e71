"""The closed loop: invariants, convergence orders, the scipy oracle, failures, `rmp simulate`."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest
from typer.testing import CliRunner

from rmp.cli import app
from rmp.config.compose import compose
from rmp.control.laws import Gains
from rmp.flights.experiment import Experiment, build_sim, fly
from rmp.sim.engine import simulate
from tests.conftest import assert_refused, run_rmp

ON_REFERENCE = [
    "experiment.initial.offset=[0,0,0]",
    "experiment.initial.attitude=desired",
    "experiment.initial.velocity=reference",
    "experiment.initial.rates=desired",
    "saturation.f_min=-1e9",
    "saturation.f_max=1e9",
    "saturation.tau_max=1e9",
]
TERM_FORMS = [
    ["controller=euclidean"],
    ["controller=euclidean", "controller.omega_d=analytic"],
    ["controller=preconditioned"],
    ["controller=preconditioned", "controller.form=full"],
    ["controller=hybrid"],
]


def _parts(overrides):
    exp = Experiment.build(compose(overrides))
    return exp, exp.maze, exp.curve, exp.controller, build_sim(exp.cfg, exp.curve.t_f)


@pytest.mark.parametrize("law", TERM_FORMS, ids=lambda o: "-".join(x.split("=")[1] for x in o))
def test_zero_error_stays_small_and_shrinks_at_first_order(law):
    """Started on the reference, the sampled-data loop leaves it by O(T) only (zero-order hold).
    On the numpy engine (three control rates: three compiled programs per law under jax);
    under jax: tests/test_engines.py."""
    errors = []
    for rate in (250, 500, 1000):
        overrides = law + ON_REFERENCE + [f"sim.control_rate={rate}", "sim.duration=4", "sim.engine=numpy"]
        result = fly(compose(overrides))
        assert result.status == ("ok",)
        errors.append(result.metrics["pos_max"][0])
    errors = np.array(errors)
    assert errors[1] < 2e-4
    orders = np.log2(errors[:-1] / errors[1:])
    assert np.all((orders > 0.9) & (orders < 1.2)), orders


def test_rotation_stays_orthogonal_over_a_whole_run():
    result = fly(compose(["controller=preconditioned"]))
    R = result.series.R[0, : result.stop[0] + 1]
    assert np.abs(np.swapaxes(R, -1, -2) @ R - np.eye(3)).max() <= 1e-12


def test_integrator_is_fourth_order_under_step_halving():
    """Control period fixed; the plant's RKMK4 step halved: differences shrink 16-fold. On the
    numpy engine: the step is the jax engine's own lines (tests/test_engines.py), and each
    substep count would be another compiled program."""
    exp, maze, curve, ctrl, opts = _parts(["controller=preconditioned", "sim.duration=1", "sim.engine=numpy"])
    gains = Gains.of([5.75, 20.0], [5.75, 10.0], [5.05, 10.0], [5.05, 10.0])
    x0 = exp.start(gains)
    p = [simulate(ctrl, curve, maze, gains, x0, replace(opts, substeps=n)).series.p for n in (1, 2, 4, 8)]
    diffs = np.array([np.abs(a - b).max() for a, b in zip(p[:-1], p[1:])])
    orders = np.log2(diffs[:-1] / diffs[1:])
    assert np.all((orders > 3.7) & (orders < 4.4)), orders


GAIN_SETS = Gains.of([5.75, 15.25, 20.0], [5.75, 5.75, 10.0], [7.525, 7.525, 10.0], [2.575, 5.05, 7.525])


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["euclidean", "preconditioned"])
def test_the_jax_engine_agrees_with_the_scipy_oracle(controller):
    exp, maze, curve, ctrl, opts = _parts([f"controller={controller}", "sim.engine=jax"])
    x0 = exp.start(GAIN_SETS)
    compiled = simulate(ctrl, curve, maze, GAIN_SETS, x0, opts)
    oracle = simulate(ctrl, curve, maze, GAIN_SETS, x0, replace(opts, engine="scipy"))
    assert compiled.status == oracle.status == ("ok",) * 3
    assert np.abs(compiled.series.p - oracle.series.p).max() <= 1e-6


@pytest.mark.parametrize("engine, atol", [("numpy", 1e-12), ("jax", 1e-9)])
@pytest.mark.parametrize("controller", ["euclidean", "preconditioned"])
def test_a_batch_equals_its_runs_one_by_one(controller, engine, atol):
    """Runs never interact. Under jax a batch compiles to another program than a single run, so
    equal up to rounding (XLA vectorises by shape), not bitwise."""
    exp, maze, curve, ctrl, opts = _parts(
        [f"controller={controller}", "sim.duration=3", f"sim.engine={engine}"]
    )
    x0 = exp.start(GAIN_SETS)
    batch = simulate(ctrl, curve, maze, GAIN_SETS, x0, opts)
    for i in range(len(GAIN_SETS)):
        single = simulate(
            ctrl,
            curve,
            maze,
            GAIN_SETS.take([i]),
            exp.start(GAIN_SETS.take([i])),
            opts,
        )
        np.testing.assert_allclose(single.series.p[0], batch.series.p[i], rtol=0, atol=atol)
        np.testing.assert_allclose(single.series.tau[0], batch.series.tau[i], rtol=0, atol=1e3 * atol)


def test_diverging_gains_are_marked_and_write_no_nan(tmp_path):
    """An undamped discrete attitude loop (k_Omega T / J > 2, torque unsaturated) blows up."""
    result = CliRunner().invoke(
        app,
        [
            "simulate",
            "--out",
            str(tmp_path),
            "controller=euclidean",
            "gains.kOmega=500",
            "saturation.tau_max=1e12",
        ],
    )
    assert result.exit_code == 0, result.output
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["euclidean"]["status"] == "diverged"
    assert "diverged between t =" in summary["euclidean"]["message"]
    for csv in (tmp_path / "data").glob("exact_*.csv"):
        assert np.isfinite(pd.read_csv(csv).to_numpy()).all(), csv


def test_mixed_batch_keeps_the_good_runs_going():
    exp, maze, curve, ctrl, opts = _parts(
        ["controller=euclidean", "saturation.tau_max=1e12", "sim.duration=3"]
    )
    gains = Gains.of([5.75, 5.75], [5.75, 5.75], [7.525, 7.525], [2.575, 500.0])
    result = simulate(ctrl, curve, maze, gains, exp.start(gains), opts)
    assert result.status == ("ok", "diverged")
    assert result.stop[0] == len(result.t) - 1 and result.stop[1] < 10
    assert all(np.isfinite(v).all() for v in result.metrics.values())


def test_paper_gains_reach_the_end_and_rmp_simulate_writes_the_papers_csvs(tmp_path):
    result = CliRunner().invoke(app, ["simulate", "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    summary = json.loads((tmp_path / "summary.json").read_text())
    for controller in ("euclidean", "preconditioned"):
        run = summary[controller]
        assert run["status"] == "ok" and run["pos_final"] < 0.01, run
        traj = pd.read_csv(tmp_path / "data" / f"exact_f10_u100_{controller}_trajectory.csv")
        errs = pd.read_csv(tmp_path / "data" / f"exact_f10_u100_{controller}_errors_control.csv")
        assert list(traj.columns) == ["t", "q_x", "q_y", "q_z"] + [
            f"r{i}{j}" for i in (1, 2, 3) for j in (1, 2, 3)
        ]
        assert list(errs.columns) == ["t", "pos_err", "vel_err", "u_norm", "f"]
        assert errs["t"].iloc[-1] == pytest.approx(summary[controller]["stop_time"])
        assert (errs["f"] >= 0).all() and (errs["f"] <= 10).all() and (errs["u_norm"] <= 100 + 1e-9).all()
    fractions = summary["comparison"]["preconditioned"]
    pre, euc = (
        pd.read_csv(tmp_path / "data" / f"exact_f10_u100_{c}_errors_control.csv")
        for c in ("preconditioned", "euclidean")
    )
    n = min(len(pre), len(euc))
    assert fractions["pos_err_lower_fraction"] == np.mean(
        pre["pos_err"][:n].to_numpy() < euc["pos_err"][:n].to_numpy()
    )
    assert (tmp_path / "data" / "trajectory.csv").exists()
    assert "pos_rms" in result.output


@pytest.mark.parametrize(
    "override, fragment",
    [
        (
            "controller=pid",
            "unknown option 'pid' for 'controller'; allowed: euclidean, hybrid, preconditioned",
        ),
        ("controller.form=other", "controller.form must be one of section5, full"),
        ("gains.kq=-1", "gains.kq must be >= 0"),
        ("saturation.f_max=0", "saturation.f_max must be > 0"),
        ("sim.control_rate=0", "sim.control_rate must be > 0"),
        ("sim.control_rate=0.01", "control period <= t_f"),
        ("sim.bogus=1", "unknown key 'sim.bogus'"),
        (
            "controller.omega_d=analytic",
            "controller.omega_d must be finite_difference, autodiff or none for the preconditioned",
        ),
        ("experiment.initial.offset=[5,0,0]", "outside the maze"),
    ],
)
def test_bad_simulate_input_is_refused_and_nothing_written(tmp_path, override, fragment):
    out = tmp_path / "run"
    extra = [] if override.startswith("controller=") else ["controller=preconditioned"]
    assert_refused(["simulate", "--out", str(out), override] + extra, fragment, out)


@pytest.mark.parametrize("gains", [["gains.kR=1e160"], ["gains.kOmega=1e200", "gains.kR=1e200"]])
def test_an_overflowing_command_is_diverged_not_ok(tmp_path, gains):
    """||tau|| overflowing to inf would scale tau to exactly 0 and fly on unsteered: the run
    must be reported diverged, and its CSVs finite."""
    result = fly(compose(["controller=euclidean", "sim.duration=1", *gains]))
    assert result.status == ("diverged",), result.message
    run_rmp(["simulate", "--quiet", "--out", str(tmp_path), "controller=euclidean", "sim.duration=1", *gains])
    errors = pd.read_csv(tmp_path / "data" / "exact_f10_u100_euclidean_errors_control.csv")
    assert np.isfinite(errors.to_numpy()).all() and len(errors) >= 1


def test_rmp_simulate_builds_each_reference_once(monkeypatch):
    """Two laws on one experiment: the maze, X and each reference are built once; the second
    law's flight and the references' outputs reuse them."""
    import rmp.flights.experiment as experiment
    from rmp.infra import runs

    calls = {"build_reference": [], "build_maze": [], "build_field": []}
    for name, made in calls.items():
        real = getattr(experiment, name)
        monkeypatch.setattr(
            experiment, name, lambda *a, real=real, made=made, **k: made.append(a[1:2]) or real(*a, **k)
        )
    cfgs = [compose([f"controller={c}", "sim.duration=0.2"]) for c in ("euclidean", "preconditioned")]
    runs.simulate(cfgs)
    assert sorted(calls["build_reference"]) == [("alt_field",), ("field",)]
    assert len(calls["build_maze"]) == 1
    assert sorted(calls["build_field"]) == [("alt_field",), ("field",)]  # X once, the other field once
