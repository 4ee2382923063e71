"""The jax engine against the numpy engine (the same mathematics, compiled) and the scipy
oracle; autodiff Omega_d against Lee's chain and against central differences; jax-only
user fields; the GPU, where there is one."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from rmp.config.compose import compose
from rmp.control.controller import RATES, thrust, translational_command
from rmp.control.laws import GAIN_KEYS
from rmp.flights.experiment import Experiment, build_field, build_maze, fly
from rmp.geometry.arrays import jax_numpy
from rmp.sim.engine import Noise, Perturbation
from rmp.world.body import State
from tests.conftest import assert_refused, central_difference, run_rmp

FLIGHTS = [
    ["controller=euclidean"],
    ["controller=preconditioned"],
    ["controller=preconditioned", "controller.form=full", "experiment=inexact"],
    ["controller=hybrid"],
    ["controller=preconditioned", "controller.tensor=as_printed", "controller.lam=5"],
]
# ok, collided, collided, diverged (k_Omega = 500, torque unsaturated) and others
GAIN_ROWS = np.array(
    [
        [5.75, 5.75, 2.575, 5.05],
        [1, 1, 0.1, 0.1],
        [1, 20, 0.1, 10],
        [5.75, 5.75, 2.575, 500],
        [1, 1, 10, 10],
        [20, 20, 0.1, 0.1],
    ]
)


@pytest.mark.parametrize("flight", FLIGHTS, ids=lambda o: "-".join(x.split("=")[1] for x in o))
def test_jax_flies_as_numpy_does(flight):
    numpy, jax = (fly(compose(flight + ["sim.duration=2", f"sim.engine={e}"])) for e in ("numpy", "jax"))
    assert numpy.status == jax.status == ("ok",)
    assert np.abs(numpy.series.p - jax.series.p).max() <= 1e-9
    assert np.abs(numpy.series.tau - jax.series.tau).max() <= 1e-6
    for name, value in numpy.metrics.items():
        np.testing.assert_allclose(jax.metrics[name], value, rtol=1e-9, atol=1e-12, err_msg=name)


@pytest.mark.parametrize("law", ["preconditioned", "hybrid"])
def test_a_zero_error_start_stays_on_the_reference_under_jax(law):
    """Zero error stays zero up to the zero-order hold's O(T) (~1e-4 m over 4 s at 500 Hz)."""
    from tests.test_closed_loop import ON_REFERENCE

    result = fly(compose([f"controller={law}", *ON_REFERENCE, "sim.duration=4", "sim.engine=jax"]))
    assert result.status == ("ok",) and result.metrics["pos_max"][0] < 2e-4


def test_jax_flies_noise_and_perturbations_as_numpy_does():
    perturbation = Perturbation(
        np.array([[0.02, -0.01, 0.03], [0.0, 0.04, -0.02]]),
        np.array([[1.1, 0.9, 1.2], [0.8, 1.0, 1.1]]),
        np.array([1.15, 0.85]),
        np.array([[0.3, -0.2, 0.1], [-0.1, 0.0, 0.4]]),
        Noise((1e-3, 1e-2, 0.01, 0.002), np.array([3, 4])),
    )
    gains = np.repeat(GAIN_ROWS[:1], 2, axis=0)
    runs = [
        fly(
            compose(["controller=preconditioned", "sim.duration=1", f"sim.engine={e}"]),
            gains,
            record=True,
            perturbation=perturbation,
        )
        for e in ("numpy", "jax")
    ]
    assert runs[0].status == runs[1].status
    assert np.abs(runs[0].series.p - runs[1].series.p).max() <= 1e-9


@pytest.mark.parametrize("experiment", ["exact", "inexact"])
def test_failures_have_the_same_status_message_and_stop_in_both_engines(experiment):
    """Runs that collide, diverge (a non-finite command or the bound) and fly on, in one batch."""
    runs = [
        fly(
            compose([f"experiment={experiment}", "saturation.tau_max=1e9", f"sim.engine={e}"]),
            GAIN_ROWS,
            record=False,
        )
        for e in ("numpy", "jax")
    ]
    assert {"ok", "collided", "diverged"} <= set(runs[0].status)
    assert runs[0].status == runs[1].status
    assert runs[0].message == runs[1].message
    np.testing.assert_array_equal(runs[0].stop, runs[1].stop)


