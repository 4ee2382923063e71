"""The left-invariant metric <(Omega, v), (Omega, v)> = Omega^T J Omega + v^T v on SE(3), its
Levi-Civita connection and the difference tensor of its reward metric (Lemma 1, corrected
form), in the left-invariant frame E of body velocities (Omega, v): R' = R hat(Omega), p' = R v.

Vectors and covectors are 6-component arrays in E (rotation first); the inertia J is the
diagonal (3,). Pure array functions (numpy or jax), batched over leading axes.
"""

from __future__ import annotations

from rmp.geometry.arrays import dot, matmul, matvec, namespace, tmatvec, transpose
from rmp.geometry.metric import Form, difference_tensor
from rmp.geometry.so3 import cross, hat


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
    J = xp.asarray(J, dtype=float)[..., None, None, :]
    gamma = connection(J, eye[:, None, :], eye[None, :, :])  # [..., b, a] = nabla_{E_b} E_a
    return dmu - xp.einsum("...c,...bac->...ab", mu, gamma)


def reward_difference_tensor(J, mu, dmu, x, y, form: Form = "exact"):
    """T_x y of g_mu = G - mu (x) mu / (1 + |mu^#|^2) against G on SE(3), in E: Lemma 1 in the
    G-orthonormal frame E_a / sqrt(G_aa), with nabla mu there (docs/se3.md)."""
    xp = namespace(mu, dmu, x, y)
    s = 1.0 / xp.sqrt(_diagonal(xp, J, mu.shape[:-1]))  # E_a = e_a / s_a
    D = covariant_form_derivative(J, mu, dmu)
    hat_T = difference_tensor(mu * s, D * s[..., :, None] * s[..., None, :], x / s, y / s, form=form)
    return hat_T * s


def _diagonal(xp, J, batch):
    """G's diagonal (J, 1, 1, 1), broadcast over ``batch``."""
    J = xp.asarray(J, dtype=float) * xp.ones(batch + (3,))
    return xp.concatenate([J, xp.ones(J.shape)], -1)


def heading_field(X, DX, R, rotation: float):
    """A roto-translational field on SE(3) from a field X on R^3, in the body frame, and its frame
    derivatives dX6[..., a, b] = E_b(X6^a): the translation R^T X(p) (the body flies X), the
    rotation ``rotation`` e1 x R^T d(p), which turns b1 = R e1 toward d, the horizontal
    direction of X (docs/se3.md). X, DX at p (..., 3), (..., 3, 3); R (..., 3, 3)."""
    xp = namespace(X, DX, R)
    Rt = transpose(R)
    v = tmatvec(R, X)
    horizontal = X * xp.asarray([1.0, 1.0, 0.0])
    n = xp.maximum(xp.sqrt(dot(horizontal, horizontal)), 1e-12)[..., None]
    d = horizontal / n
    flat = DX * xp.asarray([1.0, 1.0, 0.0])[:, None]  # the horizontal rows of DX
    Dd = (flat - d[..., :, None] * matvec(transpose(flat), d)[..., None, :]) / n[..., None]
    u = tmatvec(R, d)
    b1 = xp.broadcast_to(xp.asarray([1.0, 0.0, 0.0]), u.shape)
    e1, w = hat(b1), rotation * cross(b1, u)
    top = xp.concatenate(
        [rotation * matmul(e1, hat(u)), rotation * matmul(e1, matmul(Rt, matmul(Dd, R)))], -1
    )
    bottom = xp.concatenate([hat(v), matmul(Rt, matmul(DX, R))], -1)
    return xp.concatenate([w, v], -1), xp.concatenate([top, bottom], -2)


def covector(J, lam, X6, dX6):
    """(mu, dmu) = lam (G X6, G dX6): mu = lam X^flat and its frame derivatives."""
    xp = namespace(X6, dX6)
    g = _diagonal(xp, J, X6.shape[:-1])
    lam = xp.asarray(lam, dtype=float)
    lam = lam[..., None] if lam.ndim else lam
    return lam * g * X6, lam[..., None] * g[..., :, None] * dX6
