"""Gain sweeps (Section V-A): a grid of configs, run in chunks, scored, checkpointed.

The grid is a product of axes written in Hydra's sweep syntax ("1,5,9", "range(0,5,0.5)").
It is cut into chunks of a fixed size, independent of the number of workers, so every run
sees the same arithmetic whoever computes it; a chunk is one batched simulation per
distinct setting of the keys other than the gains and lambda. Chunks go to worker
processes (or Dask) as plain dicts and come back as rows, which are checkpointed in the
output folder as they arrive.
"""

from __future__ import annotations

import hashlib
import itertools
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Iterable, Optional

import numpy as np
import pandas as pd

from rmp.config.checks import leaves
from rmp.config.schema import RmpConfig, SuccessConfig
from rmp.config.sweep_syntax import parse_axis, raise_limit
from rmp.config.values import canonical_json, plain, replaced, select
from rmp.control.laws import GAIN_KEYS, REGISTRY
from rmp.errors import UserError
from rmp.flights.experiment import Experiment, check, check_memory
from rmp.flights.user import user_modules
from rmp.infra.executors import Mapper, connect
from rmp.output import files
from rmp.output.files import write_csv, write_text
from rmp.output.tables import Output, config_outputs
from rmp.runtime import source_hash

GAIN_AXES = tuple(f"gains.{k}" for k in GAIN_KEYS)
LAMBDA_AXIS = "controller.lam"  # batched like the gains: one simulation for many lambdas
REFERENCE_SECTIONS = ("field", "alt_field", "reference", "maze", "experiment")
METRIC_COLUMNS = (
    "objective",
    "effort_l2",
    "effort_peak_quarter",
    "pos_rms",
    "pos_max",
    "pos_final",
    "pos_max_settled",
    "att_max_settled",
    "vel_rms",
    "min_clearance",
    "stop_time",
)


@dataclass(frozen=True)
class Grid:
    """Axes (dotted config keys) and the points, in Hydra's sweep order (last axis fastest)."""

    axes: tuple[str, ...]
    points: tuple[tuple[float, ...], ...]

    def __len__(self) -> int:
        return len(self.points)


NOT_FLOWN = ("sweep", "study", "tune", "compare", "diagnose")  # sections no flight of a sweep reads


def resolve_key(cfg: RmpConfig, key: str) -> str:
    """The dotted config path an axis names: itself, or the unique key ending in ``.key``."""
    flown = {k: v for k, v in plain(cfg).items() if k not in NOT_FLOWN}
    paths = [path for path, _ in leaves(flown)]
    if key in paths:
        return key
    matches = [p for p in paths if p.endswith("." + key)]
    if len(matches) == 1:
        return matches[0]
    if not matches:
        raise UserError(f"sweep.grid.{key}: no config key '{key}' to sweep")
    raise UserError(f"sweep.grid.{key} is ambiguous; name one of {', '.join(matches)}")


def expand_grid(cfg: RmpConfig) -> Grid:
    """The product of ``cfg.sweep.grid``'s axes, first axis slowest (as Hydra's basic sweeper)."""
    items = list(leaves(dict(cfg.sweep.grid)))
    if not items:
        raise UserError("sweep.grid is empty; give at least one axis, e.g. sweep.grid.kq='1,5,9'")
    axes = tuple(resolve_key(cfg, key) for key, _ in items)
    if len(set(axes)) != len(axes):
        raise UserError(f"sweep.grid names a key twice: {', '.join(axes)}")
    limit = cfg.sweep.max_runs
    values = [parse_axis(key, spec, limit) for key, spec in items]
    size = int(np.prod([len(v) for v in values], dtype=float))
    if size > limit:
        raise UserError(
            f"sweep.grid has {size:.3g} points, about {size * 0.02 / 3600:.3g} h of flights at 20 ms each on "
            f"one core; {raise_limit(limit, size)}"
        )
    return Grid(axes, tuple(itertools.product(*values)))


def judge(status: str, message: str, metrics: dict[str, float], test: SuccessConfig) -> tuple[bool, str]:
    """(success, reason) of one run by ``sweep.success`` (docs/sweep.md)."""
    if status != "ok":
        return False, message
    if metrics["min_clearance"] < test.body_radius:
        return (
            False,
            f"came within {metrics['min_clearance']:.3g} m of a wall (body radius {test.body_radius:g})",
        )
    if metrics["pos_max_settled"] > test.settle_tol:
        return (
            False,
            f"position error {metrics['pos_max_settled']:.3g} m > {test.settle_tol:g} after t = "
            f"{test.settle_time:g} s",
        )
    if metrics["att_max_settled"] > test.settle_att_tol:
        return False, (
            f"attitude error {metrics['att_max_settled']:.3g} > {test.settle_att_tol:g} "
            f"after t = {test.settle_time:g} s"
        )
    if metrics["pos_final"] > test.final_tol:
        return False, f"final position error {metrics['pos_final']:.3g} m > {test.final_tol:g}"
    return True, "ok"


