"""The reward metric and its difference tensor against independent computations."""

from __future__ import annotations

import numpy as np
import pytest

from rmp.geometry.metric import (
    F_lambda,
    christoffel_difference,
    difference_tensor,
    norm,
    reward_cometric,
    reward_metric,
    sharp,
)
from rmp.studies.erratum import RandomField
from tests.fields_for_tests import GradientField

POINTS = 200


def _rel(a, b):
    return np.max(np.linalg.norm(a - b, axis=-1) / np.linalg.norm(b, axis=-1))


def _sample(rng, n, k=POINTS):
    return (rng.normal(size=(k, n)) for _ in range(3))


@pytest.mark.parametrize("n", [2, 3, 4])
@pytest.mark.parametrize("lam", [0.1, 1.0, 5.0])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_exact_tensor_matches_christoffel_symbols(n, lam, seed):
    rng = np.random.default_rng(100 * n + seed)
    field = RandomField.draw(rng, n, lam)
    p, x, y = _sample(rng, n)
    T = difference_tensor(field(p), field.jacobian(p), x, y)
    reference = christoffel_difference(field.metric, p, x, y)
    assert _rel(T, reference) <= 1e-9


def test_complex_step_and_central_differences_agree():
    rng = np.random.default_rng(7)
    field = RandomField.draw(rng, 3, 1.0)
    p, x, y = _sample(rng, 3)
    metric = field.metric
    a = christoffel_difference(metric, p, x, y, method="complex")
    b = christoffel_difference(metric, p, x, y, method="central")
    assert _rel(b, a) <= 1e-8


@pytest.mark.parametrize("form", ["exact", "as_printed"])
def test_symmetric_and_bilinear(form):
    rng = np.random.default_rng(3)
    field = RandomField.draw(rng, 3, 1.0)
    p, x, y = _sample(rng, 3)
    z = rng.normal(size=x.shape)
    a, b = rng.normal(size=(2, POINTS, 1))
    mu, dmu = field(p), field.jacobian(p)

    def T(u, v):
        return difference_tensor(mu, dmu, u, v, form=form)

    np.testing.assert_allclose(T(x, y), T(y, x), rtol=1e-12, atol=1e-10)
    np.testing.assert_allclose(T(a * x + b * z, y), a * T(x, y) + b * T(z, y), atol=1e-10)
    np.testing.assert_allclose(T(x, a * y + b * z), a * T(x, y) + b * T(x, z), atol=1e-10)


@pytest.mark.parametrize("form", ["exact", "as_printed"])
def test_zero_lambda_gives_zero_tensor(form):
    rng = np.random.default_rng(5)
    field = RandomField.draw(rng, 3, 0.0)
    p, x, y = _sample(rng, 3)
    T = difference_tensor(field(p), field.jacobian(p), x, y, form=form)
    assert np.all(T == 0.0)


@pytest.mark.parametrize("lam", [0.1, 1.0, 5.0])
def test_printed_form_is_right_for_gradient_fields_only(lam):
    rng = np.random.default_rng(6)
    p, x, y = _sample(rng, 3)
    grad = GradientField.draw(rng, 3, lam)
    exact = difference_tensor(grad(p), grad.jacobian(p), x, y)
    printed = difference_tensor(grad(p), grad.jacobian(p), x, y, form="as_printed")
    assert _rel(printed, exact) <= 1e-10
    assert _rel(exact, christoffel_difference(lambda q: reward_metric(np.eye(3), grad(q)), p, x, y)) <= 1e-9

    rot = RandomField.draw(rng, 3, lam)
    exact = difference_tensor(rot(p), rot.jacobian(p), x, y)
    printed = difference_tensor(rot(p), rot.jacobian(p), x, y, form="as_printed")
    assert _rel(printed, exact) > 1e-3


def test_one_dimensional_tensor_is_minus_F_lambda():
    rng = np.random.default_rng(8)
    for lam in (0.1, 1.0, 5.0):
        x = rng.normal(size=(POINTS, 1))
        xdot = rng.normal(size=(POINTS, 1))
        X, dX = np.sin(2 * x) + 0.3, 2 * np.cos(2 * x)
        T = difference_tensor(lam * X, lam * dX[..., None], xdot, xdot)
        np.testing.assert_allclose(T, -F_lambda(X, dX, lam) * xdot**2, rtol=1e-12, atol=1e-14)


