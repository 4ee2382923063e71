"""Beyond the paper: lambda as a batch axis, the lambda study, the hybrid law's hysteresis."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pandas as pd
import pytest

from rmp.config.compose import compose
from rmp.control.laws import Switch
from rmp.flights.experiment import fly
from tests.conftest import assert_provenance, assert_refused, run_rmp

SHORT = ["sim.duration=2"]
GAINS = np.array([[5.75, 5.75, 5.05, 5.05]])


def _series(result):
    return np.concatenate([result.series.p.ravel(), result.series.tau.ravel(), result.series.f.ravel()])


def test_lambda_zero_is_the_euclidean_law_exactly():
    euclidean = fly(compose(["controller=euclidean"] + SHORT), GAINS, record=True)
    zero = fly(compose(["controller=preconditioned"] + SHORT), GAINS, record=True, lam=[0.0])
    one = fly(compose(["controller=preconditioned"] + SHORT), GAINS, record=True, lam=[1.0])
    assert np.array_equal(_series(euclidean), _series(zero))
    assert not np.allclose(_series(euclidean), _series(one))  # lambda does act


def test_a_batch_of_lambdas_equals_each_lambda_alone():
    lams = [0.0, 0.5, 3.0]
    cfg = compose(["controller=preconditioned"] + SHORT)
    batch = fly(cfg, np.repeat(GAINS, 3, axis=0), record=True, lam=lams)
    for i, lam in enumerate(lams):
        alone = fly(
            compose(["controller=preconditioned", f"controller.lam={lam}"] + SHORT), GAINS, record=True
        )
        np.testing.assert_allclose(batch.series.p[i], alone.series.p[0], rtol=0, atol=1e-12)


def test_lambda_study_writes_the_curve_with_lambda_zero_equal_to_euclidean(tmp_path):
    out = tmp_path / "lam"
    run_rmp(
        [
            "study",
            "lambda",
            "--quiet",
            "--workers",
            "1",
            "--out",
            str(out),
            "experiment=exact",
            "study.lam.curve=0,2",
            "study.lam.joint=0,1",
            "sweep.grid.kR=5.75",
            "sweep.grid.kq=5.75,10.5",
            "sweep.grid.kv=5.05",
            "sweep.grid.kOmega=5.05",
        ]
        + SHORT
    )
    curve = pd.read_csv(out / "lambda_study.csv")
    joint = pd.read_csv(out / "lambda_joint.csv")
    assert list(curve["lam"]) == [0.0, 2.0] and len(joint) == 4
    gains = curve.loc[0, ["kR", "kq", "kv", "kOmega"]].to_numpy(float)[None]
    euclidean = fly(compose(["controller=euclidean"] + SHORT), gains)
    assert curve.loc[0, "pos_rms"] == pytest.approx(euclidean.metrics["pos_rms"][0], rel=1e-12)
    assert curve.loc[0, "effort_l2"] == pytest.approx(euclidean.metrics["u2_l2"][0], rel=1e-12)
    best = pd.read_csv(out / "lambda_joint_best.csv")
    assert list(best["lam"]) == [0.0, 1.0]
    assert list(best["successes"]) == list(joint.groupby("lam")["success"].sum())
    assert (out / "figures" / "lambda_study.png").stat().st_size > 0
    assert assert_provenance(out, "study lambda")["config_files"] == ["config_exact.yaml"]
    # the map: each lambda > 0 point against lambda = 0 at its gains, with the refined flights' band
    points = pd.read_csv(out / "lambda_map_points.csv")
    assert sorted(points["kq"]) == [5.75, 10.5] and set(points["lam"]) == {1.0}
    long = pd.read_csv(out / "lambda_map.csv").set_index(["kq", "measure"])
    for kq in (5.75, 10.5):
        at = joint[joint["kq"] == kq].set_index("lam")
        g = np.array([[5.75, kq, 5.05, 5.05]] * 2)
        fine = fly(
            compose(["controller=preconditioned", "sim.control_rate=2000", *SHORT]),
            g,
            lam=[1.0, 0.0],
            settle_time=3.0,
        ).metrics["pos_rms"]
        row = long.loc[(kq, "pos_rms")]
        assert row["diff"] == pytest.approx(at.loc[1.0, "pos_rms"] - at.loc[0.0, "pos_rms"], rel=1e-12)
        d_fine = fine[0] - fine[1]  # the paired band: the difference's own Richardson error
        assert row["diff_fine"] == pytest.approx(d_fine, rel=1e-6)
        error = abs(row["diff"] - d_fine) * 4 / 3
        assert row["band"] == pytest.approx(error + 1e-9 * at["pos_rms"].max(), rel=1e-6)
        worse = "better" if row["diff"] < 0 else "worse"
        small = abs(row["diff"]) <= 0.01 * max(abs(row["value"]), abs(row["base"]))  # compare.practical
        clear = "negligible" if small else worse
        assert row["verdict"] == ("tie" if abs(row["diff"]) <= row["band"] else clear)
    summary = pd.read_csv(out / "lambda_map_summary.csv")
    assert summary.drop(columns=["experiment", "lam"]).sum(axis=1).tolist() == [2]
    assert (out / "figures" / "lambda_map.png").stat().st_size > 0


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


def test_hybrid_law_switches_once_and_matches_its_two_limits(tmp_path):
    hybrid = fly(compose(["controller=hybrid", "sim.duration=5"]), GAINS, record=True)
    assert hybrid.status == ("ok",) and hybrid.metrics["switches"][0] == 1
    on = hybrid.series.on[0]
    assert not on[0] and on[-1] and _switches(on) == 1
    never = ["controller=hybrid", "controller.switch.q_on=0"] + SHORT
    always = [
        "controller=hybrid",
        "controller.switch.q_on=1e3",
        "controller.switch.q_off=2e3",
        "controller.switch.v_on=1e3",
        "controller.switch.v_off=2e3",
        "controller.switch.ramp=0",
    ] + SHORT
    run_rmp(["simulate", "--quiet", "--out", str(tmp_path / "sim"), "controller=hybrid"] + SHORT)
    errors = pd.read_csv(tmp_path / "sim" / "data" / "exact_f10_u100_hybrid_errors_control.csv")
    assert set(errors["precond_on"]) <= {0, 1}
    for overrides, law in ((never, "euclidean"), (always, "preconditioned")):
        pure = fly(compose([f"controller={law}"] + SHORT), GAINS, record=True)
        assert np.array_equal(_series(fly(compose(overrides), GAINS, record=True)), _series(pure)), law


@pytest.mark.parametrize(
    "args, fragment",
    [
        (["study", "lambda", "study.lam.curve=-1,1"], "controller.lam must be >= 0; got -1"),
        (["study", "lambda", "controller=euclidean"], "needs controller=preconditioned or controller=hybrid"),
        (["simulate", "controller=hybrid", "controller.lam=-0.5"], "controller.lam must be >= 0; got -0.5"),
        (
            ["simulate", "controller=hybrid", "controller.switch.q_on=0.1"],
            "controller.switch.q_on must be < controller.switch.q_off",
        ),
        (
            ["simulate", "controller=hybrid", "controller.switch.v_off=0.01"],
            "controller.switch.v_on must be < controller.switch.v_off",
        ),
    ],
)
def test_bad_study_and_hybrid_input_is_refused(tmp_path, args, fragment):
    out = tmp_path / "out"
    assert_refused(
        args[: 1 + (args[0] == "study")] + ["--out", str(out)] + args[1 + (args[0] == "study") :],
        fragment,
        out,
    )


ROBUST = [
    "study.robustness.samples=4",
    "study.robustness.chunk_size=2",
    "sim.duration=1",
    "experiment=inexact",
    "study.robustness.noise.position=1e-4",
    "study.robustness.protocol=own_gains",
]


@pytest.mark.slow
def test_robustness_is_identical_for_the_same_seed_and_any_worker_count(tmp_path):
    tables = {}
    for name, workers, seed in (("a", 2, 0), ("b", 2, 0), ("c", 1, 0), ("d", 1, 1)):
        out = tmp_path / name
        run_rmp(
            [
                "study",
                "robustness",
                "--quiet",
                "--workers",
                str(workers),
                "--out",
                str(out),
                f"study.robustness.seed={seed}",
            ]
            + ROBUST
        )
        tables[name] = (out / "robustness.csv").read_text()
    assert tables["a"] == tables["b"] == tables["c"]
    assert tables["a"] != tables["d"]
    table = pd.read_csv(tmp_path / "a" / "robustness.csv")
    assert len(table) == 8 and set(table["controller"]) == {"euclidean", "preconditioned"}
    # common random numbers: both laws fly the same draws
    draws = [c for c in table.columns if c.startswith(("offset_", "mass_", "inertia_", "force_", "noise_"))]
    by_law = [part.sort_values("sample")[draws].to_numpy() for _, part in table.groupby("controller")]
    np.testing.assert_array_equal(*by_law)
    summary = pd.read_csv(tmp_path / "a" / "robustness_summary.csv")
    assert list(summary["samples"]) == [4, 4] and set(summary["protocol"]) == {"own_gains"}
    assert (tmp_path / "a" / "figures" / "robustness.png").stat().st_size > 0


def test_robustness_flies_each_law_with_each_omega_d_method(tmp_path):
    """Under 1 mm and 1 cm/s of measurement noise the finite-difference Omega_d divides the
    noise by T^2; autodiff's does not: every autodiff run reaches the end."""
    run_rmp(
        ["study", "robustness", "--quiet", "--workers", "1", "--out", str(tmp_path)]
        + ROBUST[:3]
        + ROBUST[-1:]
        + [
            "study.robustness.samples=2",
            "study.robustness.noise.position=1e-3",
            "study.robustness.noise.velocity=1e-2",
            "study.robustness.omega_d=[finite_difference,autodiff]",
        ]
    )
    table = pd.read_csv(tmp_path / "robustness.csv")
    assert len(table) == 16  # 2 experiments x 2 laws x 2 methods x 2 samples
    assert set(zip(table["controller"], table["omega_d"])) == {
        (c, o) for c in ("euclidean", "preconditioned") for o in ("finite_difference", "autodiff")
    }
    assert (table.loc[table["omega_d"] == "autodiff", "status"] == "ok").all()
    summary = pd.read_csv(tmp_path / "robustness_summary.csv")
    assert len(summary) == 8 and set(summary["omega_d"]) == {"finite_difference", "autodiff"}
    assert_provenance(tmp_path, "study robustness")


