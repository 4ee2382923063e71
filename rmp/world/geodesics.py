"""Geodesics of g_lambda (eq. g-lambda) for the Euclidean metric of R^3, and the integral curve
of X by arc length: what the remark after eq. g-lambda leaves open (docs/studies.md).

With nabla flat in Cartesian coordinates, a g_lambda-geodesic solves gamma'' = -T_gamma' gamma'
(T the difference tensor of Lemma 1, corrected form); g_lambda(gamma', gamma') is conserved.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Optional

import numpy as np

from rmp.geometry.metric import difference_tensor, reward_metric
from rmp.world.fields import SmoothField

Clearance = Callable[[np.ndarray], np.ndarray]


def metric(field: SmoothField, lam: float, p: np.ndarray) -> np.ndarray:
    """g_lambda(p) = I - lam^2 X X^T / (1 + lam^2 |X|^2)  (eq. g-lambda)."""
    return reward_metric(np.eye(3), lam * field(p))


def geodesic_acceleration(field: SmoothField, lam: float, p: np.ndarray, v: np.ndarray) -> np.ndarray:
    """gamma'' = -T^lambda_v v, the geodesic equation of g_lambda (Lemma 1, corrected form)."""
    X, DX = field.with_jacobian(p)
    return -difference_tensor(lam * X, lam * DX, v, v)


@dataclass(frozen=True)
class Geodesic:
    """A geodesic sampled every ``spacing`` of Euclidean arc length s: times, s, points,
    velocities, g_lambda(v, v) at each, and why it ended (``length`` or ``left_maze``)."""

    t: np.ndarray
    s: np.ndarray
    p: np.ndarray
    v: np.ndarray
    energy: np.ndarray
    end: str


def _integrate(rhs, end: float, y0, rtol: float, atol: float, clearance: Optional[Clearance], events=()):
    """solve_ivp (DOP853, dense output) on [0, end], ending where ``clearance`` of y[:3] turns
    negative (leaving the maze) or at a terminal one of ``events``."""
    from scipy.integrate import solve_ivp

    stops = list(events)
    if clearance is not None:

        def left_maze(_t, y):
            return float(clearance(y[:3]))

        left_maze.terminal, left_maze.direction = True, -1.0
        stops.append(left_maze)
    sol = solve_ivp(
        rhs, (0.0, end), y0, method="DOP853", rtol=rtol, atol=atol, events=stops, dense_output=True
    )
    if sol.status == -1:
        raise RuntimeError(f"solve_ivp failed: {sol.message}")
    return sol


def geodesic(
    field: SmoothField,
    lam: float,
    p0,
    v0,
    length: float,
    spacing: float,
    rtol: float = 1e-11,
    atol: float = 1e-12,
    clearance: Optional[Clearance] = None,
) -> Geodesic:
    """The g_lambda-geodesic from p0 with velocity v0 (solve_ivp, DOP853) until its Euclidean arc
    length reaches ``length`` or ``clearance`` (the maze's) turns negative."""
    p0, v0 = np.asarray(p0, dtype=float), np.asarray(v0, dtype=float)

    def rhs(_t, y):
        p, v = y[:3], y[3:6]
        return np.concatenate(
            [v, geodesic_acceleration(field, lam, p[None], v[None])[0], [np.linalg.norm(v)]]
        )

    def reached(_t, y):
        return y[6] - length

    reached.terminal = True
    e0 = float(v0 @ metric(field, lam, p0[None])[0] @ v0)
    # |v|^2 >= g_lambda(v, v) = e0, so arc length `length` is reached before length / sqrt(e0)
    y0 = np.concatenate([p0, v0, [0.0]])
    sol = _integrate(rhs, 1.01 * length / np.sqrt(e0), y0, rtol, atol, clearance, [reached])
    end = "length" if sol.t_events[0].size else "left_maze"
    t_end = float(sol.t[-1])
    fine = np.linspace(0.0, t_end, 64 * max(2, int(np.ceil(length / spacing))))
    s_fine = sol.sol(fine)[6]
    s_end = float(s_fine[-1])
    s_grid = np.append(np.arange(0.0, s_end, spacing), s_end)
    t = np.interp(s_grid, s_fine, fine)
    y = sol.sol(t)
    p, v = y[:3].T, y[3:6].T
    energy = np.einsum("ni,nij,nj->n", v, metric(field, lam, p), v)
    return Geodesic(t, y[6], p, v, energy, end)


def integral_curve_polyline(
    field: SmoothField,
    p0,
    length: float,
    step: float,
    rtol: float = 1e-11,
    atol: float = 1e-12,
    clearance: Optional[Clearance] = None,
) -> np.ndarray:
    """Points every ``step`` of arc length along the integral curve of X through p0, ``length``
    backwards and forwards (p' = +-X/|X|), each side until it leaves the maze: shape (n, 3)."""
    sides = []
    for sign in (-1.0, 1.0):

        def rhs(_s, p, sign=sign):
            x = field(p[None])[0]
            return sign * x / np.linalg.norm(x)

        sol = _integrate(rhs, length, np.asarray(p0, dtype=float), rtol, atol, clearance)
        s = np.append(np.arange(0.0, sol.t[-1], step), sol.t[-1])
        sides.append(sol.sol(s).T)
    return np.concatenate([sides[0][::-1], sides[1][1:]])


def distance_to_polyline(points: np.ndarray, polyline: np.ndarray) -> np.ndarray:
    """Euclidean distance from each point (m, 3) to the polyline (n, 3): the nearest vertex's
    two segments (exact for a polyline finer than the curve's curvature radius)."""
    from scipy.spatial import cKDTree

    _, k = cKDTree(polyline).query(points)
    best = np.full(len(points), np.inf)
    for a_idx, b_idx in ((k - 1, k), (k, k + 1)):
        a = polyline[np.clip(a_idx, 0, len(polyline) - 1)]
        b = polyline[np.clip(b_idx, 0, len(polyline) - 1)]
        ab = b - a
        u = np.clip(((points - a) * ab).sum(-1) / np.maximum((ab * ab).sum(-1), 1e-300), 0.0, 1.0)
        best = np.minimum(best, np.linalg.norm(points - (a + u[:, None] * ab), axis=-1))
    return best


def initial_velocity(field: SmoothField, p0, angle_deg: float) -> np.ndarray:
    """Unit Euclidean velocity at ``angle_deg`` to X(p0), turned in the horizontal plane to the
    left of X (about e_3; about e_2 where X is vertical)."""
    x = field(np.asarray(p0, dtype=float)[None])[0]
    x = x / np.linalg.norm(x)
    normal = np.cross([0.0, 0.0, 1.0], x)
    if np.linalg.norm(normal) < 1e-9:
        normal = np.cross([0.0, 1.0, 0.0], x)
    normal /= np.linalg.norm(normal)
    a = np.radians(angle_deg)
    return np.cos(a) * x + np.sin(a) * normal
