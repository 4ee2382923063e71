"""A field built from a reference (docs/trajectories.md): the guiding vector field of a tube
around a curve p_r, whose integral curve through p_r(0) is p_r itself, as the maze field's is
for the paper's exact experiment (Section V-A).

X(p) = speed p_r'(s) - gain (p - p_r(s)), with s = s(p) the parameter of the point of p_r
nearest to p: on the curve X is the reference's velocity, and off it X attracts to the curve
along its normal plane. This is the distance-based guiding field of path following
(Goncalves et al., "Vector fields for robot navigation along time-varying curves in
n-dimensions", IEEE T-RO 26(4), 2010; Kapitanyuk et al., "A guiding vector-field algorithm for
path-following control of nonholonomic mobile robots", IEEE TCST 26(4), 2018), with the
reference's own speed along the curve. It is defined and smooth where the nearest point is
unique and the map p -> s smooth: inside the tube of radius r below the curve's reach, which
:func:`reach` measures (r |p_r''| < |p_r'|^2 along the curve, and no two distant parts of the
curve within 2 r of each other unless the curve retraces itself, as a repeated circle does).

s(p) is found on the real parts (a search over samples every SEARCH_DT, then Newton steps on
g(s) = (p - p_r(s)) . p_r'(s) = 0) and held constant; three Newton steps from it in the
input's own arithmetic then carry exact derivatives up to order 7 (each step from the root
doubles the order of the ones that are exact), so complex steps, jets and jax differentiate X
exactly.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from rmp.errors import UserError
from rmp.geometry.arrays import is_jax, namespace
from rmp.geometry.jets import Jet
from rmp.world.fields import SmoothField
from rmp.world.trajectory import Polynomials, Trajectory

SEARCH_DT = 0.04  # [s]: the nearest-point search's samples, this far apart along the path
NEWTON = 3  # generic Newton steps from the held root: exact derivatives up to order 2^3 - 1
REACH_SHARE = 0.5  # field.radius = null: this share of the reference's reach


def _real(a):
    """The value of a float, complex step, jet or jax array, with no derivative."""
    if isinstance(a, Jet):
        return np.real(a.c[0])
    if is_jax(a):
        import jax

        return jax.lax.stop_gradient(a)
    return np.real(a)


@dataclass(frozen=True, eq=False)
class TubeField(SmoothField):
    """The guiding field of the tube of ``radius`` around ``path`` (its extensions included),
    X(p) = speed p'(s) - gain (p - p(s)) with s nearest to p; ``grid_t``, ``grid_p``: the
    samples the nearest-point search starts from."""

    path: Polynomials
    radius: float
    gain: float
    speed: float
    grid_t: np.ndarray
    grid_p: np.ndarray
    bounded = True  # a flight that leaves the tube fails (rmp.sim.step)

    @classmethod
    def around(
        cls,
        trajectory: Trajectory,
        radius: float,
        gain: float,
        speed: float = 1.0,
        shift=(0.0, 0.0, 0.0),
        extend: float = 1.0,
    ) -> "TubeField":
        """The tube field of ``trajectory``'s path shifted by ``shift`` [m], X = ``speed`` times
        the path's velocity on it. An open path is extended by ``extend`` seconds at both ends
        along its Taylor polynomials of degree 4 (a start off the curve's first point still
        projects inside); a closed one (its end is its start, at the same velocity, to 1e-9)
        along itself, across its seam."""
        path = trajectory.path
        ends = path.derivatives(path.knots[[0, -1]], 1)
        closed = np.abs(ends[:, 1] - ends[:, 0]).max() <= 1e-9 * (1.0 + np.abs(ends).max())
        path = path.wrapped(extend, extend) if closed else path.extended(extend, extend, 4)
        shifted = path.q.copy()
        shifted[:, 0] = shifted[:, 0] + np.asarray(shift, dtype=float)
        path = Polynomials(path.knots, shifted)
        count = int(np.ceil((path.knots[-1] - path.knots[0]) / SEARCH_DT))  # as many for as long a path
        # not the path's two ends: Newton from there is clipped, and a closed path's ends are
        # also inside it (a nearest end sample stopped the search at the end, outside the tube)
        t = np.linspace(path.knots[0], path.knots[-1], count + 1)[1:-1]
        return cls(path, float(radius), float(gain), float(speed), t, path.derivatives(t, 0)[0])

    def nearest(self, p):
        """(s, segment, distance) of the point of the path nearest to each p (..., 3), on the
        real parts (no derivative): a search over the samples, then Newton steps in t."""
        xp = namespace(p)
        d2 = ((p[..., None, :] - xp.asarray(self.grid_p)) ** 2).sum(-1)
        s = self.newton(p, xp.asarray(self.grid_t)[xp.argmin(d2, axis=-1)])
        k, u, _ = self._local(xp, s)
        return s, k, xp.sqrt(((p - self._horner(xp, k, u, 0)[0]) ** 2).sum(-1))

    def newton(self, p, s, steps: int = 4):
        """Newton steps on (p - path(s)) . path'(s) = 0 from parameters s, within the path's
        knots (real values)."""
        xp = namespace(p, s)
        knots = xp.asarray(self.path.knots)
        for _ in range(steps):
            k, u, h = self._local(xp, s)
            c, c1, c2 = self._horner(xp, k, u, 2)
            d = p - c
            slope = (c1 * c1).sum(-1) - (d * c2).sum(-1)
            step = (d * c1).sum(-1) / xp.where(slope > 0, slope, 1.0)
            s = xp.clip(s + h * xp.where(slope > 0, step, 0.0), knots[0], knots[-1])
        return s

    def inside(self, p):
        """Where p (..., 3) lies in the tube: its nearest point within ``radius``, and not at the
        extensions' far ends."""
        xp = namespace(p)
        s, _, distance = self.nearest(p)
        ends = (s > self.path.knots[0]) & (s < self.path.knots[-1])
        return (distance <= self.radius) & ends & xp.isfinite(distance)

    def components(self, x, y, z):
        xp = namespace(x)
        p_real = xp.stack(xp.broadcast_arrays(_real(x), _real(y), _real(z)), -1)
        s, k, _ = self.nearest(p_real)
        _, u, h = self._local(xp, s)
        for _ in range(NEWTON):  # from the held root, in the input's arithmetic
            c, c1, c2 = self._horner(xp, k, u, 2)
            d = [x - c[..., 0], y - c[..., 1], z - c[..., 2]]
            g = d[0] * c1[..., 0] + d[1] * c1[..., 1] + d[2] * c1[..., 2]
            slope = c1[..., 0] * c1[..., 0] + c1[..., 1] * c1[..., 1] + c1[..., 2] * c1[..., 2]
            slope = slope - (d[0] * c2[..., 0] + d[1] * c2[..., 1] + d[2] * c2[..., 2])
            u = u + g / slope
        c, c1 = self._horner(xp, k, u, 1)
        return tuple(
            (self.speed / h) * c1[..., i] - self.gain * (coordinate - c[..., i])
            for i, coordinate in enumerate((x, y, z))
        )

    def _local(self, xp, s):
        """(segment, u, h) of parameters s."""
        knots = xp.asarray(self.path.knots)
        k = xp.clip(xp.searchsorted(knots, s, side="right") - 1, 0, len(self.path.q) - 1)
        h = (knots[1:] - knots[:-1])[k]
        return k, (s - knots[k]) / h, h

    def _horner(self, xp, k, u, order: int) -> list:
        """The path and its u-derivatives up to ``order`` on segments k at u (any arithmetic)."""
        q = xp.asarray(self.path.q)[k]  # (..., D+1, 3)
        u = u[..., None]
        out = []
        for _ in range(order + 1):
            value = q[..., -1, :]
            for j in range(q.shape[-2] - 2, -1, -1):
                value = value * u + q[..., j, :]
            out.append(value)
            j = xp.arange(1, q.shape[-2], dtype=float)[:, None]
            q = xp.concatenate([q[..., 1:, :] * j, xp.zeros_like(q[..., :1, :])], axis=-2)
        return out


