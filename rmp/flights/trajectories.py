"""The reference a config names (``trajectory``, docs/trajectories.md): rotorpy's trajectory
classes built from the config's numbers (the class is chosen from a fixed list: a config never
names code), waypoints, or a CSV; as an rmp.world.trajectory.Trajectory."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from rmp.config.schema import RmpConfig
from rmp.errors import UserError, one_line
from rmp.world.trajectory import Trajectory, from_flat_outputs, through_samples, through_waypoints

INSTALL = "pip install 'rmp[rotorpy]' (rotorpy's trajectories)"


def rotorpy_trajectories():
    """rotorpy.trajectories, or the install hint as a UserError."""
    try:
        from rotorpy import trajectories
        from rotorpy.trajectories import circular_traj, lissajous_traj, minsnap  # noqa: F401
    except Exception as exc:  # noqa: BLE001 - a missing or broken installation: one line with the fix
        raise UserError(
            f"trajectory=circle|lissajous|minsnap needs rotorpy: {INSTALL} ({one_line(exc)})"
        ) from None
    return trajectories


def _yaw(mode) -> dict:
    """rotorpy's yaw keywords of ``trajectory.yaw``."""
    return {"zero": {}, "sinusoid": {"yaw_bool": True}, "forward": {"yaw_traj": "forward"}}[str(mode)]


def rotorpy_object(cfg: RmpConfig):
    """(the rotorpy trajectory object ``cfg.trajectory`` describes, its duration, its name)."""
    t = cfg.trajectory
    kind = str(t.kind)
    rotorpy_trajectories()
    if kind == "circle":
        from rotorpy.trajectories.circular_traj import ThreeDCircularTraj

        traj = ThreeDCircularTraj(
            center=np.asarray(t.center, dtype=float),
            radius=np.asarray(t.radius, dtype=float),
            freq=np.asarray(t.freq, dtype=float),
            **_yaw(t.yaw),
        )
        return traj, t.duration, "rotorpy's circle (ThreeDCircularTraj)"
    if kind == "lissajous":
        from rotorpy.trajectories.lissajous_traj import TwoDLissajous

        keys = ("A", "B", "a", "b", "delta", "x_offset", "y_offset", "height")
        traj = TwoDLissajous(**{k: float(getattr(t, k)) for k in keys}, **_yaw(t.yaw))
        return traj, t.duration, "rotorpy's Lissajous curve (TwoDLissajous)"
    from rotorpy.trajectories.minsnap import MinSnap

    ends = np.zeros((2, 3)) if t.velocity is None else np.asarray(t.velocity, dtype=float)
    try:
        traj = MinSnap(
            np.asarray(t.points, dtype=float),
            v_avg=t.v_avg,
            v_start=ends[0],
            v_end=ends[1],
            verbose=False,
        )
    except Exception as exc:  # noqa: BLE001 - rotorpy's QP refused the waypoints
        raise UserError(
            f"trajectory=minsnap: rotorpy's MinSnap failed on trajectory.points: {one_line(exc)}"
        ) from None
    if getattr(traj, "null", False):
        raise UserError(
            "trajectory=minsnap: trajectory.points leave no segment longer than 0.1 m (rotorpy's rule)"
        )
    return traj, float(traj.t_keyframes[-1]), "rotorpy's minimum-snap trajectory (MinSnap)"


def build_trajectory(cfg: RmpConfig) -> Trajectory:
    """The reference of ``cfg.trajectory`` (any kind but ``maze``), checked where it is built:
    finite flat outputs, a CSV's columns and rows."""
    t = cfg.trajectory
    kind = str(t.kind)
    if kind in ("circle", "lissajous", "minsnap"):
        traj, duration, name = rotorpy_object(cfg)
        return from_flat_outputs(traj.update, duration, t.knot_dt, name)
    if kind == "waypoints":
        velocity = None if t.velocity is None else np.asarray(t.velocity, dtype=float)
        return through_waypoints(t.times, t.points, velocity, "waypoints")
    return _from_csv(Path(str(t.path)))


def _from_csv(path: Path) -> Trajectory:
    """A CSV of t, x, y, z (and yaw) as a reference: at least 8 rows, t increasing, finite."""
    import pandas as pd

    key = "trajectory.path"
    if not path.is_file():
        raise UserError(f"{key} = {str(path)!r:.120} is not a file")
    try:
        frame = pd.read_csv(path)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError, OSError) as exc:
        raise UserError(f"{key}: {path} is not a CSV table: {one_line(exc)}") from None
    missing = [c for c in ("t", "x", "y", "z") if c not in frame.columns]
    if missing:
        raise UserError(
            f"{key}: {path} has no column '{missing[0]}'; it needs t, x, y, z (and yaw, optional)"
        )
    columns = ["t", "x", "y", "z"] + (["yaw"] if "yaw" in frame.columns else [])
    values = frame[columns].apply(pd.to_numeric, errors="coerce").to_numpy(dtype=float)
    if len(values) < 8:
        raise UserError(f"{key}: {path} has {len(values)} rows; the spline of degree 7 needs at least 8")
    if not np.all(np.isfinite(values)):
        raise UserError(f"{key}: {path} holds a value that is not a finite number")
    if not np.all(np.diff(values[:, 0]) > 0):
        bad = int(np.argmax(np.diff(values[:, 0]) <= 0)) + 1
        raise UserError(f"{key}: {path}: t must increase; row {bad + 1} has t = {values[bad, 0]:g}")
    yaw = values[:, 4] if len(columns) == 5 else None
    return through_samples(values[:, 0], values[:, 1:4], yaw, f"the CSV {path.name}")