def test_a_perturbation_of_nothing_is_the_nominal_run():
    from rmp.sim.engine import Noise, Perturbation

    cfg = compose(["controller=preconditioned"] + SHORT)
    nothing = Perturbation(
        np.zeros((1, 3)), np.ones((1, 3)), np.ones(1), np.zeros((1, 3)), Noise((0, 0, 0, 0), np.array([5]))
    )
    nominal = fly(cfg, GAINS, record=True)
    perturbed = fly(cfg, GAINS, record=True, perturbation=nothing)
    # equal up to rounding (R^T R v != v in the last bit), which the finite-difference Omega_d
    # (a second difference over T^2 = 4e-6 s^2) amplifies to about 1e-9
    np.testing.assert_allclose(_series(perturbed), _series(nominal), rtol=0, atol=1e-8)
    noisy = replace(nothing, noise=Noise((0, 0, 0.01, 0.002), np.array([5])))
    assert not np.allclose(_series(fly(cfg, GAINS, record=True, perturbation=noisy)), _series(nominal))


def test_plant_errors_enter_the_equations_of_motion():
    """Zero torque and rates: v' = f / ratio e3 + R^T d exactly, so one RKMK4 step is exact."""
    from rmp.geometry.so3 import exp
    from rmp.sim.dynamics import rkmk4_step
    from rmp.world.body import Body, Input, State

    R = exp(np.array([[0.3, -0.2, 0.5]]))
    force, ratio, f, h = np.array([[0.2, -0.1, 0.4]]), np.array([1.25]), np.array([2.0]), 0.01
    body = Body(np.array([0.082, 0.0845, 0.1377]), "moment", ratio, force)
    x = State(R, np.zeros((1, 3)), np.zeros((1, 3)), np.zeros((1, 3)))
    y = rkmk4_step(body, x, Input(f, np.zeros((1, 3))), h)
    acc = f[0] / ratio[0] * R[0, :, 2] + force[0]  # world frame
    np.testing.assert_allclose(y.p[0], 0.5 * acc * h**2, rtol=1e-12)
    np.testing.assert_allclose(y.pdot[0], acc * h, rtol=1e-12)


