"""Jets (truncated Taylor series) against finite differences and closed forms."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rmp.geometry.jets import Jet


def _taylor_by_fit(f, t0, degree, h=0.02, points=10):
    """Derivatives 0..degree at t0 from a least-squares polynomial fit on a symmetric stencil."""
    s = np.arange(-points, points + 1) * h
    V = np.vander(s, 2 * points + 1, increasing=True)
    coef = np.linalg.solve(V, np.stack([f(t0 + si) for si in s]))
    return coef[: degree + 1] * np.array([math.factorial(k) for k in range(degree + 1)])[:, None]


def composite(t):
    return (
        np.exp(np.sin(t)) * np.tanh(2 * t) / (1 + t * t) ** 0.25
        + np.sqrt(t + 2)
        - 3.0 / (t + 3)
        + np.cos(t) * np.square(t)
        - t
    )


def test_jet_derivatives_match_a_polynomial_fit():
    t0 = np.array([0.3, -0.7, 1.1])
    jet = composite(Jet.variable(t0, 1.0, 5)).derivatives()
    fit = _taylor_by_fit(composite, t0, 5)
    np.testing.assert_allclose(jet, fit, rtol=1e-6, atol=1e-8)


@pytest.mark.parametrize(
    "f, derivative",
    [
        (np.exp, lambda t, k: np.exp(t)),
        (np.sin, lambda t, k: np.sin(t + k * np.pi / 2)),
        (np.cos, lambda t, k: np.cos(t + k * np.pi / 2)),
    ],
)
def test_closed_form_series(f, derivative):
    t0 = np.linspace(-1, 1, 7)
    d = f(Jet.variable(t0, 1.0, 6)).derivatives()
    for k in range(7):
        np.testing.assert_allclose(d[k], derivative(t0, k), rtol=1e-13, atol=1e-13)


def test_tanh_and_power_closed_forms():
    t0 = np.linspace(-1, 1, 5)
    d = np.tanh(Jet.variable(t0, 1.0, 2)).derivatives()
    y = np.tanh(t0)
    np.testing.assert_allclose(d[1], 1 - y**2, rtol=1e-14)
    np.testing.assert_allclose(d[2], -2 * y * (1 - y**2), rtol=1e-13, atol=1e-15)
    u = Jet.variable(t0 + 2.0, 1.0, 3) ** -0.75
    r = -0.75
    for k in range(4):
        expected = math.prod(r - j for j in range(k)) * (t0 + 2.0) ** (r - k)
        np.testing.assert_allclose(u.derivatives()[k], expected, rtol=1e-13)
