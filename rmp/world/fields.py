"""Vector fields on R^3 and their exact derivatives: the maze field X of Section V-A.

A field is written once, as :meth:`SmoothField.components` on the coordinates, with the
array namespace of its input (:func:`rmp.geometry.arrays.namespace`). On numpy input it
gives the exact Jacobian by complex step and the Taylor coefficients of its integral curves
by jets (:mod:`rmp.geometry.jets`; arithmetic and exp, sin, cos, tanh, sqrt only); on jax
input both come from automatic differentiation (``jax.jacfwd``, nested ``jax.jvp``), and any
jax.numpy function may be used. The reference's velocity, acceleration, jerk and snap follow.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any, Callable, Literal, NamedTuple

import numpy as np

from rmp.geometry.arrays import is_jax, namespace
from rmp.geometry.jets import Jet
from rmp.world.maze import Maze

_COMPLEX_STEP = 1e-30


class Hessian(NamedTuple):
    """X, its Jacobian DX and D2X[..., i, j, k] = d^2 X_i / dx_j dx_k at points."""

    X: Any
    DX: Any
    D2X: Any


class SmoothField:
    """A real-analytic vector field X on R^3; ``depends_on``: the coordinates it varies with."""

    depends_on: tuple[int, ...] = (0, 1, 2)

    def components(self, x, y, z):
        """(X_x, X_y, X_z) at coordinates of any numeric kind: float, complex or Jet."""
        raise NotImplementedError

    def __call__(self, p):
        """X(p) for points p (..., 3)."""
        xp = namespace(p)
        p = xp.asarray(p, dtype=float)
        return xp.stack(xp.broadcast_arrays(*self.components(p[..., 0], p[..., 1], p[..., 2])), -1)

    def with_jacobian(self, p):
        """(X(p), DX(p)) with DX[..., i, j] = dX_i/dx_j: exact by complex step, or by jax.jacfwd."""
        if is_jax(p):
            return _autodiff(self, p, 1)
        p = np.asarray(p, dtype=float)
        steps = np.eye(3)[list(self.depends_on)]
        probe = p + 1j * _COMPLEX_STEP * steps.reshape((len(steps),) + (1,) * (p.ndim - 1) + (3,))
        out = np.stack(np.broadcast_arrays(*self.components(probe[..., 0], probe[..., 1], probe[..., 2])), -1)
        J = np.zeros(p.shape + (3,))
        J[..., list(self.depends_on)] = np.moveaxis(out.imag / _COMPLEX_STEP, 0, -1)
        return out[0].real, J

    def with_hessian(self, p: np.ndarray) -> Hessian:
        """(X, DX, D2X) with D2X[..., i, j, k] = d^2 X_i / dx_j dx_k: first-order jets along
        each e_j evaluated at the complex-stepped points p + i h e_k (both exact); or by jax.jacfwd."""
        if is_jax(p):
            return _autodiff(self, p, 2)
        p = np.asarray(p, dtype=float)
        X, DX = self.with_jacobian(p)
        dep = list(self.depends_on)
        H = np.zeros(p.shape + (3, 3))
        directions = np.eye(3)[dep].reshape((len(dep),) + (1,) * (p.ndim - 1) + (3,))
        for k in dep:
            probe = np.broadcast_to(p + 1j * _COMPLEX_STEP * np.eye(3)[k], directions.shape[:1] + p.shape)
            jets = [
                Jet(np.stack([probe[..., i], np.broadcast_to(directions[..., i], probe.shape[:-1])]))
                for i in range(3)
            ]
            slopes = [_coefficients(c, 2)[1] for c in self.components(*jets)]
            out = np.stack(np.broadcast_arrays(*slopes), -1)  # (j, ..., i)
            H[..., dep, k] = np.moveaxis(out.imag / _COMPLEX_STEP, 0, -1)
        return Hessian(X, DX, H)

    def flow_derivatives(self, p: np.ndarray, order: int = 4) -> np.ndarray:
        """d^k/dt^k of the integral curve through p at t = 0, k = 0..order: shape (order+1, ..., 3).

        Taylor recursion c_{k+1} = [X(c_0 + c_1 t + ... + c_k t^k)]_k / (k + 1) in jets; on jax
        input nested jvp: x^(k+1) = D(x^(k)) X, x^(1) = X.
        """
        if is_jax(p):
            return _flow_autodiff(self, p, order)
        p = np.asarray(p, dtype=float)
        coeffs = np.zeros((order + 1,) + p.shape)
        coeffs[0] = p
        for k in range(order):
            jets = [Jet(coeffs[: k + 1, ..., i]) for i in range(3)]
            x_k = [_coefficients(c, k + 1)[k] for c in self.components(*jets)]
            coeffs[k + 1] = np.stack(np.broadcast_arrays(*x_k), -1) / (k + 1)
        return Jet(coeffs).derivatives()


@dataclass(frozen=True)
class CoordinateField(SmoothField):
    """A field given as a function ``fn(x, y, z) -> (X_x, X_y, X_z)`` of the coordinates: a user's
    field, e.g. from a config's ``_target_``. Written with the namespace of its input, it runs
    under both engines; under numpy only arithmetic and exp, sin, cos, tanh, sqrt, square pass
    complex steps and jets, under jax any jax.numpy function does."""

    fn: Callable
    depends_on: tuple[int, ...] = (0, 1, 2)

    def components(self, x, y, z):
        return tuple(self.fn(x, y, z))


def _autodiff(field: SmoothField, p, order: int):
    """(X, DX) or (X, DX, D2X) at jax points p (..., 3), by jax.jacfwd per point."""
    import jax

    def point(q):
        return field(q[None])[0]

    def with_value(f):
        return lambda q: (f(q), f(q))

    flat = p.reshape(-1, 3)
    if order == 1:
        J, X = jax.vmap(jax.jacfwd(with_value(point), has_aux=True))(flat)
        return X.reshape(p.shape), J.reshape(p.shape + (3,))
    H, J = jax.vmap(jax.jacfwd(with_value(jax.jacfwd(point)), has_aux=True))(flat)
    return Hessian(field(p), J.reshape(p.shape + (3,)), H.reshape(p.shape + (3, 3)))


def _flow_autodiff(field: SmoothField, p, order: int):
    """d^k/dt^k, k = 0..order, of the integral curves through jax points p, by nested jvp."""
    import jax

    def derivatives(q):  # (x, x', ..., x^(k)) of the curve through q, one jvp per order
        return (q,)

    for _ in range(order):

        def derivatives(q, lower=derivatives):
            values, slopes = jax.jvp(lower, (q,), (field(q),))
            return (*values, slopes[-1])

    return namespace(p).stack(derivatives(p))


def _coefficients(value, n: int) -> np.ndarray:
    """Taylor coefficients 0..n-1 of a jet or of a constant."""
    if isinstance(value, Jet):
        return value.c
    out = np.zeros((n,) + np.shape(value))
    out[0] = value
    return out


@dataclass(frozen=True)
class MazeField(SmoothField):
    """The maze field of Section V-A, then a smooth saturation to ``saturation``.

    F = sum_i w_i F_i (divided by eps + sum_i w_i when ``blend="normalized"``) with
    F_i = v(S_i) t_i - gamma rho_i n_i, v(S) = v0 (1 + alpha tanh((S - s_bar)/l)),
    w_i = exp(-rho_i^2/sigma^2) l(s_i; s_min_i, s_max_i), a logistic gate l of width
    ``gate_width``; the z-component is the wave W = A sin(omega phi + psi), phi the
    w-weighted average of the corridor phases S_i (arc length along the centre line).
    X = F / (1 + (|F|/saturation)^order)^(1/order), ``order`` even. X does not depend on z.
    """

    depends_on = (0, 1)

    maze: Maze
    v0: float
    alpha: float
    s_bar: float
    l: float
    gamma: float
    sigma: float
    gate_width: float
    gates: tuple[tuple[float, float], ...]
    offsets: tuple[float, ...]
    wave_amplitude: float
    wave_omega: float
    wave_phase: float
    saturation: float
    saturation_order: int
    blend: Literal["normalized", "sum"] = "normalized"
    eps: float = 1e-9

    @cached_property
    def _corridors(self) -> dict[str, np.ndarray]:
        """Corridor constants stacked along a last axis, so one pass evaluates all of them."""
        cs = self.maze.corridors

        def stack(f):
            return np.array([f(c) for c in cs], dtype=float)

        gates = np.array(self.gates, dtype=float)
        return {
            "ox": stack(lambda c: c.origin[0]),
            "oy": stack(lambda c: c.origin[1]),
            "tx": stack(lambda c: c.tangent[0]),
            "ty": stack(lambda c: c.tangent[1]),
            "nx": stack(lambda c: c.normal[0]),
            "ny": stack(lambda c: c.normal[1]),
            "arc": stack(lambda c: c.arc_start),
            "s_min": gates[:, 0],
            "s_max": gates[:, 1],
            "offset": np.array(self.offsets, dtype=float),
        }

    def components(self, x, y, z):
        xp = namespace(x)
        ndim = (x.c.ndim - 1) if isinstance(x, Jet) else np.ndim(x)
        k = {name: v.reshape((-1,) + (1,) * ndim) for name, v in self._corridors.items()}
        x, y = x[None], y[None]
        dx, dy = x - k["ox"], y - k["oy"]
        s = dx * k["tx"] + dy * k["ty"]
        rho = dx * k["nx"] + dy * k["ny"] - k["offset"]
        S = s + k["arc"]
        speed = self.v0 + (self.v0 * self.alpha) * xp.tanh((S - self.s_bar) * (1.0 / self.l))
        half = 0.5 / self.gate_width
        gate = 0.25 * (1.0 + xp.tanh((s - k["s_min"]) * half)) * (1.0 + xp.tanh((k["s_max"] - s) * half))
        w = xp.exp((rho * rho) * (-1.0 / self.sigma**2)) * gate
        wsum = w.sum(axis=0) + self.eps
        fx = (w * (speed * k["tx"] - (self.gamma * rho) * k["nx"])).sum(axis=0)
        fy = (w * (speed * k["ty"] - (self.gamma * rho) * k["ny"])).sum(axis=0)
        if self.blend == "normalized":
            fx, fy = fx / wsum, fy / wsum
        phase = (w * S).sum(axis=0) / wsum
        fz = self.wave_amplitude * xp.sin(self.wave_omega * phase + self.wave_phase)
        q = (fx * fx + fy * fy + fz * fz) * (1.0 / self.saturation**2)
        qk = q
        for _ in range(self.saturation_order // 2 - 1):
            qk = qk * q
        scale = (1.0 + qk) ** (-1.0 / self.saturation_order)
        return fx * scale, fy * scale, fz * scale
