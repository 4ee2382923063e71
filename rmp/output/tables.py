"""Results as pandas DataFrames with the column names of the paper's figures, and the
outputs of one command (tables and texts keyed by their path under the output folder). Nothing
here builds or flies: it turns built references and flown Results into frames and files.

Each stage returns its outputs without writing; :func:`write_outputs` writes them once
everything is computed, so bad input never leaves a half-written folder.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from dataclasses import field as dc_field
from pathlib import Path
from typing import Sequence, Union

import numpy as np
import pandas as pd

from rmp.config.compose import to_yaml
from rmp.output import files
from rmp.sim.result import Result
from rmp.world.fields import SmoothField
from rmp.world.maze import Maze
from rmp.world.reference import IntegralCurve, Reference

Output = Union[pd.DataFrame, str]

# The two experiments' reference CSVs, as the paper's figures name them.


def _xyz(prefix: str, a: np.ndarray) -> dict[str, np.ndarray]:
    return {f"{prefix}_{c}": a[:, i] for i, c in enumerate("xyz")}


def reference_frame(ref: Reference) -> pd.DataFrame:
    """trajectory.csv: t, q_ref_{x,y,z}, and the reference's velocity and acceleration."""
    return pd.DataFrame({"t": ref.t, **_xyz("q_ref", ref.p), **_xyz("v_ref", ref.v), **_xyz("a_ref", ref.a)})


def walls_frame(maze: Maze) -> pd.DataFrame:
    """The maze's walls as maze_walls.csv: one segment x0, y0, x1, y1 per row."""
    return pd.DataFrame(maze.walls, columns=["x0", "y0", "x1", "y1"])


def vector_field_frame(field: SmoothField, maze: Maze, step: float, z: float, region=None) -> pd.DataFrame:
    """vector_field.csv: x, y, u, v on a grid of spacing ``step`` at height z, inside the maze
    (over ``region``, (lo, hi) in xy, where there are no walls) and the field's domain, where
    the field is finite; no rows where no point of the grid is such."""
    lo, hi = (
        region
        if region is not None
        else (maze.walls.reshape(-1, 2).min(axis=0), maze.walls.reshape(-1, 2).max(axis=0))
    )
    gx, gy = np.meshgrid(np.arange(lo[0], hi[0] + step / 2, step), np.arange(lo[1], hi[1] + step / 2, step))
    points = np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, z)], -1)
    points = points[maze.clearance(points) > 0]
    if getattr(field, "bounded", False):
        points = points[field.inside(points)]
    X = np.asarray(field(points), dtype=float).reshape(len(points), 3)
    kept = np.isfinite(X[:, :2]).all(axis=1)  # a user's field may be undefined somewhere
    return pd.DataFrame({"x": points[kept, 0], "y": points[kept, 1], "u": X[kept, 0], "v": X[kept, 1]})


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


def nearest_distance(points: np.ndarray, path: np.ndarray, rows: int = 256) -> np.ndarray:
    """Each of ``points`` (n, 2) its distance to the nearest of ``path`` (m, 2), in blocks of
    ``rows`` points (the distances of one block at a time in memory)."""
    gap = np.empty(len(points))
    for s in range(0, len(points), rows):
        dx = points[s : s + rows, 0, None] - path[None, :, 0]
        dy = points[s : s + rows, 1, None] - path[None, :, 1]
        gap[s : s + rows] = np.sqrt((dx * dx + dy * dy).min(axis=1))
    return gap


def compare_references(a: IntegralCurve, b: IntegralCurve, maze: Maze, dt: float) -> pd.DataFrame:
    """How far apart two references are, per corridor of ``a`` and overall.

    mean |dx|, |dy| and |dp| at equal times on [0, min t_f] (Section V-B's "mean distance
    in x and y"); the mean distance of b's path from a's path, ignoring timing; and the
    largest jerk and snap of each inside the corridor.
    """
    t = np.arange(0.0, min(a.t_f, b.t_f), dt)
    ra, rb = a.sample(t), b.sample(t)
    gap = nearest_distance(rb.p[:, :2], a.position(np.linspace(0.0, a.t_f, 4000))[:, :2])
    d = np.abs(ra.p - rb.p)
    index_a, index_b = maze.corridor_index(ra.p), maze.corridor_index(rb.p)
    rows = []
    for label, ma, mb in [("all", slice(None), slice(None))] + [
        (str(i + 1), index_a == i, index_b == i) for i in range(len(maze.corridors))
    ]:
        if label != "all" and not (ma.any() and mb.any()):
            continue  # a corridor one of the references never enters: nothing to compare
        rows.append(
            {
                "corridor": label,
                "mean_abs_dx": d[ma, 0].mean(),
                "mean_abs_dy": d[ma, 1].mean(),
                "mean_dist": np.linalg.norm(ra.p - rb.p, axis=-1)[ma].mean(),
                "mean_path_gap": gap[mb].mean(),
                "max_jerk_a": np.linalg.norm(ra.jerk[ma], axis=-1).max(),
                "max_jerk_b": np.linalg.norm(rb.jerk[mb], axis=-1).max(),
                "max_snap_a": np.linalg.norm(ra.snap[ma], axis=-1).max(),
                "max_snap_b": np.linalg.norm(rb.snap[mb], axis=-1).max(),
            }
        )
    return pd.DataFrame(rows)