@dataclass(frozen=True)
class Reach:
    """What limits a tube around a curve: the least |p'|^2/|p''| along it (the nearest-point map
    is smooth while r |p''| < |p'|^2) with its time, and the shortest double normal (a chord
    normal to the curve at both ends, so that two normal discs meet at its middle) with the
    times of its ends."""

    local: float
    local_at: float
    approach: float
    approach_at: tuple[float, float]

    @property
    def radius(self) -> float:
        """The largest tube radius this curve admits: Federer's reach, min(local, approach / 2)."""
        return min(self.local, self.approach / 2)


def reach(field: TubeField) -> Reach:
    """The :class:`Reach` of ``field``'s path (its extensions included), on at most 1500
    samples 10 ms or more apart. Double normals are the local minima of the squared distance
    between two samples, away from the diagonal; where the curve retraces itself (a closed
    curve across its seam, or flown twice) a minimum whose sample projects onto the other part
    at zero distance with a parallel velocity is no conflict."""
    path = field.path
    span = path.knots[-1] - path.knots[0]
    t = np.linspace(path.knots[0], path.knots[-1], int(min(1500, span / 0.01)) + 1)
    d = path.derivatives(t, 2)
    speed2 = (d[1] ** 2).sum(-1)
    local = speed2 / np.maximum(np.linalg.norm(d[2], axis=-1), 1e-300)
    i = int(np.argmin(local))
    D = ((d[0][:, None] - d[0][None]) ** 2).sum(-1)
    padded = np.pad(D, 1, constant_values=np.inf)
    n = len(t)
    minimum = np.ones(D.shape, bool)
    for di in (-1, 0, 1):
        for dj in (-1, 0, 1):
            if di or dj:
                minimum &= D <= padded[1 + di : 1 + di + n, 1 + dj : 1 + dj + n]
    a, b = np.nonzero(np.triu(minimum, k=3))
    # a retrace: p(t_a) projects (Newton from t_b) onto the curve itself, at a parallel tangent
    s_b = field.newton(d[0][a], t[b])
    e = path.derivatives(s_b, 1)
    gap = np.linalg.norm(d[0][a] - e[0], axis=-1)
    parallel = (d[1][a] * e[1]).sum(-1) > (1 - 1e-6) * np.sqrt(speed2[a] * (e[1] ** 2).sum(-1))
    retrace = (gap < 1e-6 * (1.0 + np.abs(d[0]).max())) & parallel
    a, b = a[~retrace], b[~retrace]
    if not len(a):
        return Reach(float(local[i]), float(t[i]), np.inf, (np.nan, np.nan))
    j = int(np.argmin(D[a, b]))
    return Reach(
        float(local[i]), float(t[i]), float(np.sqrt(D[a[j], b[j]])), (float(t[a[j]]), float(t[b[j]]))
    )


