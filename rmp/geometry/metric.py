"""The reward metric g_mu of Section III, its Levi-Civita difference tensor, and checks.

Pure array functions on R^n; nothing here knows about rigid bodies. Leading axes of
every argument are batch axes and broadcast against each other.
"""

from __future__ import annotations

from typing import Callable, Literal

import numpy as np

Form = Literal["exact", "as_printed"]
FORMS: tuple[str, ...] = ("exact", "as_printed")


def _check_vectors(n: int, **arrays: np.ndarray) -> None:
    first, a = next(iter(arrays.items()))
    if a.ndim < 1 or n < 1:
        shapes = ", ".join(f"{k}{v.shape}" for k, v in arrays.items())
        raise ValueError(f"{first} must have shape (..., n) with n >= 1; got {shapes}")
    for name, a in arrays.items():
        if a.ndim < 1 or a.shape[-1] != n:
            shapes = ", ".join(f"{k}{v.shape}" for k, v in arrays.items())
            raise ValueError(f"{name} must have shape (..., {n}); got {shapes}")


def _check_matrix(name: str, a: np.ndarray, n: int) -> None:
    if a.ndim < 2 or a.shape[-2:] != (n, n):
        raise ValueError(f"{name} must have shape (..., {n}, {n}); got {name}{a.shape}")


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.einsum("...i,...i->...", a, b)


def _matvec(a: np.ndarray, v: np.ndarray) -> np.ndarray:
    return np.einsum("...ij,...j->...i", a, v)


def sharp(g: np.ndarray, mu: np.ndarray) -> np.ndarray:
    """mu^# = g^{-1} mu (Section II, musical isomorphism)."""
    g, mu = np.asarray(g, dtype=float), np.asarray(mu)
    _check_matrix("g", g, mu.shape[-1])
    gb, mub = np.broadcast_arrays(g, mu[..., None])
    return np.linalg.solve(gb, mub)[..., 0]


def norm(g: np.ndarray, v: np.ndarray) -> np.ndarray:
    """||v||_g = sqrt(g(v, v))."""
    g, v = np.asarray(g), np.asarray(v)
    _check_matrix("g", g, v.shape[-1])
    return np.sqrt(_dot(v, _matvec(g, v)))


def reward_metric(g: np.ndarray, mu: np.ndarray) -> np.ndarray:
    """g_mu = g - mu (x) mu / (1 + ||mu^#||_g^2)  (Section III, Sherman-Morrison)."""
    g, mu = np.asarray(g, dtype=float), np.asarray(mu)
    lam = 1.0 + _dot(mu, sharp(g, mu))
    return g - mu[..., :, None] * mu[..., None, :] / lam[..., None, None]


def reward_cometric(g: np.ndarray, mu: np.ndarray) -> np.ndarray:
    """g_mu^* = g^* + mu^# (x) mu^#, the penalty cometric dual to g_mu (Section III)."""
    g, mu = np.asarray(g, dtype=float), np.asarray(mu)
    m = sharp(g, mu)
    return np.linalg.inv(g) + m[..., :, None] * m[..., None, :]


def F_lambda(X: np.ndarray, dX: np.ndarray, lam: float) -> np.ndarray:
    """F_lambda = lam^2 X X' / (1 + lam^2 X^2), Remark rm:preconditioner-gains-linearization."""
    X, dX = np.asarray(X), np.asarray(dX)
    return lam**2 * X * dX / (1.0 + lam**2 * X**2)


def F_lambda_prime(X: np.ndarray, dX: np.ndarray, ddX: np.ndarray, lam: float) -> np.ndarray:
    """F_lambda' = lam^2 ((X'^2 + X X'') (1 + lam^2 X^2) - 2 lam^2 X^2 X'^2) / (1 + lam^2 X^2)^2,
    the derivative of F_lambda (Remark rm:preconditioner-gains-linearization)."""
    X, dX, ddX = np.asarray(X), np.asarray(dX), np.asarray(ddX)
    q = 1.0 + lam**2 * X**2
    return lam**2 * ((dX**2 + X * ddX) * q - 2 * lam**2 * X**2 * dX**2) / q**2