def run_frame(result: Result, i: int) -> pd.DataFrame:
    """Run i's samples up to its stop: t, q_*, pos_err, vel_err, u_norm (= ||tau||), f, ..."""
    s, n = result.series, result.stop[i] + 1
    xyz = "xyz"
    cols = {"t": result.t[:n]}
    cols |= {f"q_{c}": s.p[i, :n, k] for k, c in enumerate(xyz)}
    cols |= {
        "pos_err": np.linalg.norm(s.e_q[i, :n], axis=-1),
        "vel_err": np.linalg.norm(s.e_v[i, :n], axis=-1),
        "u_norm": np.linalg.norm(s.tau[i, :n], axis=-1),
        "f": s.f[i, :n],
    }
    cols |= {f"v_{c}": s.pdot[i, :n, k] for k, c in enumerate(xyz)}
    cols |= {f"omega_{c}": s.Omega[i, :n, k] for k, c in enumerate(xyz)}
    cols |= {f"tau_{c}": s.tau[i, :n, k] for k, c in enumerate(xyz)}
    cols |= {f"r{a + 1}{b + 1}": s.R[i, :n, a, b] for a in range(3) for b in range(3)}
    if s.on is not None:
        cols["precond_on"] = s.on[i, :n].astype(int)
    return pd.DataFrame(cols)


def run_summary(result: Result) -> pd.DataFrame:
    """One row per run: gains, status, message and metrics."""
    g = result.gains
    rows = {
        "kR": g.kR,
        "kq": g.kq,
        "kv": g.kv,
        "kOmega": g.kOmega,
        "status": list(result.status),
        "message": list(result.message),
        "stop_time": result.t[result.stop],
    }
    return pd.DataFrame(rows | {k: v for k, v in result.metrics.items()})


@dataclass(frozen=True)
class Stage:
    """A stage's outputs by relative path, the tables it prints, the references it built
    (by field name), for the stages after it, and its runs' full frames (by law), with the
    content of their summary.json."""

    outputs: dict[Path, Output]
    printed: dict[str, pd.DataFrame]
    curves: dict[str, IntegralCurve] = dc_field(default_factory=dict)
    frames: dict[str, pd.DataFrame] = dc_field(default_factory=dict)
    notes: tuple[str, ...] = ()  # lines printed after the tables
    summary: dict = dc_field(default_factory=dict)


def write_outputs(out: Path, outputs: dict[Path, Output]) -> list[Path]:
    """Write every output under ``out``, all or none (rmp.output.files.write_all); CSV for
    frames, text otherwise. Every path is checked to stay under ``out`` before anything is
    written."""
    paths = {rel: files.under(out, rel) for rel in outputs}
    return files.write_all(
        [
            (
                paths[rel],
                files.csv_bytes(paths[rel], item) if isinstance(item, pd.DataFrame) else item.encode(),
            )
            for rel, item in outputs.items()
        ]
    )


def reference_outputs(cfg, maze: Maze, field: SmoothField, curves: dict, check_memory) -> Stage:
    """The references (both of the maze's, or a trajectory) sampled every reference.csv_dt, the
    quiver grid of X, the walls, the references' comparison and the resolved config, as a
    Stage (``check_memory(key, value, floats)`` refuses samplings too large)."""
    r = cfg.reference
    outputs: dict[Path, Output] = {}
    rows, printed = [], {}
    for name, curve in curves.items():
        check_memory("reference.csv_dt", r.csv_dt, curve.t_f / r.csv_dt * 16)
        ref = curve.sample(curve.grid(r.csv_dt))
        outputs[files.DATA / files.REFERENCE_FILES[name]] = reference_frame(ref)
        rows.append(reference_summary(name, curve, ref, maze))
    region = None
    if not len(maze.walls):  # no maze: the trajectory's extent, and a margin
        p = next(iter(curves.values())).position(next(iter(curves.values())).grid(r.csv_dt))
        margin = getattr(field, "radius", 0.5)
        region = (p[:, :2].min(axis=0) - margin, p[:, :2].max(axis=0) + margin)
        cells = np.prod((region[1] - region[0]) / r.quiver_step + 1)  # before the grid is made
        check_memory("reference.quiver_step", r.quiver_step, cells * 8)
    quiver = vector_field_frame(field, maze, r.quiver_step, r.quiver_z, region)
    if len(quiver):  # else no file (a grid coarser than the maze): the figures draw no arrows
        outputs[files.DATA / files.VECTOR_FIELD] = quiver
    outputs[files.DATA / files.WALLS] = walls_frame(maze)
    printed["references"] = pd.DataFrame(rows)
    if "alt_field" in curves:
        comparison = compare_references(curves["field"], curves["alt_field"], maze, r.csv_dt)
        outputs[files.DATA / files.REFERENCE_COMPARISON] = comparison
        printed["comparison"] = comparison
    outputs |= config_outputs([cfg])
    return Stage(outputs, printed, curves)