def check_reach(field: TubeField, key: str = "field.radius", measured: Optional[Reach] = None) -> Reach:
    """Refuse a tube wider than its curve admits, in one line naming ``key``; ``measured``: its
    path's :func:`reach`, if already taken (the radius does not change it)."""
    if not field.radius > 0:
        raise UserError(f"{key} must be > 0 m; got {field.radius!r}")
    r = reach(field) if measured is None else measured
    if field.radius >= r.local:
        raise UserError(
            f"{key} = {field.radius:g} m is not below the reference's reach: at t = {r.local_at:.3g} s "
            f"|p'|²/|p''| is {r.local:.3g} m (a slow or sharp turn; a reference at rest has none): "
            f"lower {key}, or start and end the reference moving"
        )
    if field.radius >= r.approach / 2:
        a, b = r.approach_at
        raise UserError(
            f"{key} = {field.radius:g} m: the reference passes {r.approach:.3g} m from itself "
            f"(t = {a:.3g} s and {b:.3g} s), so a tube of that radius overlaps itself and no field on "
            f"R^3 has the reference as an integral curve there; lower {key} below {r.approach / 2:.3g} m, "
            "lift the crossing, or fly a periodic reference for whole periods (it then closes)"
        )
    return r


def alignment(field: SmoothField, reference, t: np.ndarray) -> np.ndarray:
    """The angle [deg] between p_r' and X(p_r) at times ``t`` of a reference (a Trajectory or an
    integral curve): 0 where the reference is an integral curve of X (up to X's speed), and
    where it is at rest."""
    v, X = reference.velocity(t), np.asarray(field(reference.position(t)))
    angle = np.degrees(np.arctan2(np.linalg.norm(np.cross(v, X), axis=-1), (v * X).sum(-1)))
    return np.where(np.linalg.norm(v, axis=-1) > 1e-9, angle, 0.0)


def misalignment(field: SmoothField, trajectory: Trajectory, dt: float = 0.01) -> tuple[float, float]:
    """(the largest :func:`alignment` angle [deg] along the reference, its time)."""
    t = trajectory.grid(dt)
    angle = alignment(field, trajectory, t)
    i = int(np.argmax(angle))
    return float(angle[i]), float(t[i])
