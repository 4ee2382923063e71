"""The tracking laws: the desired attitude, Omega_d by both methods, and lambda = 0."""

from __future__ import annotations

import numpy as np
import pytest

from rmp.config.compose import compose
from rmp.control.controller import (
    Controller,
    Memory,
    Saturation,
    control,
    desired_attitude,
    finite_difference_rates,
)
from rmp.control.laws import REGISTRY, Gains, Law
from rmp.flights.experiment import fly
from rmp.geometry.so3 import vee
from rmp.world.body import Body, State
from rmp.world.reference import Reference
from tests.conftest import assert_refused

BODY = Body(np.array([0.082, 0.0845, 0.1377]))
NO_LIMITS = Saturation(-1e9, 1e9, 1e9)


def test_desired_attitude_is_a_rotation_with_b3_along_nu(rng):
    nu = rng.normal(size=(500, 3))
    R = np.broadcast_to(np.eye(3), (500, 3, 3))
    R_d = desired_attitude(nu, R)[0]
    np.testing.assert_allclose(
        np.swapaxes(R_d, -1, -2) @ R_d, np.broadcast_to(np.eye(3), R_d.shape), atol=1e-14
    )
    np.testing.assert_allclose(np.linalg.det(R_d), 1.0)
    np.testing.assert_allclose(R_d[..., 2], nu / np.linalg.norm(nu, axis=-1, keepdims=True))
    np.testing.assert_allclose(R_d[..., 0, 0], 0.0, atol=1e-15)  # b1 = e1 x b3 / |.| is orthogonal to e1


def test_desired_attitude_guards_its_singularities():
    nu = np.array([[1.0, 0, 0], [-2.0, 0, 0], [0, 0, 0], [1e-300, 0, 0]])
    R = np.broadcast_to(np.eye(3), (4, 3, 3))
    R_d = desired_attitude(nu, R)[0]
    assert np.isfinite(R_d).all()
    np.testing.assert_allclose(
        np.swapaxes(R_d, -1, -2) @ R_d, np.broadcast_to(np.eye(3), R_d.shape), atol=1e-14
    )
    np.testing.assert_allclose(R_d[2:, :, 2], [[0, 0, 1], [0, 0, 1]])  # nu = 0: keep the body's own e3


def _on_reference(curve, t, h=1e-4):
    """State exactly on the reference at time t, with R = R_d and Omega = Omega_d (by a
    central difference of R_d(p_d''(t)) with step h), and the reference sample."""
    ref = curve.sample(np.array([t - h, t, t + h]))
    R_d = desired_attitude(ref.a, np.broadcast_to(np.eye(3), (3, 3, 3)))[0]
    Omega_d = vee(R_d[1].T @ (R_d[2] - R_d[0]) / (2 * h))
    dR2 = (R_d[2] - 2 * R_d[1] + R_d[0]) / h**2
    dR1 = (R_d[2] - R_d[0]) / (2 * h)
    dOmega_d = vee(dR1.T @ dR1 + R_d[1].T @ dR2)
    x = State(R_d[1][None], ref.p[1][None], (R_d[1].T @ ref.v[1])[None], Omega_d[None])
    sample = Reference(ref.t[1], ref.p[1], ref.v[1], ref.a[1], ref.jerk[1], ref.snap[1])
    return x, sample, Omega_d, dOmega_d


