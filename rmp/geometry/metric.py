"""The reward metric g_mu of Section III, its Levi-Civita difference tensor, and checks.

Pure array functions on R^n (numpy or jax); nothing here knows about rigid bodies. Leading
axes of every argument are batch axes and broadcast against each other.
"""

from __future__ import annotations

from typing import Callable, Literal

import numpy as np

from rmp.geometry.arrays import dot, matvec, namespace, transpose

Form = Literal["exact", "as_printed"]
TENSORS: tuple[str, ...] = ("exact", "as_printed")


def _check_vectors(n: int, **arrays) -> None:
    first, a = next(iter(arrays.items()))
    if a.ndim < 1 or n < 1:
        shapes = ", ".join(f"{k}{v.shape}" for k, v in arrays.items())
        raise ValueError(f"{first} must have shape (..., n) with n >= 1; got {shapes}")
    for name, a in arrays.items():
        if a.ndim < 1 or a.shape[-1] != n:
            shapes = ", ".join(f"{k}{v.shape}" for k, v in arrays.items())
            raise ValueError(f"{name} must have shape (..., {n}); got {shapes}")


def _check_matrix(name: str, a, n: int) -> None:
    if a.ndim < 2 or a.shape[-2:] != (n, n):
        raise ValueError(f"{name} must have shape (..., {n}, {n}); got {name}{a.shape}")


def _arrays(*arrays):
    xp = namespace(*arrays)
    return xp, [xp.asarray(a) + 0.0 for a in arrays]  # floats, complex steps kept


def sharp(g, mu):
    """mu^# = g^{-1} mu (Section II, musical isomorphism)."""
    xp, (g, mu) = _arrays(g, mu)
    _check_matrix("g", g, mu.shape[-1])
    gb, mub = xp.broadcast_arrays(g, mu[..., None])
    return xp.linalg.solve(gb, mub)[..., 0]


def norm(g, v):
    """||v||_g = sqrt(g(v, v))."""
    xp, (g, v) = _arrays(g, v)
    _check_matrix("g", g, v.shape[-1])
    return xp.sqrt(dot(v, matvec(g, v)))


def reward_metric(g, mu):
    """g_mu = g - mu (x) mu / (1 + ||mu^#||_g^2)  (Section III, Sherman-Morrison).

    Parameters
    ----------
    g : array (..., n, n)
        A Riemannian metric: symmetric positive definite.
    mu : array (..., n)
        The reward covector's components.

    Returns
    -------
    array (..., n, n)
        g_mu, in the array namespace of the inputs.
    """
    xp, (g, mu) = _arrays(g, mu)
    lam = 1.0 + dot(mu, sharp(g, mu))
    return g - mu[..., :, None] * mu[..., None, :] / lam[..., None, None]


def reward_cometric(g, mu):
    """g_mu^* = g^* + mu^# (x) mu^#, the penalty cometric dual to g_mu (Section III)."""
    xp, (g, mu) = _arrays(g, mu)
    m = sharp(g, mu)
    return xp.linalg.inv(g) + m[..., :, None] * m[..., None, :]


def F_lambda(X, dX, lam: float):
    """F_lambda = lam^2 X X' / (1 + lam^2 X^2), Remark rm:preconditioner-gains-linearization.

    Parameters
    ----------
    X, dX : array
        A scalar field X on the line and its derivative X'.
    lam : float
        λ of μ = λX.

    Returns
    -------
    array
        F_lambda, elementwise.
    """
    return lam**2 * X * dX / (1.0 + lam**2 * X**2)


def F_lambda_prime(X, dX, ddX, lam: float):
    """F_lambda' = lam^2 ((X'^2 + X X'') (1 + lam^2 X^2) - 2 lam^2 X^2 X'^2) / (1 + lam^2 X^2)^2,
    the derivative of F_lambda (Remark rm:preconditioner-gains-linearization).

    Parameters
    ----------
    X, dX, ddX : array
        A scalar field X on the line and its first two derivatives.
    lam : float
        λ of μ = λX.

    Returns
    -------
    array
        F_lambda', elementwise.
    """
    q = 1.0 + lam**2 * X**2
    return lam**2 * ((dX**2 + X * ddX) * q - 2 * lam**2 * X**2 * dX**2) / q**2


