"""References from where users have them (docs/trajectories.md): a piecewise polynomial p_r(t)
with its derivatives up to snap and, when it has one, a yaw psi_r(t).

Built from samples of a trajectory's flat outputs (rotorpy's trajectory objects, through their
``update(t)``: Hermite polynomials of degree 9 matching position to snap at every knot), from
waypoints (the interpolating spline of degree 7, which minimises the integral of the squared
snap among the curves through them: de Boor, *A Practical Guide to Splines*, ch. XIII), or
from a CSV of t, x, y, z. Polynomials are stored per segment in the normalised time
u = (t - t_k)/h_k, so that their coefficients stay of the size of the values.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Callable, Optional

import numpy as np

from rmp.errors import UserError
from rmp.world.reference import Reference


@dataclass(frozen=True)
class Polynomials:
    """Piecewise polynomials on ``knots`` (K+1,): on [t_k, t_k+1] of length h_k the value is
    sum_j q[k, j] u^j, u = (t - t_k)/h_k; ``q`` (K, D+1, ...) (values of any trailing shape)."""

    knots: np.ndarray
    q: np.ndarray

    @property
    def degree(self) -> int:
        return self.q.shape[1] - 1

    def segment(self, t) -> np.ndarray:
        """The segment of each time t (clipped to the first and last: they extrapolate)."""
        return np.clip(np.searchsorted(self.knots, t, side="right") - 1, 0, len(self.q) - 1)

    def derivatives(self, t, order: int) -> np.ndarray:
        """d^i/dt^i at times t, i = 0..order: shape (order + 1,) + t.shape + the values' shape."""
        t = np.asarray(t, dtype=float)
        k = self.segment(t)
        h = np.diff(self.knots)[k].reshape(t.shape + (1,) * (self.q.ndim - 2))
        u = (t - self.knots[k]).reshape(h.shape) / h
        return np.stack([d / h**i for i, d in enumerate(self.horner(k, u, order))])

    def horner(self, k, u, order: int = 0) -> list:
        """The value and derivatives up to ``order`` (per unit of u, not of t) of segment(s) ``k``
        at u of any numeric kind (float, complex, a jet, a jax array): the coefficients are
        constants, so complex steps, jets and jax differentiate through u."""
        q, out = self.q[k], []  # (..., D+1, values)
        axis = np.ndim(k)
        for _ in range(order + 1):
            value = np.take(q, q.shape[axis] - 1, axis=axis)
            for j in range(q.shape[axis] - 2, -1, -1):
                value = value * u + np.take(q, j, axis=axis)
            out.append(value)
            q = _derivative(q, axis)
        return out

    @classmethod
    def hermite(cls, knots, values) -> "Polynomials":
        """The piecewise polynomials of degree 2m - 1 that take the m given derivatives at every
        knot: ``values`` (K+1, m, ...), derivative i of the value at knot k in values[k, i]."""
        knots, values = np.asarray(knots, dtype=float), np.asarray(values, dtype=float)
        m, n = values.shape[1], 2 * values.shape[1]
        shape = (1, m) + (1,) * (values.ndim - 2)
        scale = np.diff(knots).reshape((-1, 1) + shape[2:]) ** np.arange(m).reshape(shape)
        start, end = values[:-1] * scale, values[1:] * scale  # derivatives per unit of u
        low = start / np.array([math.factorial(i) for i in range(m)]).reshape(shape)
        # the high coefficients from the derivatives at u = 1: sum_j j!/(j - i)! q_j = end_i
        A = np.array([[_falling(j, i) for j in range(m, n)] for i in range(m)])
        B = np.array([[_falling(j, i) for j in range(m)] for i in range(m)])
        rhs = end - np.einsum("ij,kj...->ki...", B, low)
        high = np.einsum("ij,kj...->ki...", np.linalg.inv(A), rhs)
        return cls(knots, np.concatenate([low, high], axis=1))

    @classmethod
    def from_spline(cls, spline) -> "Polynomials":
        """A scipy BSpline of degree k as normalised polynomials between its distinct knots: each
        segment's Taylor coefficients at its left end, d^j/dt^j h^j / j!."""
        k = spline.k
        x = np.unique(spline.t[k : len(spline.t) - k])
        h = np.diff(x).reshape((-1,) + (1,) * (np.ndim(spline.c) - 1))
        q = [spline(x[:-1], nu=j) * h**j / math.factorial(j) for j in range(k + 1)]
        return cls(x, np.stack(q, axis=1))

    def extended(self, before: float, after: float, order: int) -> "Polynomials":
        """These polynomials with a segment of length ``before`` ahead of the first knot and one of
        ``after`` behind the last, each joining its end with ``order`` derivatives to the end's
        tangent line, which it reaches at its far end (at the end's velocity, no acceleration):
        Hermite polynomials of degree 2 order + 1, as smooth as ``order`` derivatives at the join
        and turning no sharper than the end's own curvature allows."""
        ends = self.derivatives(self.knots[[0, -1]], order)  # (order+1, 2, ...)
        pieces = []
        for end, length in ((0, before), (1, after)):
            near = ends[:, end]
            far = np.zeros_like(near)
            sign = 1.0 if end else -1.0
            far[0], far[1] = near[0] + sign * length * near[1], near[1]
            values = np.stack([far, near] if end == 0 else [near, far])
            t = self.knots[-1] + np.array([0.0, length]) if end else self.knots[0] - np.array([length, 0.0])
            pieces.append(Polynomials.hermite(t, values).q)
        degree = max(self.degree, pieces[0].shape[1] - 1)

        def padded(q):
            return np.pad(q, [(0, 0), (0, degree + 1 - q.shape[1])] + [(0, 0)] * (q.ndim - 2))

        knots = np.concatenate([[self.knots[0] - before], self.knots, [self.knots[-1] + after]])
        return Polynomials(knots, np.concatenate([padded(pieces[0]), padded(self.q), padded(pieces[1])]))

    def wrapped(self, before: float, after: float) -> "Polynomials":
        """A closed path's polynomials with its last segments again ahead of its start (covering
        ``before`` seconds) and its first ones behind its end (``after``): it continues along
        itself across its seam."""
        span = self.knots[-1] - self.knots[0]
        head = np.flatnonzero(self.knots[:-1] < self.knots[0] + after)
        tail = np.flatnonzero(self.knots[1:] > self.knots[-1] - before)
        knots = np.concatenate([self.knots[tail] - span, self.knots, self.knots[head + 1] + span])
        return Polynomials(knots, np.concatenate([self.q[tail], self.q, self.q[head]]))