@pytest.mark.parametrize("t", [1.3, 4.0, 7.7])
def test_analytic_omega_d_matches_differentiated_R_d(curves, t):
    """Lee's chain rule on the zero-error motion equals R_d differentiated numerically."""
    gains = Gains.of(5.75, 5.75, 7.525, 2.575)
    x, ref, Omega_true, dOmega_true = _on_reference(curves["field"], t)
    ctrl = Controller(Law("euclidean"), None, BODY, NO_LIMITS, 0.002, "analytic")
    cmd = control(ctrl, x, ref, gains, Memory(x.R, x.R))[0]
    np.testing.assert_allclose(cmd.Omega_d[0], Omega_true, rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(cmd.dOmega_d[0], dOmega_true, rtol=1e-5, atol=1e-6)


def test_finite_difference_omega_d_converges_at_second_and_first_order(curves):
    """Omega_d from R_d at t, t-T, t-2T: error O(T^2); Omega_d': O(T)."""
    curve = curves["field"]
    t = 4.0
    _, _, Omega_true, dOmega_true = _on_reference(curve, t)
    errors = []
    for T in (8e-3, 4e-3, 2e-3):
        ref = curve.sample(np.array([t - 2 * T, t - T, t]))
        R_d = desired_attitude(ref.a, np.broadcast_to(np.eye(3), (3, 3, 3)))[0]
        W, dW = finite_difference_rates(R_d[2:], Memory(R_d[1:2], R_d[0:1]), T)
        errors.append((np.abs(W[0] - Omega_true).max(), np.abs(dW[0] - dOmega_true).max()))
    e = np.array(errors)
    orders = np.log2(e[:-1] / e[1:])
    assert np.all(orders[:, 0] > 1.8), orders
    assert np.all(orders[:, 1] > 0.8), orders


@pytest.mark.parametrize("law", ["section5", "full"])
def test_lambda_zero_gives_the_euclidean_law_exactly(law):
    common = ["sim.duration=2.0", "gains=exact_euclidean"]
    euclid = fly(compose(common + ["controller=euclidean"]))
    pre = fly(compose(common + ["controller=preconditioned", f"controller.form={law}", "controller.lam=0"]))
    for name in ("p", "R", "Omega", "f", "tau"):
        np.testing.assert_array_equal(getattr(pre.series, name), getattr(euclid.series, name))
    pre1 = fly(compose(common + ["controller=preconditioned", f"controller.form={law}"]))
    assert np.abs(pre1.series.p - euclid.series.p).max() > 1e-4


def test_attitude_error_is_lees_half_skew_part(rng):
    """A rotation by theta about a unit axis a gives e_R = sin(theta) a (Lee et al.'s
    1/2 (R_d^T R - R^T R_d)^vee, by Rodrigues' formula), so ~ the rotation vector when small."""
    from rmp.control.controller import attitude_error
    from rmp.geometry.so3 import exp

    axis = rng.normal(size=(200, 3))
    axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
    theta = rng.uniform(-3.0, 3.0, 200)
    R_d = exp(rng.normal(size=(200, 3)))
    K = np.zeros((200, 3, 3))  # hat(axis), written out independently of rmp.lie.hat
    K[:, 0, 1], K[:, 0, 2], K[:, 1, 2] = -axis[:, 2], axis[:, 1], -axis[:, 0]
    K[:, 1, 0], K[:, 2, 0], K[:, 2, 1] = axis[:, 2], -axis[:, 1], axis[:, 0]
    rotation = np.eye(3) + np.sin(theta)[:, None, None] * K + (1 - np.cos(theta))[:, None, None] * K @ K
    e_R = attitude_error(R_d @ rotation, R_d)
    np.testing.assert_allclose(e_R, np.sin(theta)[:, None] * axis, atol=1e-14)
    small = 1e-4 * axis
    np.testing.assert_allclose(attitude_error(R_d @ exp(small), R_d), small, rtol=1e-8)


@pytest.mark.parametrize("name, form", [(n, f) for n, s in REGISTRY.items() for f in s.forms or (None,)])
def test_every_law_and_form_the_registry_allows_flies(name, form):
    """Each combination flies; a hybrid law whose switch is always on from the start, with no
    fade, is its preconditioned form exactly (so its full form gets X at p_d too)."""
    law = [f"controller={name}", "sim.duration=0.5"] + ([f"controller.form={form}"] if form else [])
    result = fly(compose(law))
    assert result.status == ("ok",) and np.isfinite(result.series.p).all()
    if REGISTRY[name].switched:
        always = [
            "controller.switch.q_on=1e3",
            "controller.switch.q_off=2e3",
            "controller.switch.v_on=1e3",
            "controller.switch.v_off=2e3",
            "controller.switch.ramp=0",
            "gains=exact_hybrid",
        ]
        pure = fly(
            compose(
                [
                    "controller=preconditioned",
                    "sim.duration=0.5",
                    f"controller.form={form}",
                    "gains=exact_hybrid",
                ]
            )
        )
        np.testing.assert_array_equal(fly(compose(law + always)).series.p, pure.series.p)


@pytest.mark.parametrize(
    "override, fragment",
    [
        (
            "controller.form=full",
            "controller.form is for the preconditioned and hybrid laws; the euclidean law has none",
        ),
        ("controller.lam=2", "controller.lam is for the preconditioned and hybrid laws"),
        ("controller.tensor=exact", "controller.tensor is for the preconditioned and hybrid laws"),
    ],
)
def test_what_the_registry_does_not_allow_is_refused(tmp_path, override, fragment):
    out = tmp_path / "sim"
    assert_refused(["simulate", "controller=euclidean", override, "--out", str(out)], fragment, out)


@pytest.mark.parametrize("override", ["controller.law=se3", "+controller.law=se3"])
def test_the_old_name_of_the_form_key_is_refused_with_the_new_name(tmp_path, override):
    out = tmp_path / "sim"
    fragment = "controller.law is now controller.form"
    assert_refused(["simulate", "controller=preconditioned", override, "--out", str(out)], fragment, out)


def test_a_saved_config_with_the_old_form_key_is_refused_with_the_new_name(tmp_path):
    saved = tmp_path / "old.yaml"
    saved.write_text("controller:\n  name: preconditioned\n  law: se3\n")
    out = tmp_path / "sim"
    fragment = "controller.law is now controller.form"
    assert_refused(["simulate", "--config", str(saved), "--out", str(out)], fragment, out)
