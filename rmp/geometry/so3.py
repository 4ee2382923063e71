"""SO(3) basics, batched over leading axes: hat, vee, exp, log and dexp^{-1} (numpy or jax)."""

from __future__ import annotations

from rmp.geometry.arrays import namespace, transpose


def hat(w):
    """hat(w) y = w x y (Section IV-B): (..., 3) -> (..., 3, 3)."""
    xp = namespace(w)
    x, y, z = w[..., 0], w[..., 1], w[..., 2]
    o = xp.zeros_like(x)
    return xp.stack([xp.stack([o, -z, y], -1), xp.stack([z, o, -x], -1), xp.stack([-y, x, o], -1)], -2)


def vee(W):
    """The inverse of hat on the skew part: (..., 3, 3) -> (..., 3)."""
    return 0.5 * namespace(W).stack(
        [W[..., 2, 1] - W[..., 1, 2], W[..., 0, 2] - W[..., 2, 0], W[..., 1, 0] - W[..., 0, 1]], -1
    )


def cross(a, b):
    """a x b over the last axis."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return namespace(a, b).stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], -1)


def exp(w):
    """Exp(hat(w)) by Rodrigues' formula, with Taylor coefficients near w = 0."""
    xp = namespace(w)
    x, y, z = w[..., 0], w[..., 1], w[..., 2]
    xx, yy, zz = x * x, y * y, z * z
    t2 = xx + yy + zz
    small = t2 < 1e-8
    t = xp.sqrt(xp.where(small, 1.0, t2))
    a = xp.where(small, 1.0 - t2 / 6.0 + t2 * t2 / 120.0, xp.sin(t) / t)
    b = xp.where(small, 0.5 - t2 / 24.0 + t2 * t2 / 720.0, (1.0 - xp.cos(t)) / (t * t))
    bxy, bxz, byz = b * x * y, b * x * z, b * y * z
    ax, ay, az = a * x, a * y, a * z
    rows = (
        (1.0 - b * (yy + zz), bxy - az, bxz + ay),
        (bxy + az, 1.0 - b * (xx + zz), byz - ax),
        (bxz - ay, byz + ax, 1.0 - b * (xx + yy)),
    )
    return xp.stack([xp.stack(r, -1) for r in rows], -2)


def log(R):
    """w with Exp(hat(w)) = R, |w| < pi (accurate away from |w| = pi)."""
    xp = namespace(R)
    c = xp.clip(0.5 * (R[..., 0, 0] + R[..., 1, 1] + R[..., 2, 2] - 1.0), -1.0, 1.0)
    t = xp.arccos(c)
    small = t < 1e-4
    factor = xp.where(small, 0.5 + t * t / 12.0, 0.5 * t / xp.sin(xp.where(small, 1.0, t)))
    return factor[..., None] * vee(R - transpose(R))


def dexpinv(theta, w):
    """theta' for R = R0 Exp(theta) and R^T R' = hat(w): w + theta x w / 2 + theta x (theta x w) / 12.

    Truncated after the terms a 4th-order Runge-Kutta-Munthe-Kaas method needs.
    """
    tw = cross(theta, w)
    return w + 0.5 * tw + cross(theta, tw) / 12.0