def test_a_run_leaving_the_maze_stops_alike_in_both_engines():
    """Pushed back out through the open start of corridor 1 by a constant force along -y."""
    perturbation = Perturbation(np.zeros((1, 3)), np.ones((1, 3)), np.ones(1), np.array([[0.0, -30.0, 0.0]]))
    runs = [
        fly(
            compose([f"sim.engine={e}"]),
            GAIN_ROWS[:1],
            record=False,
            perturbation=perturbation,
        )
        for e in ("numpy", "jax")
    ]
    assert runs[0].status == runs[1].status == ("left_maze",)
    assert runs[0].message == runs[1].message
    np.testing.assert_array_equal(runs[0].stop, runs[1].stop)


def test_autodiff_omega_d_is_lees_chain_for_the_euclidean_law():
    analytic, autodiff = (
        fly(compose(["controller=euclidean", "sim.engine=jax", "sim.duration=1", f"controller.omega_d={o}"]))
        for o in ("analytic", "autodiff")
    )
    assert np.abs(analytic.series.p - autodiff.series.p).max() <= 1e-12
    assert np.abs(analytic.series.tau - autodiff.series.tau).max() <= 1e-8


@pytest.mark.parametrize("form", ["section5", "full"])
def test_autodiff_rates_are_derivatives_of_nu_along_the_models_flow(form, rng):
    """nu' and nu'' by jvp equal central differences of nu (numpy, complex-step Jacobian) along
    p(s) = p + s p' + s^2/2 f b3, p'(s) = p' + s f b3 + s^2/2 (f b3)', the reference shifted
    by s; (f b3)' = f' b3 + f R (Omega x e3) with f' = d(nu . b3)/ds."""
    jnp = jax_numpy()
    cfg = compose(["controller=preconditioned", f"controller.form={form}", "controller.lam=2"])
    experiment = Experiment.build(cfg)
    ctrl, curve = experiment.controller, experiment.curve
    from rmp.control.laws import Gains
    from rmp.geometry.so3 import exp
    from rmp.world.reference import Reference

    ref = curve.sample(np.array([1.3])).with_field(ctrl.field)
    ref = Reference(*(None if a is None else a[0] for a in ref.__dict__.values()))
    B = 3
    R = exp(0.3 * rng.standard_normal((B, 3)))
    x = State(
        R,
        ref.p + 0.05 * rng.standard_normal((B, 3)),
        rng.standard_normal((B, 3)),
        rng.standard_normal((B, 3)),
    )
    gains = Gains.of(*np.array([5.75, 5.75, 2.575, 5.05]))
    gains = Gains.of(*(np.repeat(getattr(gains, k), B) for k in GAIN_KEYS))

    def nu(s, jerk):
        b3 = x.R[..., :, 2]
        acc = f[:, None] * b3
        pdot = x.pdot + s * acc + 0.5 * s * s * jerk
        xs = State(x.R, x.p + s * x.pdot + 0.5 * s * s * acc, np.einsum("bji,bj->bi", x.R, pdot), x.Omega)
        return translational_command(ctrl.law, ctrl.field, xs, ref.shifted(s, ctrl.field), gains)[0]

    nu0 = translational_command(ctrl.law, ctrl.field, x, ref, gains)[0]
    f, active = thrust(nu0, x.R, ctrl.saturation)
    as_jax = [jnp.asarray(a) for a in (x.R, x.p, x.v, x.Omega)]
    from dataclasses import replace

    jctrl = replace(ctrl, law=replace(ctrl.law, lam=jnp.asarray(2.0)))
    jref = Reference(*(None if a is None else jnp.asarray(a) for a in ref.__dict__.values()))
    jgains = Gains(*(jnp.asarray(getattr(gains, k)) for k in GAIN_KEYS))
    dnu, ddnu = RATES["autodiff"](
        jctrl, State(*as_jax), jref, jgains, None, jnp.asarray(nu0), jnp.asarray(f), jnp.asarray(active)
    )
    h = 1e-4
    numeric = central_difference(lambda s: nu(s[0], np.zeros((B, 3))), np.zeros(1), h)
    np.testing.assert_allclose(np.asarray(dnu), numeric, rtol=1e-6, atol=1e-6)
    b3 = x.R[..., :, 2]
    db3 = np.einsum("bij,bj->bi", x.R, np.cross(x.Omega, [0.0, 0.0, 1.0]))
    df = np.where(active, np.sum(numeric * b3, -1) + np.sum(nu0 * db3, -1), 0.0)
    jerk = df[:, None] * b3 + f[:, None] * db3
    second = (nu(h, jerk) - 2 * nu(0.0, jerk) + nu(-h, jerk)) / h**2
    np.testing.assert_allclose(np.asarray(ddnu), second, rtol=1e-4, atol=1e-3)