def _spd(rng, n):
    a = rng.normal(size=(n, n))
    return a @ a.T + n * np.eye(n)


@pytest.mark.parametrize("n", [2, 3, 5])
def test_sherman_morrison_inverse(n):
    rng = np.random.default_rng(9)
    g = _spd(rng, n)
    mu = rng.normal(size=(POINTS, n))
    prod = reward_metric(g, mu) @ reward_cometric(g, mu)
    np.testing.assert_allclose(prod, np.broadcast_to(np.eye(n), prod.shape), atol=1e-11)
    np.testing.assert_allclose(
        reward_metric(g, mu), np.linalg.inv(reward_cometric(g, mu)), rtol=1e-10, atol=1e-12
    )


def test_reward_metric_contracts_only_along_mu_sharp():
    rng = np.random.default_rng(10)
    n = 4
    g = _spd(rng, n)
    mu = rng.normal(size=(POINTS, n))
    m = sharp(g, mu)
    gm = reward_metric(g, mu)
    Y = rng.normal(size=(POINTS, n))
    # g-orthogonal part of Y: subtract its g-projection on m
    Y_perp = Y - (np.einsum("ki,ij,kj->k", Y, g, m) / np.einsum("ki,ij,kj->k", m, g, m))[:, None] * m
    np.testing.assert_allclose(norm(gm, Y_perp), norm(g, Y_perp), rtol=1e-12)
    assert np.all(norm(gm, Y) < norm(g, Y))
    # along mu^#: ||m||_{g_mu}^2 = ||m||^2 / (1 + ||m||^2)
    m2 = norm(g, m) ** 2
    np.testing.assert_allclose(norm(gm, m) ** 2, m2 / (1 + m2), rtol=1e-12)


@pytest.mark.parametrize(
    "shapes, fragment",
    [
        (((5, 3), (5, 3, 3), (5, 2), (5, 3)), "x must have shape (..., 3); got mu(5, 3), x(5, 2)"),
        (((5, 3), (5, 3, 2), (5, 3), (5, 3)), "dmu must have shape (..., 3, 3); got dmu(5, 3, 2)"),
        (((5, 3), (5, 3), (5, 3), (5, 3)), "dmu must have shape (..., 3, 3); got dmu(5, 3)"),
        (((5, 3), (5, 3, 3), (5, 3), (5, 4)), "y must have shape (..., 3); got mu(5, 3), x(5, 3), y(5, 4)"),
        (((), (3, 3), (3,), (3,)), "mu must have shape (..., n) with n >= 1; got mu()"),
    ],
)
def test_shape_errors_name_the_shapes(shapes, fragment):
    arrays = [np.zeros(s) for s in shapes]
    with pytest.raises(ValueError) as info:
        difference_tensor(*arrays)
    assert fragment in str(info.value)


def test_unknown_form_is_rejected():
    with pytest.raises(ValueError, match="exact, as_printed"):
        difference_tensor(np.zeros(3), np.zeros((3, 3)), np.zeros(3), np.zeros(3), form="printed")
    v, J = np.zeros((2, 3)), np.zeros((2, 3, 3))
    for form in (None, [True, False], np.array([1.0, 0.0])):  # per run: booleans only
        with pytest.raises(ValueError, match="boolean array"):
            difference_tensor(v, J, v, v, form=form)


def test_a_form_per_run_is_each_runs_form(rng):
    """form as booleans per run (True: as printed) gives each run the tensor of its form."""
    mu, x, y = (rng.normal(size=(4, 3)) for _ in range(3))
    dmu = rng.normal(size=(4, 3, 3))
    printed = np.array([True, False, False, True])
    mixed = difference_tensor(mu, dmu, x, y, form=printed)
    as_printed, exact = (difference_tensor(mu, dmu, x, y, form=f) for f in ("as_printed", "exact"))
    np.testing.assert_array_equal(mixed[printed], as_printed[printed])
    np.testing.assert_array_equal(mixed[~printed], exact[~printed])
    assert np.abs(as_printed - exact)[printed].max() > 1e-6


def test_metric_shape_error():
    with pytest.raises(ValueError, match=r"g must have shape \(\.\.\., 3, 3\)"):
        reward_metric(np.eye(2), np.zeros(3))
