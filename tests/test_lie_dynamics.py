"""SO(3) maps and the RKMK4 rigid-body step against independent facts."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from rmp.geometry.so3 import cross, exp, hat, log, vee
from rmp.sim.dynamics import flatten, rkmk4_step, vector_field
from rmp.world.body import Body, Input, State

J = np.array([0.082, 0.0845, 0.1377])


def test_exp_matches_matrix_exponential_and_log_inverts_it(rng):
    axis = rng.normal(size=(200, 3))
    w = axis / np.linalg.norm(axis, axis=-1, keepdims=True) * rng.uniform(1e-9, 3.0, size=(200, 1))
    R = exp(w)
    np.testing.assert_allclose(R, np.stack([expm(hat(wi)) for wi in w]), atol=1e-13)
    np.testing.assert_allclose(log(R), w, atol=1e-9)
    np.testing.assert_allclose(vee(hat(w)), w)
    np.testing.assert_allclose(cross(w, w[::-1]), np.cross(w, w[::-1]))


def test_free_rigid_body_conserves_energy_and_momentum(rng):
    """Torque-free: kinetic energy and |J Omega| are invariants of the exact flow."""
    B = 8
    x = State(
        exp(rng.normal(size=(B, 3))),
        rng.normal(size=(B, 3)),
        rng.normal(size=(B, 3)),
        3 * rng.normal(size=(B, 3)),
    )
    u = Input(np.zeros(B), np.zeros((B, 3)))
    body = Body(J)
    energy0 = 0.5 * np.sum(J * x.Omega**2, -1)
    momentum0 = np.linalg.norm(x.R @ (J * x.Omega)[..., None], axis=(-2, -1))
    for _ in range(2000):
        x = rkmk4_step(body, x, u, 1e-3)
    np.testing.assert_allclose(0.5 * np.sum(J * x.Omega**2, -1), energy0, rtol=1e-9)
    np.testing.assert_allclose(
        np.linalg.norm(x.R @ (J * x.Omega)[..., None], axis=(-2, -1)), momentum0, rtol=1e-9
    )
    assert np.abs(np.swapaxes(x.R, -1, -2) @ x.R - np.eye(3)).max() < 1e-13


@pytest.mark.parametrize("torque_input", ["moment", "acceleration"])
def test_rkmk4_is_fourth_order_against_dop853(rng, torque_input):
    body = Body(J, torque_input)
    x0 = State(
        exp(rng.normal(size=(1, 3))),
        rng.normal(size=(1, 3)),
        rng.normal(size=(1, 3)),
        2 * rng.normal(size=(1, 3)),
    )
    u = Input(np.array([3.0]), np.array([[0.4, -0.2, 0.3]]))
    exact = solve_ivp(
        lambda _t, y: vector_field(body, y, u),
        (0, 1.0),
        flatten(x0)[0],
        method="DOP853",
        rtol=1e-13,
        atol=1e-13,
    ).y[:, -1]
    errors = []
    for n in (20, 40, 80, 160):
        x = x0
        for _ in range(n):
            x = rkmk4_step(body, x, u, 1.0 / n)
        errors.append(np.abs(flatten(x)[0] - exact).max())
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(orders > 3.8) and np.all(orders < 4.3), orders
