"""The array namespace of an input (numpy or jax.numpy) and the few products every layer uses.

The mathematics of rmp is written once against ``namespace(...)`` of its inputs: no in-place
writes, no branches on array values. numpy arrays, complex steps and :class:`rmp.geometry.jets.Jet`
get numpy; jax arrays and tracers get jax.numpy, in float64 (:func:`jax_numpy`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import io
import os
import pickle
import sys
from pathlib import Path

import numpy as np

CACHE_ENV = "RMP_JAX_CACHE"  # the persistent compilation cache's folder ("" turns it off)


def is_jax(a) -> bool:
    """True for a jax array or tracer (without importing jax)."""
    jax = sys.modules.get("jax")
    return jax is not None and isinstance(a, jax.Array)


def namespace(*arrays):
    """jax.numpy if any argument is a jax array or tracer, else numpy."""
    return sys.modules["jax.numpy"] if any(is_jax(a) for a in arrays) else np


def cache_folder() -> Path | None:
    """Where compiled flights are kept: $RMP_JAX_CACHE, else the user's cache folder."""
    value = os.environ.get(CACHE_ENV)
    if value is not None:
        return Path(value).expanduser() if value else None
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "rmp" / "jax"


_SET_UP: list = []
_COMPILING = {"seconds": 0.0}
_COMPILE_EVENTS = (
    "/jax/core/compile/jaxpr_trace_duration",
    "/jax/core/compile/jaxpr_to_mlir_module_duration",
    "/jax/core/compile/backend_compile_duration",
)


def _compile_listener(event: str, duration: float, **_) -> None:
    if event in _COMPILE_EVENTS:
        _COMPILING["seconds"] += duration


def compile_seconds() -> float:
    """Seconds this process has spent tracing, lowering and compiling (or loading) jax programs."""
    return _COMPILING["seconds"]


def jax_numpy():
    """jax.numpy with float64 on and the persistent compilation cache set up (once). Both are
    jax's process-wide settings (the API section of the README says so): rmp computes in
    float64, and it sets the cache folder only where the process has not chosen one."""
    import jax

    if not _SET_UP:
        jax.config.update("jax_enable_x64", True)
        folder = cache_folder()
        if folder is not None and not jax.config.jax_compilation_cache_dir:
            jax.config.update("jax_compilation_cache_dir", str(folder))
            jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.0)
            jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
        jax.monitoring.register_event_duration_secs_listener(_compile_listener)
        _SET_UP.append(True)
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


class _Pickler(pickle.Pickler):
    def reducer_override(self, obj):
        if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
            return type(obj), tuple(getattr(obj, f.name) for f in dataclasses.fields(obj))
        if callable(obj) and "<" in getattr(obj, "__qualname__", ""):  # a lambda or a local: by identity
            return id, (id(obj),)
        return NotImplemented


def content_key(obj) -> str:
    """A digest of ``obj``'s content (dataclasses by their fields, module-level functions and
    classes by name, lambdas and local ones by identity): equal for equal configurations, so
    compiled functions can be shared between equal objects."""
    buffer = io.BytesIO()
    _Pickler(buffer, protocol=5).dump(obj)
    return hashlib.sha256(buffer.getvalue()).hexdigest()