def test_a_field_beyond_the_jets_flies_under_jax_and_is_refused_by_numpy(tmp_path):
    target = ["field=python", "field._target_=tests.fields_for_tests.corridors_atan"]
    cfg = compose(target + ["sim.engine=jax"])
    field = build_field(cfg, "field", build_maze(cfg))
    p = np.array([[0.5, -1.5, 1.0], [0.45, 0.2, 1.1], [-0.7, 0.5, 0.9]])
    value, J = field.with_jacobian(jax_numpy().asarray(p))
    for j in range(3):
        numeric = central_difference(lambda h: field(p + h[:, None] * np.eye(3)[j]), np.zeros(len(p)), 1e-3)
        np.testing.assert_allclose(np.asarray(J)[..., j], numeric, atol=1e-9)
    run_rmp(["simulate", "--quiet", "--out", str(tmp_path / "jax"), *target, "sim.duration=2"])
    errors = pd.read_csv(tmp_path / "jax" / "data" / "exact_f10_u100_preconditioned_errors_control.csv")
    assert len(errors) == 1001 and errors["pos_err"].iloc[-1] < 0.1
    run_rmp(["diagnose", "--quiet", "--out", str(tmp_path / "why"), *target, "sim.duration=2"])
    assert_refused(
        ["simulate", "--out", tmp_path / "run", *target, "sim.engine=numpy"],
        "cannot be differentiated: under sim.engine=numpy",
        tmp_path / "run",
    )


@pytest.mark.gpu
def test_the_papers_sweep_runs_on_a_gpu(tmp_path):
    jax = pytest.importorskip("jax")
    jax_numpy()
    if not any(d.platform == "gpu" for d in jax.devices()):
        pytest.skip("jax sees no GPU here")
    from tests.conftest import run_rmp

    run_rmp(["sweep", "--quiet", "--out", str(tmp_path), "--workers", "1"])
    import pandas as pd

    (table,) = [pd.read_csv(f) for f in tmp_path.glob("sweep_*.csv")]
    assert len(table) == 625 and table["success"].any()


@pytest.mark.slow
def test_a_padded_scan_flies_as_the_exact_one():
    """sim.horizon_block pads the jax scan past N with every run frozen: the same statuses,
    messages, stops, metrics and time series, to the bit, for runs that fly, collide and
    diverge, with measurement noise; the numpy engine, which loops to N, ignores it."""
    perturbation = Perturbation(
        np.zeros((len(GAIN_ROWS), 3)),
        np.ones((len(GAIN_ROWS), 3)),
        np.ones(len(GAIN_ROWS)),
        np.zeros((len(GAIN_ROWS), 3)),
        Noise((1e-4, 1e-3, 0.001, 0.0002), np.arange(len(GAIN_ROWS))),
    )
    base = ["controller=preconditioned", "saturation.tau_max=1e9", "sim.duration=4", "sim.engine=jax"]
    exact, padded = (
        fly(compose(base + [f"sim.horizon_block={b}"]), GAIN_ROWS, record=True, perturbation=perturbation)
        for b in (0, 1000)
    )
    assert {"ok", "collided", "diverged"} <= set(exact.status)
    assert exact.status == padded.status and exact.message == padded.message
    np.testing.assert_array_equal(exact.stop, padded.stop)
    for name, value in exact.metrics.items():
        np.testing.assert_array_equal(padded.metrics[name], value, err_msg=name)
    assert padded.series.p.shape == exact.series.p.shape == (len(GAIN_ROWS), 2001, 3)
    np.testing.assert_array_equal(padded.series.p, exact.series.p)
    np.testing.assert_array_equal(padded.series.tau, exact.series.tau)