def config_outputs(cfgs: Sequence, by: Sequence[str] = ()) -> dict[Path, str]:
    """One resolved config per run, config_{names of by}.yaml (config.yaml alone); each one
    re-runs with ``rmp simulate --config``."""
    return {Path(files.config_yaml("_".join(getattr(cfg, k).name for k in by))): to_yaml(cfg) for cfg in cfgs}


def run_stem(cfg) -> str:
    """The paper's file stem of ``cfg``'s runs, {experiment}_f{f_max:g}_u{tau_max:g}."""
    return files.run_stem(cfg.experiment.name, cfg.saturation.f_max, cfg.saturation.tau_max)


def _run_summary(result: Result) -> dict:
    # None: not measured (a run stopped before its first sample)
    m = {k: float(v[0]) if np.isfinite(v[0]) else None for k, v in result.metrics.items()}
    return {
        "status": result.status[0],
        "message": result.message[0],
        "stop_time": float(result.t[result.stop[0]]),
    } | m


def lower_error_fractions(a: pd.DataFrame, b: pd.DataFrame) -> dict[str, float]:
    """Fraction of the common samples at which run a has the lower position / velocity error."""
    n = min(len(a), len(b))
    return {
        f"{col}_lower_fraction": float(np.mean(a[col].to_numpy()[:n] < b[col].to_numpy()[:n]))
        for col in ("pos_err", "vel_err")
    }


def runs_outputs(
    cfgs: Sequence, results: Sequence[Result], references: Stage, judged: Sequence[str] = ()
) -> Stage:
    """The flown runs of ``cfgs`` (one per law, ``results``) as the paper's CSVs, with the
    references' outputs, summary.json, one config per run and the printed table (its title:
    the experiment, plant and vehicle), and after it each run's line of ``judged`` (its success
    test)."""
    outputs = {k: v for k, v in references.outputs.items() if not files.is_config(k)}
    summary, frames, rows = {}, {}, []
    notes = [f"{cfg.controller.name}: {line}" for cfg, line in zip(cfgs, judged)]
    for cfg, result in zip(cfgs, results):
        frame = run_frame(result, 0)
        stem, name = run_stem(cfg), str(cfg.controller.name)
        outputs[files.DATA / files.run_csv(stem, name, files.TRAJECTORY)] = frame[files.TRAJECTORY_COLUMNS]
        outputs[files.DATA / files.run_csv(stem, name, files.ERRORS)] = frame[
            files.ERROR_COLUMNS + [c for c in ("precond_on",) if c in frame]
        ]
        frames[name] = frame
        gains = {k: float(getattr(cfg.gains, k)) for k in ("kR", "kq", "kv", "kOmega")}
        summary[name] = {"gains": gains} | _run_summary(result)
        lam = cfg.controller.lam
        status = result.status[0] + (" (cut at sim.duration)" if "sim.duration" in result.message[0] else "")
        rows.append(
            {"controller": name, **gains, "lam": 0.0 if lam is None else float(lam)}
            | {k: v for k, v in summary[name].items() if k != "gains"}
            | {"status": status}
        )
        if "precond_on" in frame:
            notes.append(_switches(name, frame))
    if "euclidean" in frames and len(frames) > 1:
        # each law against the Euclidean one; the Euclidean against the preconditioned (or the other)
        rival = (
            "preconditioned" if "preconditioned" in frames else next(n for n in frames if n != "euclidean")
        )
        summary["comparison"] = {
            name: lower_error_fractions(frame, frames["euclidean" if name != "euclidean" else rival])
            for name, frame in frames.items()
        }
    outputs[Path(files.SUMMARY)] = json.dumps(summary, indent=2, allow_nan=False) + "\n"
    outputs |= config_outputs(cfgs, ("experiment", "controller"))
    columns = ["controller", "kR", "kq", "kv", "kOmega", "lam", "status", "pos_rms", "pos_max", "pos_final"]
    table = pd.DataFrame(rows)[columns + ["vel_rms", "u2_l2", "u2_peak"]]
    return Stage(outputs, {_flown(cfgs[0]): table}, references.curves, frames, tuple(notes), summary)


def _flown(cfg) -> str:
    """The runs' table's title: the experiment, the plant and the vehicle they flew."""
    kind = str(cfg.plant.kind)
    body = (
        "the paper's rigid body"
        if kind == "ideal"
        else f"rotorpy's {cfg.vehicle.name} (vehicle={cfg.vehicle.name})"
    )
    return f"runs: experiment={cfg.experiment.name}, plant={kind}: {body}"


def _switches(name: str, frame: pd.DataFrame) -> str:
    """When the hybrid law's preconditioner switched, in words."""
    on = frame["precond_on"].to_numpy()
    changed = np.flatnonzero(on[1:] != on[:-1])
    if not len(changed):
        return f"{name}: the preconditioner never switched on"
    t = frame["t"].to_numpy()[1:]
    return f"{name}: the preconditioner switched " + ", ".join(
        f"{'on' if on[i + 1] else 'off'} at t = {t[i]:.3f} s" for i in changed
    )
