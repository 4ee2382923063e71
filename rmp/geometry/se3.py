"""The left-invariant metric <(Omega, v), (Omega, v)> = Omega^T J Omega + v^T v on SE(3), its
Levi-Civita connection and the difference tensor of its reward metric (Lemma 1, corrected
form), in the left-invariant frame E of body velocities (Omega, v): R' = R hat(Omega), p' = R v.

Vectors and covectors are 6-component arrays in E (rotation first); the inertia J is the
diagonal (3,). Pure array functions (numpy or jax), batched over leading axes.
"""

from __future__ import annotations

from rmp.geometry.arrays import namespace
from rmp.geometry.metric import Form, difference_tensor
from rmp.geometry.so3 import cross


def metric(J):
    """G = diag(J, 1, 1, 1) (6, 6): the kinetic metric of a unit-mass body (Section IV-B)."""
    xp = namespace(J)
    return xp.diag(xp.concatenate([xp.asarray(J, dtype=float), xp.ones(3)]))


def connection(J, xi, eta):
    """nabla_xi eta of left-invariant fields (Koszul): (1/2 (W1 x W2 + J^-1 (W1 x J W2 + W2 x J W1)),
    W1 x v2), the product of SO(3)'s connection for J and the flat one of R^3 in body axes."""
    xp = namespace(xi, eta)
    w1, v2, w2 = xi[..., :3], eta[..., 3:], eta[..., :3]
    rot = 0.5 * (cross(w1, w2) + (cross(w1, J * w2) + cross(w2, J * w1)) / J)
    return xp.concatenate([rot, cross(w1, v2)], -1)


def covariant_form_derivative(J, mu, dmu):
    """D[..., a, b] = (nabla_{E_b} mu)(E_a) = E_b(mu_a) - mu(nabla_{E_b} E_a), for the covector mu
    (..., 6) and its frame derivatives dmu[..., a, b] = E_b(mu_a)."""
    xp = namespace(mu, dmu)
    eye = xp.eye(6)
    gamma = connection(J, eye[:, None, :], eye[None, :, :])  # [b, a] = nabla_{E_b} E_a
    return dmu - xp.einsum("...c,bac->...ab", mu, gamma)


def reward_difference_tensor(J, mu, dmu, x, y, form: Form = "exact"):
    """T_x y of g_mu = G - mu (x) mu / (1 + |mu^#|^2) against G on SE(3), in E: Lemma 1 in the
    G-orthonormal frame E_a / sqrt(G_aa), with nabla mu there (docs/se3.md)."""
    xp = namespace(mu, dmu, x, y)
    s = 1.0 / xp.sqrt(xp.concatenate([xp.asarray(J, dtype=float), xp.ones(3)]))  # E_a = e_a / s_a
    D = covariant_form_derivative(J, mu, dmu)
    hat_T = difference_tensor(mu * s, D * s[:, None] * s[None, :], x / s, y / s, form=form)
    return hat_T * s