def difference_tensor(mu, dmu, x, y, form: Form | np.ndarray = "exact"):
    """T_x y of Lemma lemma:new-levi-civita for Euclidean g on R^n: tilde-nabla = nabla + T.

    Parameters
    ----------
    mu : array (..., n)
        The components of mu = mu^# (g Euclidean).
    dmu : array (..., n, n)
        Its derivatives, ``dmu[..., i, j] = d mu_i / d x_j``.
    x, y : array (..., n)
        The vectors.
    form : str or bool array (...)
        ``"exact"``: the corrected Lemma (docs/erratum.md); ``"as_printed"``: eq.
        levi-civita-connection as the paper prints it; a boolean array chooses per run, True
        for the printed form (the jax engine flies both forms in one program).

    Returns
    -------
    array (..., n)
        T_x y, in the array namespace of the inputs.
    """
    per_run = not isinstance(form, str)
    if per_run and np.dtype(getattr(form, "dtype", object)) != np.bool_:
        raise ValueError(f"form per run must be a boolean array (True: as printed); got {form!r}")
    if not per_run and form not in TENSORS:
        raise ValueError(f"form must be one of {', '.join(TENSORS)}; got {form!r}")
    xp = namespace(mu, dmu, x, y)
    mu, dmu, x, y = (xp.asarray(a) for a in (mu, dmu, x, y))
    n = mu.shape[-1] if mu.ndim else 0
    _check_vectors(n, mu=mu, x=x, y=y)
    _check_matrix("dmu", dmu, n)

    m = mu
    m2 = dot(m, m)[..., None]
    Lam = 1.0 + m2
    mx, my = dot(m, x)[..., None], dot(m, y)[..., None]
    Jx, Jy, Jm = matvec(dmu, x), matvec(dmu, y), matvec(dmu, m)
    W = dmu - transpose(dmu)  # d mu(a, b) = b^T W a

    def dmu_form(a, b):
        return dot(b, matvec(W, a))[..., None]

    mu_perp = mx * my / Lam * m - 0.5 * my * x - 0.5 * mx * y
    first = (dot(my * Jx + mx * Jy, m)[..., None] / Lam - dot(Jx, y)[..., None]) * m
    d_perp = dmu_form(mu_perp, m)
    W_perp = matvec(W, mu_perp)  # d mu(mu_perp, .)^#

    def exact():
        return (
            first
            + 0.5 * dmu_form(x, y) * m
            - mx * my / Lam**2 * (Jm + dot(m, Jm)[..., None] * m)
            + (W_perp + d_perp * m) / Lam
        )

    def printed():
        inv_m2 = xp.where(m2 > 0, 1.0 / xp.where(m2 > 0, m2, 1.0), 0.0)
        mJm = dot(m, Jm)[..., None]
        return (
            first
            + (0.5 * dmu_form(x, y) - mx * my / Lam * mJm * inv_m2 + Lam * d_perp * inv_m2) * m
            - mx * my / Lam**2 * (Jm - mJm * inv_m2 * m)
            + W_perp / Lam
            - d_perp * inv_m2 * m
        )

    if per_run:
        return xp.where(xp.asarray(form)[..., None], printed(), exact())
    return exact() if form == "exact" else printed()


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

    Parameters
    ----------
    metric : callable
        Points (..., n) -> metrics (..., n, n).
    p, x, y : array (..., n)
        The point and the vectors.
    method : {"complex", "central"}
        The derivative: a complex step or 8th-order central differences.
    h : float, optional
        The step (a default per method).

    Returns
    -------
    numpy.ndarray (..., n)
        Gamma(x, y) at p.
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