@pytest.mark.parametrize(
    "override, fragment",
    [
        ("study.robustness.samples=0", "study.robustness.samples must be > 0"),
        ("study.robustness.mass=1.5", "study.robustness.mass must be <= 0.9"),
        ("study.robustness.offset_radius=0.5", "puts the start of sample"),
        ("study.robustness.controllers=[pid]", "study.robustness.controllers must list some of euclidean"),
        ("study.robustness.noise.rates=-1", "study.robustness.noise.rates must be >= 0"),
        ("study.robustness.lams=[0]", "study.robustness.lams must list lambdas in (0, 1000]"),
        ("study.robustness.protocol=own", "study.robustness.protocol"),
    ],
)
def test_bad_robustness_input_is_refused(tmp_path, override, fragment):
    out = tmp_path / "out"
    assert_refused(["study", "robustness", "--out", str(out), override], fragment, out)


def test_the_hybrid_law_is_sweepable_over_its_thresholds(tmp_path):
    out = tmp_path / "sw"
    run_rmp(
        [
            "sweep",
            "--quiet",
            "--workers",
            "1",
            "--out",
            str(out),
            "controller=hybrid",
            "sim.duration=1",
            "sweep.grid.kR=5.75",
            "sweep.grid.kq=5.75",
            "sweep.grid.kv=5.05",
            "sweep.grid.kOmega=5.05",
            "sweep.grid.q_on=0.01,0.3",
            "controller.switch.q_off=0.5",
            "controller.switch.v_on=1",
            "controller.switch.v_off=2",
        ]
    )
    table = pd.read_csv(out / "sweep_exact_hybrid.csv")
    assert list(table["controller.switch.q_on"]) == [0.01, 0.3]
    assert table["pos_rms"].iloc[0] != table["pos_rms"].iloc[1]  # the threshold matters
    bad = tmp_path / "bad"
    assert_refused(
        ["sweep", "--out", str(bad), "controller=hybrid", "sweep.grid.q_on=0.01,0.09"],
        "controller.switch.q_on must be < controller.switch.q_off",
        bad,
    )


