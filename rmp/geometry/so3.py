"""SO(3) basics, batched over leading axes: hat, vee, exp, log and dexp^{-1}."""

from __future__ import annotations

import numpy as np


def hat(w: np.ndarray) -> np.ndarray:
    """hat(w) y = w x y (Section IV-B): (..., 3) -> (..., 3, 3)."""
    w = np.asarray(w)
    W = np.zeros(w.shape + (3,), dtype=w.dtype)
    W[..., 0, 1], W[..., 0, 2], W[..., 1, 2] = -w[..., 2], w[..., 1], -w[..., 0]
    W[..., 1, 0], W[..., 2, 0], W[..., 2, 1] = w[..., 2], -w[..., 1], w[..., 0]
    return W


def vee(W: np.ndarray) -> np.ndarray:
    """The inverse of hat on the skew part: (..., 3, 3) -> (..., 3)."""
    return 0.5 * np.stack(
        [W[..., 2, 1] - W[..., 1, 2], W[..., 0, 2] - W[..., 2, 0], W[..., 1, 0] - W[..., 0, 1]], -1
    )


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a x b over the last axis (faster than np.cross on small batches)."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out = np.empty(np.broadcast_shapes(a.shape, b.shape), dtype=np.result_type(a, b))
    out[..., 0] = a1 * b2 - a2 * b1
    out[..., 1] = a2 * b0 - a0 * b2
    out[..., 2] = a0 * b1 - a1 * b0
    return out


def exp(w: np.ndarray) -> np.ndarray:
    """Exp(hat(w)) by Rodrigues' formula, with Taylor coefficients near w = 0."""
    w = np.asarray(w, dtype=float)
    x, y, z = w[..., 0], w[..., 1], w[..., 2]
    xx, yy, zz = x * x, y * y, z * z
    t2 = xx + yy + zz
    small = t2 < 1e-8
    t = np.sqrt(np.where(small, 1.0, t2))
    a = np.where(small, 1.0 - t2 / 6.0 + t2 * t2 / 120.0, np.sin(t) / t)
    b = np.where(small, 0.5 - t2 / 24.0 + t2 * t2 / 720.0, (1.0 - np.cos(t)) / (t * t))
    bxy, bxz, byz = b * x * y, b * x * z, b * y * z
    ax, ay, az = a * x, a * y, a * z
    R = np.empty(w.shape + (3,))
    R[..., 0, 0], R[..., 0, 1], R[..., 0, 2] = 1.0 - b * (yy + zz), bxy - az, bxz + ay
    R[..., 1, 0], R[..., 1, 1], R[..., 1, 2] = bxy + az, 1.0 - b * (xx + zz), byz - ax
    R[..., 2, 0], R[..., 2, 1], R[..., 2, 2] = bxz - ay, byz + ax, 1.0 - b * (xx + yy)
    return R


def log(R: np.ndarray) -> np.ndarray:
    """w with Exp(hat(w)) = R, |w| < pi (accurate away from |w| = pi)."""
    R = np.asarray(R, dtype=float)
    c = np.clip(0.5 * (np.trace(R, axis1=-2, axis2=-1) - 1.0), -1.0, 1.0)
    t = np.arccos(c)
    s = np.sin(t)
    small = t < 1e-4
    factor = np.where(small, 0.5 + t * t / 12.0, 0.5 * t / np.where(small, 1.0, s))
    return factor[..., None] * vee(R - np.swapaxes(R, -1, -2))


def dexpinv(theta: np.ndarray, w: np.ndarray) -> np.ndarray:
    """theta' for R = R0 Exp(theta) and R^T R' = hat(w): w + theta x w / 2 + theta x (theta x w) / 12.

    Truncated after the terms a 4th-order Runge-Kutta-Munthe-Kaas method needs.
    """
    tw = cross(theta, w)
    return w + 0.5 * tw + cross(theta, tw) / 12.0
