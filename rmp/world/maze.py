"""The maze of Section V: walls, corridor frames, clearance and inside tests (batched)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from rmp.geometry.arrays import namespace


@dataclass(frozen=True)
class Corridor:
    """A straight corridor: centre line from ``origin`` along unit ``tangent`` for ``length``.

    ``normal`` is the tangent turned by -90 degrees; ``box`` (x_min, x_max, y_min, y_max) is
    its free rectangle; ``arc_start`` is the arc length of ``origin`` along the whole path.
    """

    origin: np.ndarray
    tangent: np.ndarray
    length: float
    box: tuple[float, float, float, float]
    arc_start: float

    @property
    def normal(self) -> np.ndarray:
        return np.array([self.tangent[1], -self.tangent[0]])

    def coordinates(self, x, y):
        """(s_i, rho_i): arc length from the origin and transverse offset along the normal."""
        dx, dy = x - self.origin[0], y - self.origin[1]
        t, n = self.tangent, self.normal
        return dx * t[0] + dy * t[1], dx * n[0] + dy * n[1]


@dataclass(frozen=True)
class Maze:
    """Vertical walls (xy segments, rows x0 y0 x1 y1), z bounds and the corridors in order."""

    walls: np.ndarray
    z_min: float
    z_max: float
    corridors: tuple[Corridor, ...]

    @classmethod
    def from_centre_line(cls, walls, z_min, z_max, vertices, boxes) -> "Maze":
        """Corridors along the polyline ``vertices`` (start, corners..., end), one per segment."""
        vertices = np.asarray(vertices, dtype=float)
        corridors, arc = [], 0.0
        for a, b, box in zip(vertices[:-1], vertices[1:], boxes):
            length = float(np.linalg.norm(b - a))
            corridors.append(Corridor(a, (b - a) / length, length, tuple(map(float, box)), arc))
            arc += length
        return cls(np.asarray(walls, dtype=float), float(z_min), float(z_max), tuple(corridors))

    def corridor_index(self, p: np.ndarray) -> np.ndarray:
        """Index of the corridor whose centre-line segment is nearest to each point p (..., 3)."""
        p = np.asarray(p, dtype=float)
        distances = []
        for c in self.corridors:
            s, rho = c.coordinates(p[..., 0], p[..., 1])
            distances.append(np.hypot(rho, s - np.clip(s, 0.0, c.length)))
        return np.argmin(np.stack(distances, -1), axis=-1)

    def wall_distance(self, p):
        """Distance from points p (..., 3) to the nearest wall, floor or ceiling."""
        xp = namespace(p)
        p = xp.asarray(p, dtype=float)
        xy = p[..., None, :2]
        a, b = self.walls[:, :2], self.walls[:, 2:]
        ab = b - a
        u = xp.clip(((xy - a) * ab).sum(-1) / (ab * ab).sum(-1), 0.0, 1.0)
        d_walls = xp.sqrt(((xy - (a + u[..., None] * ab)) ** 2).sum(-1)).min(axis=-1)
        return xp.minimum(d_walls, xp.minimum(p[..., 2] - self.z_min, self.z_max - p[..., 2]))

    def crosses_wall(self, a, b):
        """True where the straight move a -> b (..., 3) passes through a wall, floor or ceiling."""
        xp = namespace(a, b)
        a, b = xp.asarray(a, dtype=float), xp.asarray(b, dtype=float)
        z_out = (b[..., 2] < self.z_min) | (b[..., 2] > self.z_max)
        p, r = a[..., None, :2], (b - a)[..., None, :2]
        q, s = self.walls[:, :2], self.walls[:, 2:] - self.walls[:, :2]
        denom = r[..., 0] * s[..., 1] - r[..., 1] * s[..., 0]
        safe = xp.where(denom != 0, denom, 1.0)
        qp = q - p
        u = (qp[..., 0] * s[..., 1] - qp[..., 1] * s[..., 0]) / safe
        v = (qp[..., 0] * r[..., 1] - qp[..., 1] * r[..., 0]) / safe
        hit = (denom != 0) & (u >= 0) & (u <= 1) & (v >= 0) & (v <= 1)
        return z_out | hit.any(axis=-1)

    def inside(self, p):
        """True where p (..., 3) lies in the closed free region (union of corridor boxes)."""
        xp = namespace(p)
        p = xp.asarray(p, dtype=float)
        x, y, z = p[..., 0], p[..., 1], p[..., 2]
        in_z = (z >= self.z_min) & (z <= self.z_max)
        in_xy = xp.zeros(x.shape, dtype=bool)
        for c in self.corridors:
            x0, x1, y0, y1 = c.box
            in_xy = in_xy | ((x >= x0) & (x <= x1) & (y >= y0) & (y <= y1))
        return in_z & in_xy

    def clearance(self, p: np.ndarray) -> np.ndarray:
        """Signed clearance: distance to the nearest wall inside the maze, minus the distance
        to the free region outside it."""
        p = np.asarray(p, dtype=float)
        outside = np.full(p.shape[:-1], np.inf)
        for c in self.corridors:
            x0, x1, y0, y1 = c.box
            lo = np.array([x0, y0, self.z_min])
            hi = np.array([x1, y1, self.z_max])
            gap = np.maximum(np.maximum(lo - p, p - hi), 0.0)
            outside = np.minimum(outside, np.linalg.norm(gap, axis=-1))
        return np.where(self.inside(p), self.wall_distance(p), -outside)


@dataclass(frozen=True)
class OpenSpace:
    """A world without walls, for a reference that is not the maze's (docs/trajectories.md):
    its only bounds are the faces of the box |x|, |y|, |z| <= ``bound`` (a run that gets there
    has diverged first), and it has no corridors (every point is in corridor 0)."""

    bound: float
    walls = np.zeros((0, 4))
    corridors: tuple = ()

    @property
    def z_min(self) -> float:
        return -self.bound

    @property
    def z_max(self) -> float:
        return self.bound

    def corridor_index(self, p: np.ndarray) -> np.ndarray:
        return np.zeros(np.shape(p)[:-1], dtype=int)

    def wall_distance(self, p):
        """Distance to the box's faces."""
        xp = namespace(p)
        return self.bound - xp.abs(xp.asarray(p, dtype=float)).max(axis=-1)

    def crosses_wall(self, a, b):
        xp = namespace(a, b)
        return xp.abs(xp.asarray(b, dtype=float)).max(axis=-1) > self.bound

    def inside(self, p):
        xp = namespace(p)
        return xp.abs(xp.asarray(p, dtype=float)).max(axis=-1) <= self.bound

    def clearance(self, p: np.ndarray) -> np.ndarray:
        return self.wall_distance(p)


def corridor_masks(corridor: np.ndarray) -> list[tuple[str, np.ndarray]]:
    """("all", every sample) and, for each corridor number c (1, 2, ...) that occurs in
    ``corridor``, (str(c), its samples): the one per-corridor split of every table."""
    corridor = np.asarray(corridor)
    return [("all", np.ones(corridor.shape, bool))] + [(str(c), corridor == c) for c in np.unique(corridor)]