def test_perturbed_plant_agrees_with_the_scipy_oracle():
    from rmp.sim.engine import Noise, Perturbation

    cfg = compose(["controller=preconditioned", "sim.duration=0.5"])
    perturbation = Perturbation(
        np.array([[0.02, -0.01, 0.03], [0.0, 0.04, -0.02]]),
        np.array([[1.1, 0.9, 1.2], [0.8, 1.0, 1.1]]),
        np.array([1.15, 0.85]),
        np.array([[0.3, -0.2, 0.1], [-0.1, 0.0, 0.4]]),
        Noise((0, 0, 0.01, 0.002), np.array([3, 4])),
    )
    gains = np.repeat(GAINS, 2, axis=0)
    batched = fly(cfg, gains, record=True, perturbation=perturbation)
    oracle = fly(
        compose(["controller=preconditioned", "sim.duration=0.5", "sim.engine=scipy"]),
        gains,
        record=True,
        perturbation=perturbation,
    )
    assert batched.status == oracle.status == ("ok", "ok")
    assert np.abs(batched.series.p - oracle.series.p).max() <= 1e-8


def test_the_fade_reaches_full_weight_in_ramp_seconds():
    switch = Switch(q_on=0.1, q_off=0.2, v_on=1, v_off=2, ramp=0.01)
    on, weight, period = np.ones(1, dtype=bool), np.zeros(1), 0.002
    weights = []
    for _ in range(8):
        weight = switch.fade(weight, on, period)
        weights.append(weight[0])
    np.testing.assert_allclose(weights, [0.2, 0.4, 0.6, 0.8, 1, 1, 1, 1], rtol=1e-12)
    np.testing.assert_allclose(switch.fade(np.ones(1), ~on, period), 0.8, rtol=1e-12)