def difference_tensor(
    mu: np.ndarray, dmu: np.ndarray, x: np.ndarray, y: np.ndarray, form: Form = "exact"
) -> np.ndarray:
    """T_x y of Lemma lemma:new-levi-civita for Euclidean g on R^n: tilde-nabla = nabla + T.

    mu (..., n) are the components of mu = mu^#; dmu[..., i, j] = d mu_i / d x_j;
    x, y (..., n). ``form="exact"`` is the corrected Lemma (docs/erratum.md);
    ``form="as_printed"`` is eq. levi-civita-connection exactly as the paper prints it.
    """
    if form not in FORMS:
        raise ValueError(f"form must be one of {', '.join(FORMS)}; got {form!r}")
    mu, dmu, x, y = (np.asarray(a) for a in (mu, dmu, x, y))
    n = mu.shape[-1] if mu.ndim else 0
    _check_vectors(n, mu=mu, x=x, y=y)
    _check_matrix("dmu", dmu, n)

    m = mu
    Lam = (1.0 + _dot(m, m))[..., None]
    mx, my = _dot(m, x)[..., None], _dot(m, y)[..., None]
    Jx, Jy, Jm = _matvec(dmu, x), _matvec(dmu, y), _matvec(dmu, m)
    W = dmu - np.swapaxes(dmu, -1, -2)  # d mu(a, b) = b^T W a

    def dmu_form(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return _dot(b, _matvec(W, a))[..., None]

    mu_perp = mx * my / Lam * m - 0.5 * my * x - 0.5 * mx * y
    first = (_dot(my * Jx + mx * Jy, m)[..., None] / Lam - _dot(Jx, y)[..., None]) * m
    d_perp = dmu_form(mu_perp, m)
    W_perp = _matvec(W, mu_perp)  # d mu(mu_perp, .)^#
    if form == "exact":
        return (
            first
            + 0.5 * dmu_form(x, y) * m
            - mx * my / Lam**2 * (Jm + _dot(m, Jm)[..., None] * m)
            + (W_perp + d_perp * m) / Lam
        )
    m2 = _dot(m, m)[..., None]
    inv_m2 = np.divide(1.0, m2, out=np.zeros_like(m2), where=m2 > 0)
    mJm = _dot(m, Jm)[..., None]
    return (
        first
        + (0.5 * dmu_form(x, y) - mx * my / Lam * mJm * inv_m2 + Lam * d_perp * inv_m2) * m
        - mx * my / Lam**2 * (Jm - mJm * inv_m2 * m)
        + W_perp / Lam
        - d_perp * inv_m2 * m
    )


def christoffel_difference(
    metric: Callable[[np.ndarray], np.ndarray],
    p: np.ndarray,
    x: np.ndarray,
    y: np.ndarray,
    method: Literal["complex", "central"] = "complex",
    h: float | None = None,
) -> np.ndarray:
    """Gamma^k_ij x^i y^j with Gamma^k_ij = 1/2 g^kl (d_i g_jl + d_j g_il - d_l g_ij).

    The connection of ``metric`` relative to the flat one of the coordinates, from
    numerical derivatives of the metric: a complex step (``metric`` must accept complex
    points and be real-analytic) or 8th-order central differences. The independent check
    of :func:`difference_tensor`.
    """
    p, x, y = (np.asarray(a, dtype=float) for a in (p, x, y))
    n = p.shape[-1]
    _check_vectors(n, p=p, x=x, y=y)
    G = np.asarray(metric(p))
    _check_matrix("metric(p)", G, n)
    eye = np.eye(n)
    dG = np.empty(G.shape[:-2] + (n, n, n))  # dG[..., l, i, j] = d_l g_ij
    if method == "complex":
        step = h or 1e-30
        for l in range(n):
            dG[..., l, :, :] = np.imag(metric(p + 1j * step * eye[l])) / step
    elif method == "central":
        step = h or 1e-2
        coef = (4 / 5, -1 / 5, 4 / 105, -1 / 280)
        for l in range(n):
            dG[..., l, :, :] = (
                sum(
                    c * (metric(p + k * step * eye[l]) - metric(p - k * step * eye[l]))
                    for k, c in enumerate(coef, start=1)
                )
                / step
            )
    else:
        raise ValueError(f"method must be one of complex, central; got {method!r}")
    w = (
        np.einsum("...ijl,...i,...j->...l", dG, x, y)
        + np.einsum("...jil,...i,...j->...l", dG, x, y)
        - np.einsum("...lij,...i,...j->...l", dG, x, y)
    )
    return 0.5 * np.linalg.solve(G, w[..., None])[..., 0]