def success_line(status: str, message: str, metrics: dict[str, float], test: SuccessConfig) -> str:
    """Why one run passes or fails the success test (:func:`judge`), in a line with its numbers:
    a run that flies to its end (status ok) may still fail it."""
    ok, reason = judge(status, message, metrics, test)
    cut = status == "ok" and "sim.duration" in message
    if not ok:
        flew = "cut at sim.duration, " if cut else "flew to its end (status ok) but " * (status == "ok")
        return f"{flew}fails the success test (sweep.success): {reason}"
    m, t = metrics, test
    return (
        f"{'cut at sim.duration, ' if cut else ''}passes the success test (sweep.success): final "
        f"position error {m['pos_final']:.3g} m <= {t.final_tol:g}; from t = {t.settle_time:g} s "
        f"position error <= {m['pos_max_settled']:.3g} m (<= {t.settle_tol:g}) and attitude error <= "
        f"{m['att_max_settled']:.3g} (<= {t.settle_att_tol:g}); {m['min_clearance']:.3g} m from a wall at "
        f"the closest (>= {t.body_radius:g})"
    )


def objective_parts(metrics: dict[str, float], effort: str) -> tuple[float, float]:
    """(||u||^2_L2, 1/4 max_t ||u||^2) with ||u||^2 = f^2 + ||tau||^2, or ||tau||^2 (``torque``)."""
    key = "u2" if effort == "thrust_and_torque" else "tau2"
    return metrics[f"{key}_l2"], 0.25 * metrics[f"{key}_peak"]


def run_chunk(task: dict) -> list[dict]:
    """Worker entry point: fly one chunk (its config, checked by :func:`plan`, and its grid
    points) and return its rows."""
    axes, cfg = task["axes"], task["config"]
    test = cfg.sweep.success
    rows: dict[int, dict] = {}
    other = [a for a in axes if a not in GAIN_AXES + (LAMBDA_AXIS,)]
    groups: dict[tuple, list[tuple[int, tuple]]] = {}
    for index, point in zip(task["indices"], task["points"]):
        values = dict(zip(axes, point))
        groups.setdefault(tuple(values[a] for a in other), []).append((index, values))
    for setting, members in groups.items():
        run_cfg = replaced(cfg, dict(zip(other, setting)), check=False) if other else cfg
        gains = np.array([[values.get(a, select(run_cfg, a)) for a in GAIN_AXES] for _, values in members])
        lam = np.array([values[LAMBDA_AXIS] for _, values in members]) if LAMBDA_AXIS in axes else None
        result = Experiment.cached(run_cfg).fly(gains, settle_time=test.settle_time, lam=lam)
        for (index, values), scored in zip(members, score_batch(result, test, str(cfg.sweep.effort))):
            rows[index] = {"index": index, **values} | {k: scored[k] for k in SCORE_COLUMNS}
    return [rows[i] for i in sorted(rows)]


SCORE_COLUMNS = ("success", "reason", "status") + METRIC_COLUMNS


def score_batch(result, test: SuccessConfig, effort: str) -> list[dict]:
    """Per run of ``result``: success and reason by ``test``, status, stop time, the objective
    (NaN where the run fails the test: the objective is defined over the successful runs) and
    its parts, and every metric."""
    rows = []
    for j in range(len(result.status)):
        m = {k: float(v[j]) for k, v in result.metrics.items()}
        ok, reason = judge(result.status[j], result.message[j], m, test)
        l2, peak = objective_parts(m, effort)
        rows.append(
            {
                "success": ok,
                "reason": reason,
                "status": result.status[j],
                "objective": l2 + peak if ok else np.nan,  # no objective for a failed run: nsmallest skips it
                "effort_l2": l2,
                "effort_peak_quarter": peak,
                "stop_time": float(result.t[result.stop[j]]),
            }
            | m
        )
    return rows


