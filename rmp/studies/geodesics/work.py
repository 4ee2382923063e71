"""``rmp study geodesics``: where g_lambda-geodesics of the maze field X go as lambda grows (the
remark after eq. g-lambda; docs/studies.md).

From reference.p0 and seeded starts inside the maze, with unit Euclidean speed at each of
``study.geodesics.angles`` to X, each geodesic of g_lambda (rmp.world.geodesics) is flown for
``length`` of arc length or until it leaves the maze, and measured against the integral curve
of X through its start: the distance to it, and the alignment cos(gamma', X) along the way.
X is the metric's field, the same in both experiments: the study runs once. One task per
start, so the tables do not depend on the number of workers.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np
import pandas as pd

from rmp.config.schema import RmpConfig
from rmp.errors import UserError
from rmp.flights.experiment import build_field, build_maze
from rmp.infra.executors import Mapper, Progress, in_order
from rmp.output import files
from rmp.output.tables import walls_frame
from rmp.world.geodesics import distance_to_polyline, geodesic, initial_velocity, integral_curve_polyline
from rmp.world.maze import Maze

CURVE_STEP = 1e-3  # the integral curve's polyline [m]: distances exact to ~step^2 / radius


def starts(cfg: RmpConfig, maze: Maze) -> np.ndarray:
    """reference.p0 and ``starts - 1`` points uniform in the maze's free region, each at least
    ``margin`` from every wall, floor and ceiling (numpy's default_rng(seed))."""
    g = cfg.study.geodesics
    p0 = np.asarray(cfg.reference.p0, dtype=float)
    if maze.clearance(p0[None])[0] <= 0:
        raise UserError(f"reference.p0 = {p0.tolist()} is not inside the maze")
    rng = np.random.default_rng(g.seed)
    lo = np.append(maze.walls.reshape(-1, 2).min(axis=0), maze.z_min)
    hi = np.append(maze.walls.reshape(-1, 2).max(axis=0), maze.z_max)
    found = [p0]
    for _ in range(1000 * g.starts):
        if len(found) == g.starts:
            break
        p = rng.uniform(lo, hi)
        if maze.clearance(p[None])[0] >= g.margin:
            found.append(p)
    if len(found) < g.starts:
        raise UserError(
            f"study.geodesics.margin = {g.margin:g}: no {g.starts - 1} points that far from the walls"
        )
    return np.array(found)


def plan(cfgs: Sequence[RmpConfig]) -> list[dict]:
    """One task per start (the field and maze built here once, to check them)."""
    cfg = cfgs[0]
    maze = build_maze(cfg)
    build_field(cfg, "field", maze)
    return [{"config": cfg, "start": i, "p0": p} for i, p in enumerate(starts(cfg, maze))]


def run_start(task: dict) -> list[dict]:
    """Every angle and lambda from one start: [{"geodesics": a row per geodesic, its sampled path
    under ``path``; "curve": the integral curve through the start, every ``spacing``}]."""
    cfg, p0 = task["config"], task["p0"]
    g = cfg.study.geodesics
    maze = build_maze(cfg)
    field = build_field(cfg, "field", maze)
    reach = 2 * g.length + 1.0  # the nearest curve point to a geodesic point is within 2 length of p0
    curve = integral_curve_polyline(field, p0, reach, CURVE_STEP, g.rtol, g.atol, maze.clearance)
    rows = []
    for angle in g.angles:
        v0 = initial_velocity(field, p0, angle)
        for lam in g.lams:
            path = geodesic(field, lam, p0, v0, g.length, g.spacing, g.rtol, g.atol, maze.clearance)
            X = field(path.p)
            align = (path.v * X).sum(-1) / (np.linalg.norm(path.v, axis=-1) * np.linalg.norm(X, axis=-1))
            distance = distance_to_polyline(path.p, curve)
            rows.append(
                {
                    "start": task["start"],
                    "angle_deg": float(angle),
                    "lam": float(lam),
                    **{f"p0_{a}": float(c) for a, c in zip("xyz", p0)},
                    "end": path.end,
                    "length": float(path.s[-1]),
                    "energy": float(path.energy[0]),
                    "energy_drift": float(np.max(np.abs(path.energy / path.energy[0] - 1.0))),
                    "dist_final": float(distance[-1]),
                    "dist_max": float(distance.max()),
                    "align_final": float(align[-1]),
                    "speed_final": float(np.linalg.norm(path.v[-1])),
                    "path": {
                        "t": path.t,
                        "s": path.s,
                        **{a: path.p[:, i] for i, a in enumerate("xyz")},
                        "distance": distance,
                        "align": align,
                    },
                }
            )
    every = max(1, int(round(g.spacing / CURVE_STEP)))
    curve = {"start": task["start"], **{a: curve[::every, i] for i, a in enumerate("xyz")}}
    return [{"geodesics": rows, "curve": curve}]


def study(
    cfgs: Sequence[RmpConfig], tasks: list[dict], out: Path, mapper: Mapper, progress: Progress = None
) -> dict[Path, object]:
    """The geodesics, their paths, the integral curves through the starts, the summary per angle
    and lambda, and the maze's walls."""
    found = [result[0] for result in in_order(mapper, tasks, run_start, progress)]
    rows = [row for f in found for row in f["geodesics"]]
    key = ["start", "angle_deg", "lam"]
    paths = pd.concat(
        [pd.DataFrame({**{k: r[k] for k in key}, **r.pop("path")}) for r in rows], ignore_index=True
    )
    table = pd.DataFrame(rows)
    return {
        Path(files.GEODESICS): table,
        Path(files.GEODESIC_PATHS): paths,
        Path(files.GEODESIC_CURVES): pd.concat([pd.DataFrame(f["curve"]) for f in found], ignore_index=True),
        Path(files.GEODESICS_SUMMARY): summary(table),
        files.DATA / files.WALLS: walls_frame(build_maze(cfgs[0])),
    }


def summary(table: pd.DataFrame) -> pd.DataFrame:
    """Per angle and lambda over the starts: the median and largest final distance to the
    integral curve, the median |cos(gamma', X)| at the end, the share that ends against X and
    the share that leaves the maze before ``length``."""
    grouped = table.groupby(["angle_deg", "lam"], sort=True)
    return pd.DataFrame(
        {
            "starts": grouped.size(),
            "dist_final_median": grouped["dist_final"].median(),
            "dist_final_max": grouped["dist_final"].max(),
            "abs_align_final_median": grouped["align_final"].apply(lambda a: np.median(np.abs(a))),
            "share_against_X": grouped["align_final"].apply(lambda a: float(np.mean(a < 0))),
            "share_left_maze": grouped["end"].apply(lambda e: float(np.mean(e == "left_maze"))),
            "length_median": grouped["length"].median(),
            "energy_drift_max": grouped["energy_drift"].max(),
        }
    ).reset_index()


def findings(frame: pd.DataFrame) -> list[str]:
    """The summary in sentences, each computed from it: along X and across it, at the smallest
    and largest lambda."""
    lams = sorted(frame["lam"].unique())
    lo, hi = lams[0], lams[-1]
    lines = []
    for angle, part in frame.groupby("angle_deg", sort=True):
        a, b = part[part["lam"] == lo].iloc[0], part[part["lam"] == hi].iloc[0]
        start = "along X" if angle == 0 else f"at {angle:g} deg to X"
        rate = ""
        if len(lams) > 2 and lams[-2] > 0:
            before = part[part["lam"] == lams[-2]].iloc[0].dist_final_median
            order = np.log(before / b.dist_final_median) / np.log(hi / lams[-2])
            rate = f" (as lambda^-{order:.2g} from lambda = {lams[-2]:g})"
        lines.append(
            f"starting {start}: median final distance to the integral curve through the start "
            f"{a.dist_final_median:.3g} m at lambda = {lo:g}, "
            f"{b.dist_final_median:.3g} m at lambda = {hi:g}{rate}; median |cos(gamma', X)| at the end "
            f"{a.abs_align_final_median:.3f} -> {b.abs_align_final_median:.3f}; "
            f"ending against X: {b.share_against_X:.0%} of {int(b.starts)} starts at lambda = {hi:g}"
        )
    drift = frame["energy_drift_max"].max()
    lines.append(f"g_lambda(gamma', gamma') kept to {drift:.1e} relative on every geodesic")
    return lines


def terminal(cfgs, outputs: dict, folder: Path) -> str:
    from rmp.output.terminal import table

    frame = outputs[Path(files.GEODESICS_SUMMARY)]
    shown = frame[
        ["angle_deg", "lam", "starts", "dist_final_median", "abs_align_final_median", "share_against_X"]
    ]
    return "\n".join(
        [
            table(shown, "g_lambda-geodesics against the integral curve of X through their start"),
            *findings(frame),
        ]
    )
