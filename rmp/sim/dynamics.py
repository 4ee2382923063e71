"""The rigid body on SE(3) of Section IV-B, batched, and its SO(3)-preserving RKMK4 step.

R' = R hat(Omega), p' = R v, v' = -Omega x v + f e3 (gravity removed by feedback, Section
IV-B), and either J Omega' = J Omega x Omega + tau (``torque_input="moment"``, Lee et al.'s
model, the default) or Omega' = J^{-1}(J Omega x Omega) + tau (``"acceleration"``, the
paper's equation read literally).
"""

from __future__ import annotations

import numpy as np

from rmp.geometry.arrays import matmul, matvec, tmatvec
from rmp.geometry.so3 import cross, dexpinv, exp, hat
from rmp.world.body import E3, Body, Input, State


def _rates(body: Body, R, v, Omega, u: Input):
    pdot = matvec(R, v)
    f = u.f if body.mass_ratio is None else u.f / body.mass_ratio
    vdot = -cross(Omega, v) + f[:, None] * E3
    if body.force is not None:
        vdot = vdot + tmatvec(R, body.force)
    return pdot, vdot, body.angular_acceleration(Omega, u.tau)


def rkmk4_step(body: Body, x: State, u: Input, h: float) -> State:
    """One 4th-order Runge-Kutta-Munthe-Kaas step: R_{n+1} = R_n Exp(theta) stays on SO(3)."""
    theta_sum = p_sum = v_sum = W_sum = 0.0
    theta = k_theta = k_v = k_W = None
    v, W, R = x.v, x.Omega, x.R  # the rates do not depend on p
    for c, weight in ((0.0, 1 / 6), (0.5, 1 / 3), (0.5, 1 / 3), (1.0, 1 / 6)):
        if k_theta is not None:
            theta = c * k_theta
            v, W = x.v + c * k_v, x.Omega + c * k_W
            R = matmul(x.R, exp(theta))
        k_theta = h * (W if theta is None else dexpinv(theta, W))
        k_p, k_v, k_W = (h * r for r in _rates(body, R, v, W, u))
        theta_sum = theta_sum + weight * k_theta
        p_sum, v_sum, W_sum = p_sum + weight * k_p, v_sum + weight * k_v, W_sum + weight * k_W
    return State(matmul(x.R, exp(theta_sum)), x.p + p_sum, x.v + v_sum, x.Omega + W_sum)


def vector_field(body: Body, y: np.ndarray, u: Input) -> np.ndarray:
    """The flat right-hand side for y = (R.ravel(), p, v, Omega) of one body: scipy's oracle."""
    R = y[:9].reshape(1, 3, 3)
    v, Omega = y[12:15][None], y[15:18][None]
    pdot, vdot, Wdot = _rates(body, R, v, Omega, u)
    return np.concatenate([(R @ hat(Omega)).ravel(), pdot[0], vdot[0], Wdot[0]])


def flatten(x: State) -> np.ndarray:
    """(B, 18): R.ravel(), p, v, Omega per body, the layout of :func:`vector_field`."""
    return np.concatenate([x.R.reshape(-1, 9), x.p, x.v, x.Omega], axis=-1)


def unflatten(y: np.ndarray) -> State:
    """The inverse of :func:`flatten`."""
    y = np.atleast_2d(y)
    return State(y[:, :9].reshape(-1, 3, 3), y[:, 9:12], y[:, 12:15], y[:, 15:18])
