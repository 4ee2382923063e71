"""The array namespace of an input (numpy or jax.numpy) and the few products every layer uses.

The mathematics of rmp is written once against ``namespace(...)`` of its inputs: no in-place
writes, no branches on array values. numpy arrays, complex steps and :class:`rmp.geometry.jets.Jet`
get numpy; jax arrays and tracers get jax.numpy, in float64 (:func:`jax_numpy`).
"""

from __future__ import annotations

import sys

import numpy as np


def is_jax(a) -> bool:
    """True for a jax array or tracer (without importing jax)."""
    jax = sys.modules.get("jax")
    return jax is not None and isinstance(a, jax.Array)


def namespace(*arrays):
    """jax.numpy if any argument is a jax array or tracer, else numpy."""
    return sys.modules["jax.numpy"] if any(is_jax(a) for a in arrays) else np


def jax_numpy():
    """jax.numpy, with jax's process-wide settings made (once, rmp.runtime): float64 and the
    persistent compilation cache."""
    import jax

    from rmp.runtime import set_up_jax

    set_up_jax()
    return jax.numpy


def dot(a, b):
    """a . b over the last axis."""
    return (a * b).sum(axis=-1)


def matvec(A, v):
    """A v for matrices (..., n, m) and vectors (..., m). Under jax as sums over broadcast axes
    (small products fuse into few kernels); numpy's own product otherwise (fewer calls)."""
    if namespace(A, v) is np:
        return np.einsum("...ij,...j->...i", A, v)
    return (A * v[..., None, :]).sum(axis=-1)


def tmatvec(A, v):
    """A^T v."""
    return matvec(transpose(A), v)


def matmul(A, B):
    """A B for matrices (..., n, n), as :func:`matvec` does its product."""
    if namespace(A, B) is np:
        return A @ B
    return (A[..., :, :, None] * B[..., None, :, :]).sum(axis=-2)


def transpose(A):
    """A^T over the last two axes."""
    return namespace(A).swapaxes(A, -1, -2)