def fingerprint(cfg: RmpConfig) -> str:
    """A hash of the resolved config (the sweep section included), of rmp's source and of every
    user module the config's fields import (editing your field invalidates the checkpoints)."""
    digest = hashlib.sha256(canonical_json(cfg))
    digest.update(source_hash().encode())
    for path in user_modules(cfg):
        digest.update(str(path).encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()


@dataclass(frozen=True)
class SweepPlan:
    """What a sweep will run: its config and grid, cut into chunks of sweep.chunk_size."""

    cfg: RmpConfig
    grid: Grid

    @property
    def chunk_size(self) -> int:
        return int(self.cfg.sweep.chunk_size)

    def tasks(self) -> list[dict]:
        out = []
        for start in range(0, len(self.grid), self.chunk_size):
            idx = list(range(start, min(start + self.chunk_size, len(self.grid))))
            points = [list(self.grid.points[i]) for i in idx]
            out.append({"config": self.cfg, "axes": list(self.grid.axes), "indices": idx, "points": points})
        return out


def plan(cfg: RmpConfig) -> SweepPlan:
    """The grid of ``cfg.sweep``, every config it makes checked before anything flies: each
    setting of the keys other than the gains and lambda, with those at their least and largest
    values (the reference built where a setting moves it)."""
    grid = expand_grid(cfg)
    batched = [i for i, a in enumerate(grid.axes) if a in GAIN_AXES + (LAMBDA_AXIS,)]
    other = [i for i in range(len(grid.axes)) if i not in batched]
    moves_reference = any(grid.axes[i].split(".")[0] in REFERENCE_SECTIONS for i in other)
    extremes = [(min(v), max(v)) for v in zip(*grid.points)]
    t_f = None
    for setting in dict.fromkeys(tuple(p[i] for i in other) for p in grid.points):
        for end in (0, 1):
            values = {grid.axes[i]: value for i, value in zip(other, setting)}
            values |= {grid.axes[i]: extremes[i][end] for i in batched}
            probe = replaced(cfg, values)
            fly_reference = end == 0 and (moves_reference or t_f is None)
            curve = check(probe, reference=fly_reference, t_f=None if fly_reference else t_f)
            t_f = curve.t_f if curve is not None else t_f
            size = probe.sweep.chunk_size
            check_memory(
                probe, "sim.control_rate", probe.sim.control_rate, size * (t_f * probe.sim.control_rate + 1)
            )
    return SweepPlan(cfg, grid)


def run(
    sweep: SweepPlan,
    out: Path,
    mapper: Optional[Mapper] = None,
    progress: Optional[Callable[[int, int], None]] = None,
    stale: str = "refuse",
    say: Callable[[str], None] = lambda line: None,
) -> pd.DataFrame:
    """Run the chunks not yet checkpointed in ``out`` with ``mapper`` (default: 2 local
    workers); return the full table in grid order. Checkpoints of another config, rmp version
    or field module are refused (``stale="refuse"``) or discarded (``"restart"``); a checkpoint
    that does not match its record (rows, sha256, grid points) is recomputed, and ``say`` says so."""
    out = Path(out)
    state = out / files.CHECKPOINTS
    stamp = state / files.FINGERPRINT
    key = fingerprint(sweep.cfg) + f":{sweep.chunk_size}"
    pattern = files.CHUNKS
    try:
        found = stamp.read_text(encoding="utf-8").strip() if stamp.exists() else None
    except (OSError, UnicodeDecodeError):  # not a fingerprint rmp wrote: another sweep's
        found = ""
    if found != key and (found is not None or list(state.glob(pattern))):
        if stale != "restart":
            raise UserError(
                f"{out} holds a sweep of another config, rmp version or field module; "
                f"use another --out or remove {out}"
            )
        for old in list(state.glob(pattern)) + list(state.glob(pattern + ".json")):
            old.unlink()
    tasks = sweep.tasks()
    done = {i for i in range(len(tasks)) if _checkpoint_ok(state, i, tasks[i], key, say)}
    if progress:
        progress(sum(len(tasks[i]["indices"]) for i in done), len(sweep.grid))
    todo = [i for i in range(len(tasks)) if i not in done]
    if todo:
        write_text(stamp, key + "\n")
        mapped = (mapper or connect("local"))([tasks[i] for i in todo], run_chunk)
        finished = sum(len(tasks[i]["indices"]) for i in done)
        for j, rows in mapped:
            _checkpoint(state, todo[j], tasks[todo[j]], key, pd.DataFrame(rows))
            finished += len(rows)
            if progress:
                progress(finished, len(sweep.grid))
    table = pd.concat([pd.read_csv(state / files.chunk_csv(i)) for i in range(len(tasks))], ignore_index=True)
    return table.sort_values("index").reset_index(drop=True)


def _task_hash(task: dict) -> str:
    return hashlib.sha256(json.dumps([task["indices"], task["points"]]).encode()).hexdigest()


def _checkpoint(state: Path, i: int, task: dict, key: str, rows: pd.DataFrame) -> None:
    """Chunk i's rows, and beside them its record: row count, sha256, its grid points and the
    fingerprint of the sweep that made it (a chunk copied from another sweep is not reused)."""
    path = write_csv(state / files.chunk_csv(i), rows)
    record = {
        "rows": len(rows),
        "sha256": hashlib.sha256(path.read_bytes()).hexdigest(),
        "task": _task_hash(task),
        "fingerprint": key,
    }
    write_text(state / (files.chunk_csv(i) + ".json"), json.dumps(record) + "\n")


def _checkpoint_ok(state: Path, i: int, task: dict, key: str, say: Callable[[str], None]) -> bool:
    """Whether chunk i's checkpoint is there and matches its record and this sweep; a damaged
    one is removed."""
    path, record_path = state / files.chunk_csv(i), state / (files.chunk_csv(i) + ".json")
    if not path.exists() and not path.is_symlink():
        return False
    if not path.is_file() or path.is_symlink():
        raise UserError(f"{path} is not a checkpoint file (a folder or a link?); remove it to resume")
    try:
        record = json.loads(record_path.read_text(encoding="utf-8"))
        ok = (
            record["sha256"] == hashlib.sha256(path.read_bytes()).hexdigest()
            and record["task"] == _task_hash(task)
            and record["fingerprint"] == key
            and record["rows"] == len(task["indices"]) == len(pd.read_csv(path))
        )
    except (OSError, ValueError, KeyError, TypeError, RecursionError, pd.errors.ParserError):
        ok = False
    if not ok:
        say(f"checkpoint {path} does not match its record: recomputing it")
        path.unlink()
    return ok


def best(table: pd.DataFrame, count: int = 1) -> pd.DataFrame:
    """The ``count`` successful rows of least objective (ties: grid order)."""
    ok = table[table["success"]]
    return ok.sort_values(["objective", "index"], kind="stable").head(count)


def best_yaml(row: pd.Series, axes: Iterable[str], cfg: RmpConfig, source: str) -> str:
    """A gains file for ``rmp simulate --gains FILE``: kR..kOmega; the context they were found
    in (experiment, law, lambda: applied by --gains; the config's sha256 and rmp's version:
    recorded); as provenance (recorded, never applied) the other swept keys of the point."""
    from importlib.metadata import version

    axes = list(axes)
    lines = [f"# best of {source}: objective {row['objective']:.6g}"]
    for axis in GAIN_AXES:
        value = row[axis] if axis in axes else select(cfg, axis)
        lines.append(f"{axis.split('.')[1]}: {float(value)!r}")
    lines += ["context:", f"  experiment: {cfg.experiment.name}", f"  controller: {cfg.controller.name}"]
    if REGISTRY[cfg.controller.name].preconditioned:
        lam = row[LAMBDA_AXIS] if LAMBDA_AXIS in axes else cfg.controller.lam
        lines.append(f"  lam: {float(lam)!r}")
    lines += [
        f"  config_sha256: {hashlib.sha256(canonical_json(cfg)).hexdigest()}",
        f"  rmp_version: {version('rmp')}",
        f"  source: {source}",
        f"  objective: {float(row['objective'])!r}",
    ]
    rest = [a for a in axes if a not in GAIN_AXES + (LAMBDA_AXIS,)]
    if rest:
        lines += ["provenance:"] + [f"  {a}: {float(row[a])!r}" for a in rest]
    return "\n".join(lines) + "\n"


def sweep_outputs(plan, table: pd.DataFrame) -> tuple[dict[Path, Output], pd.DataFrame]:
    """The sweep table, the best gains file and config.yaml; and the best five rows."""
    name = f"{plan.cfg.experiment.name}_{plan.cfg.controller.name}"
    columns = ["index", *plan.grid.axes, "success", "reason", "status", *METRIC_COLUMNS]
    outputs: dict[Path, Output] = {Path(files.sweep_csv(name)): table[columns]}
    top = best(table, 5)
    if len(top):
        outputs[Path(files.best_gains(name))] = best_yaml(
            top.iloc[0], plan.grid.axes, plan.cfg, files.sweep_csv(name)
        )
    outputs |= config_outputs([plan.cfg])
    shown = top[[*plan.grid.axes, "objective", "effort_l2", "effort_peak_quarter", "pos_rms", "pos_final"]]
    return outputs, shown
