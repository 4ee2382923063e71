"""SE(3) with the left-invariant metric diag(J, I): the connection and the reward metric's
difference tensor against Christoffel symbols computed independently, from the metric alone, in
exponential coordinates q = (theta, p), R = R0 Exp(theta)."""

from __future__ import annotations

import numpy as np
import pytest

from rmp.geometry import se3, so3
from rmp.geometry.metric import christoffel_difference

J = np.array([0.082, 0.0845, 0.1377])
R0 = so3.exp(np.array([0.3, -0.5, 0.8]))
P0 = np.array([0.4, -1.2, 1.0])
COEF = (4 / 5, -1 / 5, 4 / 105, -1 / 280)  # 8th-order central differences


def _central(f, h=1e-3):
    return sum(c * (f(k * h) - f(-k * h)) for k, c in enumerate(COEF, start=1)) / h


def _right_jacobian(theta):
    """J_r with Exp(theta + d) = Exp(theta) Exp(J_r d + O(d^2))."""
    t = np.linalg.norm(theta)
    K = so3.hat(theta)
    if t < 1e-8:
        return np.eye(3) - 0.5 * K
    return np.eye(3) - (1 - np.cos(t)) / t**2 * K + (t - np.sin(t)) / t**3 * K @ K


def _field(R, p):
    """A roto-translational field X (6,) in the body frame E: smooth in R and p, not invariant."""
    w = R.T @ np.array([0.4, -0.2, 0.7]) + 0.3 * np.sin(p)
    v = R.T @ (np.tanh(p) + np.array([0.1, 0.5, 0.0])) + 0.2 * np.cos(p[0]) * R[2]
    return np.concatenate([w, v])


def _mu(lam, R, p):
    return lam * (se3.metric(J) @ _field(R, p))  # mu = lam X^flat, a covector in E


def _frame_derivatives(lam, R, p):
    """dmu[a, b] = E_b(mu_a): along R Exp(s e_b) (rotations) and p + s R e_b (translations)."""
    eye = np.eye(3)
    cols = [_central(lambda s, b=b: _mu(lam, R @ so3.exp(s * eye[b]), p)) for b in range(3)]
    cols += [_central(lambda s, b=b: _mu(lam, R, p + s * R @ eye[b])) for b in range(3)]
    return np.stack(cols, -1)


def _frame_of(q):
    """(R, p, A): the point of coordinates q and the map A(q): q' -> body velocity (Omega, v)."""
    R = R0 @ so3.exp(q[:3])
    A = np.zeros((6, 6))
    A[:3, :3] = _right_jacobian(q[:3])
    A[3:, 3:] = R.T
    return R, P0 + q[3:], A


def _coordinate_metric(lam):
    def metric(qs):
        out = []
        for q in np.atleast_2d(qs):
            R, p, A = _frame_of(q)
            mu = _mu(lam, R, p)
            G = se3.metric(J)
            g = G - np.outer(mu, mu) / (1 + mu @ np.linalg.solve(G, mu))
            out.append(A.T @ g @ A)
        return np.array(out).reshape(np.shape(qs)[:-1] + (6, 6))

    return metric


def test_the_right_jacobian():
    theta, d = np.array([0.3, -0.2, 0.5]), np.array([0.2, 0.7, -0.4])
    numeric = so3.vee(so3.exp(theta).T @ _central(lambda s: so3.exp(theta + s * d)))
    assert np.abs(numeric - _right_jacobian(theta) @ d).max() < 1e-10


def test_the_connection_is_the_christoffel_symbols_of_diag_j_i(rng):
    q, x, y = np.array([0.1, -0.2, 0.3, 0.0, 0.0, 0.0]), rng.normal(size=6), rng.normal(size=6)
    base = christoffel_difference(_coordinate_metric(0.0), q, x, y, method="central")
    R, p, A = _frame_of(q)
    # Gamma(x, y) in coordinates = A^-1 (nabla_{Ax} (A y) ) with A y read as a field: the
    # connection on frame components plus the derivative of A along x
    dA = _central(lambda s: _frame_of(q + s * x)[2])
    frame = se3.connection(J, A @ x, A @ y) + dA @ y
    assert np.abs(np.linalg.solve(A, frame) - base).max() < 1e-10 * np.abs(base).max()


@pytest.mark.parametrize("lam", [0.5, 2.0, 10.0])
@pytest.mark.parametrize("theta", [[0.0, 0.0, 0.0], [0.4, -0.3, 0.2]])
def test_the_reward_difference_tensor_is_the_christoffel_difference(rng, lam, theta):
    q = np.concatenate([theta, [0.05, -0.1, 0.02]])
    x, y = rng.normal(size=6), rng.normal(size=6)
    christoffel = christoffel_difference(_coordinate_metric(lam), q, x, y, method="central")
    christoffel -= christoffel_difference(_coordinate_metric(0.0), q, x, y, method="central")
    R, p, A = _frame_of(q)
    T = se3.reward_difference_tensor(J, _mu(lam, R, p), _frame_derivatives(lam, R, p), A @ x, A @ y)
    assert np.abs(np.linalg.solve(A, T) - christoffel).max() <= 1e-10 * np.abs(christoffel).max()


