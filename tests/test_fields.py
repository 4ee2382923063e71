"""The maze and its field: geometry, exact derivatives, finiteness everywhere."""

from __future__ import annotations

import numpy as np
import pytest

from tests.conftest import central_difference


def _points_inside(maze, rng, n=300):
    p = np.column_stack([rng.uniform(-1, 1, 4 * n), rng.uniform(-2, 1.5, 4 * n), rng.uniform(0, 2, 4 * n)])
    return p[maze.clearance(p) > 0.01][:n]


def test_maze_walls_and_inside(maze):
    inside = np.array([[0.5, -1.8, 1.0], [0.2, 0.3, 0.5], [-0.75, 1.2, 1.9], [-0.8, 0.1, 1.0]])
    outside = np.array([[-0.2, -1.0, 1.0], [0.5, 0.7, 1.0], [-0.25, 1.0, 1.0], [0.5, -1.0, 2.5], [1.2, 0, 1]])
    assert maze.inside(inside).all() and not maze.inside(outside).any()
    assert (maze.clearance(inside) > 0).all() and (maze.clearance(outside) < 0).all()
    # distances to the nearest wall, worked by hand
    np.testing.assert_allclose(maze.clearance(inside), [0.5, 0.2, 0.1, 0.1])
    np.testing.assert_allclose(maze.clearance(outside), [-0.2, -0.2, -0.25, -0.5, -0.2])


def test_corridor_frames(maze):
    c1, c2, c3 = maze.corridors
    np.testing.assert_allclose([c.length for c in maze.corridors], [2.25, 1.25, 1.25])
    np.testing.assert_allclose([c.arc_start for c in maze.corridors], [0.0, 2.25, 3.5])
    np.testing.assert_allclose(c2.tangent, [-1, 0])
    s, rho = c2.coordinates(np.array(0.0), np.array(0.3))
    assert s == pytest.approx(0.5) and rho == pytest.approx(0.05)
    for c in maze.corridors:
        assert abs(np.dot(c.tangent, c.normal)) < 1e-15
    assert list(maze.corridor_index(np.array([[0.5, -1, 1], [0, 0.25, 1], [-0.75, 1, 1]]))) == [0, 1, 2]


def test_jacobian_matches_finite_differences(X, maze, rng):
    p = _points_inside(maze, rng)
    value, J = X.with_jacobian(p)
    np.testing.assert_allclose(value, X(p), rtol=0, atol=1e-14)
    for j in range(3):
        e = np.eye(3)[j]
        fd = central_difference(lambda h: X(p + h[..., None] * e), np.zeros(len(p)), 1e-3)
        np.testing.assert_allclose(J[..., j], fd, atol=1e-9)


def test_hessian_matches_finite_differences_of_the_jacobian_and_is_symmetric(X, maze, rng):
    p = _points_inside(maze, rng)
    F, J, H = X.with_hessian(p)
    np.testing.assert_allclose(F, X(p), rtol=0, atol=1e-14)
    for k in range(3):
        numeric = central_difference(
            lambda h: X.with_jacobian(p + h[:, None] * np.eye(3)[k])[1], np.zeros(len(p)), 1e-3
        )
        np.testing.assert_allclose(H[..., k], numeric, rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(H, np.swapaxes(H, -1, -2), rtol=0, atol=1e-12)


def test_flow_derivatives_match_finite_differences_of_lower_ones(X, maze, rng):
    """d^{k+1} = D(d^k) . X along the flow: check each order by differencing the one below."""
    p = _points_inside(maze, rng, 50)
    d = X.flow_derivatives(p, order=4)
    np.testing.assert_array_equal(d[0], p)
    np.testing.assert_allclose(d[1], X(p), rtol=0, atol=1e-15)
    v = X(p)
    for k in range(1, 4):
        fd = central_difference(
            lambda h: X.flow_derivatives(p + h[:, None] * v, order=k)[k], np.zeros(len(p)), 1e-3
        )
        # along the flow the derivative of d^k is d^{k+1} (X does not depend on t)
        np.testing.assert_allclose(d[k + 1], fd, atol=1e-7 * 10**k)


def test_field_is_finite_everywhere(X, rng):
    far = rng.uniform(-200, 200, size=(2000, 3))
    value, J = X.with_jacobian(far)
    d = X.flow_derivatives(far, order=4)
    assert np.isfinite(value).all() and np.isfinite(J).all() and np.isfinite(d).all()
    assert (np.linalg.norm(value, axis=-1) < 0.8).all()


def test_saturation_bounds_the_field(X, maze, rng):
    p = _points_inside(maze, rng)
    assert np.linalg.norm(X(p), axis=-1).max() < X.saturation
