"""Results as pandas DataFrames, with the column names of the paper's figures."""

from __future__ import annotations

import numpy as np
import pandas as pd

from rmp.fields import SmoothField
from rmp.maze import Maze
from rmp.trajectory import IntegralCurve, Reference


def _xyz(prefix: str, a: np.ndarray) -> dict[str, np.ndarray]:
    return {f"{prefix}_{c}": a[:, i] for i, c in enumerate("xyz")}


def reference_frame(ref: Reference) -> pd.DataFrame:
    """trajectory.csv: t, q_ref_{x,y,z}, and the reference's velocity and acceleration."""
    return pd.DataFrame({"t": ref.t, **_xyz("q_ref", ref.p), **_xyz("v_ref", ref.v), **_xyz("a_ref", ref.a)})


def walls_frame(maze: Maze) -> pd.DataFrame:
    """The maze's walls as maze_walls.csv: one segment x0, y0, x1, y1 per row."""
    return pd.DataFrame(maze.walls, columns=["x0", "y0", "x1", "y1"])


def vector_field_frame(field: SmoothField, maze: Maze, step: float, z: float) -> pd.DataFrame:
    """vector_field.csv: x, y, u, v on a grid of spacing ``step`` at height z, inside the maze."""
    lo = maze.walls.reshape(-1, 2).min(axis=0)
    hi = maze.walls.reshape(-1, 2).max(axis=0)
    gx, gy = np.meshgrid(np.arange(lo[0], hi[0] + step / 2, step), np.arange(lo[1], hi[1] + step / 2, step))
    points = np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, z)], -1)
    points = points[maze.clearance(points) > 0]
    X = field(points)
    return pd.DataFrame({"x": points[:, 0], "y": points[:, 1], "u": X[:, 0], "v": X[:, 1]})


def reference_summary(name: str, curve: IntegralCurve, ref: Reference, maze: Maze) -> dict[str, float | str]:
    """t_f, path length, speed range and minimum wall clearance of a sampled reference."""
    speed = np.linalg.norm(ref.v, axis=-1)
    return {
        "reference": name,
        "t_f": curve.t_f,
        "path_length": curve.path_length,
        "speed_min": float(speed.min()),
        "speed_max": float(speed.max()),
        "min_clearance": float(maze.clearance(ref.p).min()),
        "max_jerk": float(np.linalg.norm(ref.jerk, axis=-1).max()),
        "max_snap": float(np.linalg.norm(ref.snap, axis=-1).max()),
    }


def compare_references(a: IntegralCurve, b: IntegralCurve, maze: Maze, dt: float) -> pd.DataFrame:
    """How far apart two references are, per corridor of ``a`` and overall.

    mean |dx|, |dy| and |dp| at equal times on [0, min t_f] (Section V-B's "mean distance
    in x and y"); the mean distance of b's path from a's path, ignoring timing; and the
    largest jerk and snap of each inside the corridor.
    """
    t = np.arange(0.0, min(a.t_f, b.t_f), dt)
    ra, rb = a.sample(t), b.sample(t)
    path_a = a.position(np.linspace(0.0, a.t_f, 4000))[:, :2]
    gap = np.linalg.norm(rb.p[:, None, :2] - path_a[None], axis=-1).min(axis=1)
    d = np.abs(ra.p - rb.p)
    index_a, index_b = maze.corridor_index(ra.p), maze.corridor_index(rb.p)
    rows = []
    for label, ma, mb in [("all", slice(None), slice(None))] + [
        (str(i + 1), index_a == i, index_b == i) for i in range(len(maze.corridors))
    ]:
        rows.append({
            "corridor": label,
            "mean_abs_dx": d[ma, 0].mean(),
            "mean_abs_dy": d[ma, 1].mean(),
            "mean_dist": np.linalg.norm(ra.p - rb.p, axis=-1)[ma].mean(),
            "mean_path_gap": gap[mb].mean(),
            "max_jerk_a": np.linalg.norm(ra.jerk[ma], axis=-1).max(),
            "max_jerk_b": np.linalg.norm(rb.jerk[mb], axis=-1).max(),
            "max_snap_a": np.linalg.norm(ra.snap[ma], axis=-1).max(),
            "max_snap_b": np.linalg.norm(rb.snap[mb], axis=-1).max(),
        })
    return pd.DataFrame(rows)
