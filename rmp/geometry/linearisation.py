"""Frozen-time linearisation of the translational error dynamics under each law.

The 3-D generalisation of Remark rm:preconditioner-gains-linearization: with the attitude
loop ideal (p'' = nu), the error e = p - p_d obeys e'' = -K e - D e' to first order about
e = 0, with K, D frozen at each point of the reference. Euclidean: K = k_q I, D = k_v I.
Pure array functions on R^n (as :mod:`rmp.geometry`); nothing here knows about rigid bodies.
"""

from __future__ import annotations

from typing import Literal, NamedTuple

import numpy as np

from rmp.geometry.metric import Form, difference_tensor

DiagnosedLaw = Literal["euclidean", "section5", "full"]
DIAGNOSED_LAWS: tuple[str, ...] = ("euclidean", "section5", "full")
_STEP = 1e-30


def added_stiffness_damping(law: DiagnosedLaw, mu, dmu, ddmu, v_d, tensor: Form = "exact"):
    """(dK, dD), the stiffness and damping (..., n, n) the preconditioner adds to k_q I, k_v I.

    ``section5`` (nu = u_f - T_{p'} e_v): dK = 0, dD = [T_{v_d} e_j]_j.
    ``full`` (eq. preconditioned-control-rewrite): dK = [d_k T(v_d, v_d)]_k (through mu(p),
    by a complex step, ddmu[..., i, j, k] = d_k d_j mu_i), dD = [T(v_d, e_j) + T(e_j, v_d)]_j.
    In 1-D, T(v, v) = -F_lambda v^2, so ``full`` gives dK = -F_lambda' v_d^2, dD = -2 F_lambda v_d.
    """
    mu, dmu, ddmu, v_d = (np.asarray(a, dtype=float) for a in (mu, dmu, ddmu, v_d))
    n = mu.shape[-1]
    shape = np.broadcast_shapes(mu.shape, v_d.shape)[:-1] + (n, n)
    if law == "euclidean":
        return np.zeros(shape), np.zeros(shape)
    eye = np.eye(n)
    basis = eye.reshape((n,) + (1,) * (len(shape) - 2) + (n,))  # e_j on a leading axis
    first = difference_tensor(mu, dmu, v_d, basis, form=tensor)  # (j, ..., i): T(v_d, e_j)
    if law == "section5":
        return np.zeros(shape), np.moveaxis(first, 0, -1)
    second = difference_tensor(mu, dmu, basis, v_d, form=tensor)
    mu_c = mu + 1j * _STEP * np.moveaxis(dmu, -1, 0)  # (k, ..., i): mu(p + i h e_k)
    dmu_c = dmu + 1j * _STEP * np.moveaxis(ddmu, -1, 0)
    dK = difference_tensor(mu_c, dmu_c, v_d, v_d, form=tensor).imag / _STEP
    return np.moveaxis(dK, 0, -1), np.moveaxis(first + second, 0, -1)


def error_matrix(K: np.ndarray, D: np.ndarray) -> np.ndarray:
    """A = [[0, I], [-K, -D]] (..., 2n, 2n), the matrix of (e, e')' = A (e, e')."""
    n = K.shape[-1]
    A = np.zeros(K.shape[:-2] + (2 * n, 2 * n))
    A[..., :n, n:] = np.eye(n)
    A[..., n:, :n] = -K
    A[..., n:, n:] = -D
    return A


def eigenvalues(A: np.ndarray) -> np.ndarray:
    """The eigenvalues of A, sorted by real part (largest first), then imaginary part."""
    w = np.linalg.eigvals(A)
    order = np.lexsort((-w.imag, -w.real), axis=-1)
    return np.take_along_axis(w, order, -1)


class FrozenSpectrum(NamedTuple):
    """The frozen-time error matrix's eigenvalues and the added stiffness dK and damping dD."""

    eigenvalues: np.ndarray
    dK: np.ndarray
    dD: np.ndarray


def frozen_spectrum(
    law: DiagnosedLaw, lam, X, DX, H, v_d, kq: float, kv: float, tensor: Form = "exact"
) -> FrozenSpectrum:
    """(eigenvalues, dK, dD) of the frozen-time error matrix with K = k_q I + dK, D = k_v I + dD
    for mu = lam X along the reference (Remark rm:preconditioner-gains-linearization)."""
    dK, dD = added_stiffness_damping(law, lam * X, lam * DX, lam * H, v_d, tensor)
    eye = np.eye(dK.shape[-1])
    return FrozenSpectrum(eigenvalues(error_matrix(kq * eye + dK, kv * eye + dD)), dK, dD)


def tangential(M: np.ndarray, v: np.ndarray) -> np.ndarray:
    """t^T M t with t = v/|v| (0 where v = 0): M's part along the direction of motion."""
    speed = np.linalg.norm(v, axis=-1, keepdims=True)
    t = np.divide(v, speed, out=np.zeros_like(v), where=speed > 0)
    return np.einsum("...i,...ij,...j->...", t, M, t)


def symmetric_range(M: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(least, largest) eigenvalue of the symmetric part of M."""
    w = np.linalg.eigvalsh(0.5 * (M + np.swapaxes(M, -1, -2)))
    return w[..., 0], w[..., -1]