def _falling(j: int, i: int) -> float:
    """j (j - 1) ... (j - i + 1): the i-th derivative of u^j at u = 1."""
    return float(math.prod(range(j - i + 1, j + 1))) if j >= i else 0.0


def _derivative(q: np.ndarray, axis: int) -> np.ndarray:
    """The coefficients of d/du along the coefficient ``axis`` (the degree kept, the top one 0)."""
    j = np.arange(1, q.shape[axis]).reshape((-1,) + (1,) * (q.ndim - axis - 1))
    d = np.take(q, np.arange(1, q.shape[axis]), axis=axis) * j
    pad = [(0, 0)] * q.ndim
    pad[axis] = (0, 1)
    return np.pad(d, pad)


@dataclass(frozen=True)
class Trajectory:
    """A reference p_r on [0, t_f] with its derivatives up to snap (``path``) and, when it has
    one, its yaw psi_r with two derivatives (``yaw``); ``name`` says where it came from. It
    answers what the engines ask of a reference, as rmp.world.reference.IntegralCurve does."""

    path: Polynomials
    yaw: Optional[Polynomials] = None
    name: str = "trajectory"

    @property
    def t_f(self) -> float:
        return float(self.path.knots[-1])

    @cached_property
    def path_length(self) -> float:
        """The arc length, by Gauss-Legendre quadrature of |p'| on every segment (8 points)."""
        x, w = np.polynomial.legendre.leggauss(8)
        a, b = self.path.knots[:-1, None], self.path.knots[1:, None]
        t = (a + b) / 2 + (b - a) / 2 * x
        speed = np.linalg.norm(self.path.derivatives(t, 1)[1], axis=-1)
        return float(((b - a) / 2 * w * speed).sum())

    def position(self, t) -> np.ndarray:
        """p_r(t), t in [0, t_f]: shape (..., 3)."""
        return self.path.derivatives(self._inside(t), 0)[0]

    def velocity(self, t) -> np.ndarray:
        """p_r'(t): shape (..., 3)."""
        return self.path.derivatives(self._inside(t), 1)[1]

    def sample(self, t, autodiff: Optional[bool] = None) -> Reference:
        """p_r and its derivatives up to snap at times t, and the yaw with two derivatives
        (``autodiff`` is accepted for the engines' sake: the polynomials are exact)."""
        t = self._inside(t)
        d = self.path.derivatives(t, 4)
        yaw = None if self.yaw is None else self.yaw.derivatives(t, 2)
        return Reference(t, *d, yaw=None if yaw is None else np.moveaxis(yaw, 0, -1))

    def samples(self, t, engine: str) -> Reference:
        """:meth:`sample`, whatever the engine."""
        return self.sample(t)

    def grid(self, dt: float) -> np.ndarray:
        """0, dt, 2 dt, ... up to t_f, with t_f itself as the last point."""
        n = int(np.floor(self.t_f / dt + 1e-9))
        t = np.arange(n + 1) * dt
        return t if np.isclose(t[-1], self.t_f, rtol=0, atol=1e-12) else np.append(t, self.t_f)

    def _inside(self, t) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        if np.any(t < -1e-12) or np.any(t > self.t_f + 1e-12):
            raise ValueError(f"reference sampled outside [0, t_f = {self.t_f:.6g}]")
        return t