def test_the_printed_form_differs_on_se3(rng):
    R, p, A = _frame_of(np.zeros(6))
    x, y = rng.normal(size=6), rng.normal(size=6)
    mu, dmu = _mu(2.0, R, p), _frame_derivatives(2.0, R, p)
    exact = se3.reward_difference_tensor(J, mu, dmu, x, y)
    printed = se3.reward_difference_tensor(J, mu, dmu, x, y, form="as_printed")
    assert np.abs(exact - printed).max() > 1e-3 * np.abs(exact).max()


def _planar_field(p):
    """X on R^3 and its Jacobian (exact)."""
    X = np.array([np.tanh(p[1]) + 0.3, np.sin(p[0]) + 0.5, 0.1 * p[2]])
    DX = np.array([[0, 1 - np.tanh(p[1]) ** 2, 0], [np.cos(p[0]), 0, 0], [0, 0, 0.1]])
    return X, DX


def test_the_heading_field_and_its_frame_derivatives():
    """The field's values (b1 turned toward X's horizontal direction, the body flying X) and its
    frame derivatives against central differences along R Exp(s e_b) and p + s R e_b."""
    rotation = 1.7

    def X6(R, p):
        return se3.heading_field(*_planar_field(p), R, rotation)[0]

    X, DX = _planar_field(P0)
    value, frame = se3.heading_field(X, DX, R0, rotation)
    d = np.array([X[0], X[1], 0.0]) / np.hypot(X[0], X[1])
    assert np.allclose(R0 @ value[3:], X) and np.allclose(R0 @ value[:3], rotation * np.cross(R0[:, 0], d))
    eye = np.eye(3)
    numeric = [_central(lambda s, b=b: X6(R0 @ so3.exp(s * eye[b]), P0)) for b in range(3)]
    numeric += [_central(lambda s, b=b: X6(R0, P0 + s * R0 @ eye[b])) for b in range(3)]
    assert np.abs(np.stack(numeric, -1) - frame).max() < 1e-10


def _fly(overrides, engine="numpy", duration=2.0):
    from rmp.config.compose import compose
    from rmp.flights.experiment import Experiment

    base = ["controller=preconditioned", "gains=exact_euclidean", f"sim.engine={engine}"]
    return Experiment.build(compose(base + [f"sim.duration={duration}"] + overrides)).fly()


def test_the_se3_law_without_rotation_is_the_full_law_and_at_lambda_zero_lee():
    """A purely translational mu on SE(3) deforms only R^3 (a product metric): the se3 law's
    translational term is the full law's and its rotational term vanishes; at lambda = 0 there
    is no term at all."""
    full = _fly(["controller.form=full", "controller.lam=5"])
    se3_law = _fly(["controller.form=se3", "controller.lam=5"])
    assert np.abs(full.series.p - se3_law.series.p).max() < 1e-12
    assert np.abs(full.series.tau - se3_law.series.tau).max() < 1e-9
    lee = _fly(["controller=euclidean"])
    zero = _fly(["controller.form=se3", "controller.lam=0", "controller.rotation=0.5"])
    assert np.abs(lee.series.p - zero.series.p).max() < 1e-12


@pytest.mark.parametrize("engine, atol", [("jax", 1e-9), ("scipy", 1e-6)])
def test_the_se3_law_with_rotation_flies_alike_on_every_engine(engine, atol):
    """Over the first second (the heading term makes the loop sensitive later: docs/se3.md)."""
    over = ["controller.form=se3", "controller.lam=5", "controller.rotation=0.5"]
    numpy_flight, other = _fly(over, duration=1.0), _fly(over, engine, duration=1.0)
    assert np.abs(_fly(over[:2], duration=1.0).series.tau - numpy_flight.series.tau).max() > 1e-3  # it acts
    assert np.abs(numpy_flight.series.p - other.series.p).max() < atol


def test_rotation_is_for_the_se3_law(tmp_path):
    from tests.conftest import assert_refused

    out = tmp_path / "x"
    pre = ["simulate", "--out", out, "controller=preconditioned"]
    assert_refused(pre + ["controller.rotation=1"], "controller.rotation is for controller.form=se3", out)
    assert_refused(
        pre + ["controller.form=se3", "controller.rotation=-1"], "controller.rotation must be", out
    )
    assert_refused(["simulate", "--out", out, "controller.rotation=1"], "the euclidean law has none", out)