FLAT = ("x", "x_dot", "x_ddot", "x_dddot", "x_ddddot")
MAX_KNOTS = 10_000  # as rmp.config.validate's MAX_POINTS: a reference is a handful to thousands of knots
YAW = ("yaw", "yaw_dot", "yaw_ddot")


def from_flat_outputs(update: Callable[[float], dict], t_f: float, knot_dt: float, name: str) -> Trajectory:
    """A trajectory from a function t -> flat outputs (rotorpy's ``update(t)``: x and four
    derivatives, yaw and two), sampled at knots ``knot_dt`` apart (the last at t_f): Hermite
    polynomials of degree 9 in position and 5 in yaw, exact at every knot."""
    if not (np.isfinite(t_f) and t_f > 0):
        raise UserError(f"a trajectory needs a finite duration > 0; got {t_f!r} s")
    count = max(int(np.ceil(t_f / knot_dt - 1e-9)), 1)
    if count > MAX_KNOTS:
        raise UserError(
            f"trajectory.knot_dt = {knot_dt:g} s makes {count} knots over {t_f:g} s; "
            f"at most {MAX_KNOTS}: raise it"
        )
    knots = np.linspace(0.0, t_f, count + 1)
    outputs = [update(float(t)) for t in knots]
    path = np.array([[np.asarray(o[k], dtype=float).reshape(3) for k in FLAT] for o in outputs])
    yaw = np.array([[float(np.asarray(o.get(k, 0.0))) for k in YAW] for o in outputs])
    if not (np.all(np.isfinite(path)) and np.all(np.isfinite(yaw))):
        raise UserError(f"{name}: its flat outputs are not finite over [0, {t_f:g}] s")
    yaw_poly = None if not np.any(yaw) else Polynomials.hermite(knots, yaw)
    return Trajectory(Polynomials.hermite(knots, path), yaw_poly, name)


def through_waypoints(times, points, velocity=None, name: str = "waypoints") -> Trajectory:
    """The spline of degree 7 through ``points`` (n, 3) at ``times`` (n,), increasing: the curve
    of least integrated squared snap through them, with the velocity ``velocity`` (2, 3) at the
    ends (default: each end leg's mean velocity, so the reference moves from its start) and zero
    acceleration and jerk there."""
    from scipy.interpolate import make_interp_spline

    times, points = np.asarray(times, dtype=float), np.asarray(points, dtype=float)
    if velocity is None:
        velocity = np.stack(
            [
                (points[1] - points[0]) / (times[1] - times[0]),
                (points[-1] - points[-2]) / (times[-1] - times[-2]),
            ]
        )
    velocity = np.asarray(velocity, dtype=float)
    bc = [([(1, velocity[e]), (2, np.zeros(3)), (3, np.zeros(3))]) for e in (0, 1)]
    spline = make_interp_spline(times - times[0], points, k=7, bc_type=(bc[0], bc[1]))
    return Trajectory(Polynomials.from_spline(spline), None, name)


def through_samples(times, points, yaw=None, name: str = "samples") -> Trajectory:
    """The spline of degree 7 through recorded ``points`` (n >= 8, 3) at ``times`` (n,),
    increasing (not-a-knot ends); the yaw's of degree 5 when given."""
    from scipy.interpolate import make_interp_spline

    times, points = np.asarray(times, dtype=float), np.asarray(points, dtype=float)
    t = times - times[0]
    path = Polynomials.from_spline(make_interp_spline(t, points, k=7))
    yaw_poly = None if yaw is None else Polynomials.from_spline(make_interp_spline(t, np.unwrap(yaw), k=5))
    return Trajectory(path, yaw_poly, name)
