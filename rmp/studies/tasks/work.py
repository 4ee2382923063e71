"""``rmp study tasks``: the paired ablation over many drawn tasks, and the task features that
predict its answer (docs/studies.md, "When does it help, in general?").

Task j is drawn from numpy's default_rng([seed, j]) alone: a family (rotorpy's circle and
ellipse of random size, one or two laps; a spline through random waypoints; the paper's maze
curves at a random field speed), the exact case (X built from the reference itself: the
reference is an integral curve of X) or, with probability ``inexact_share``, the inexact one
(X built from the reference moved by up to ``shift`` of the tube's radius with its speed off
by up to ``speed_error``; the maze's other curve), and a start moved off the reference by up
to ``offset`` of the radius. Every task flies lambda = 0 and each of ``lams`` at the same
gains, at the configured rate and at compare.refine times it, so that each difference is
judged against its own numerical error (rmp.infra.paired). Its features are measured on the
built experiment: the misalignment of the reference's velocity and X along it, the
reference's speed and curvature, and the thrust margin the reference leaves.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Sequence

import numpy as np
import pandas as pd

from rmp.config.compose import with_groups
from rmp.config.schema import RmpConfig, TasksConfig
from rmp.config.values import canonical_json, replaced
from rmp.control.laws import GAIN_KEYS
from rmp.errors import UserError, one_line
from rmp.flights.experiment import Experiment
from rmp.flights.trajectories import build_trajectory
from rmp.infra import paired as pr
from rmp.infra.executors import Mapper, Progress
from rmp.infra.sweep import score_batch
from rmp.infra.verdicts import settings
from rmp.output.files import write_text
from rmp.runtime import source_hash
from rmp.studies.tasks import predictor
from rmp.world.tube import REACH_SHARE, TubeField, alignment, reach

START = {"experiment.initial.velocity": "reference", "experiment.initial.attitude": "desired"}
START |= {"experiment.initial.rates": "desired"}
MAZE_SCALE = 0.125  # [m]: a maze task's start offset is ``offset`` times this (0.05 m at the default)


def _unit(rng) -> np.ndarray:
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def draw(t: TasksConfig, j: int) -> dict:
    """Task j: its family, case and reference's parameters, and the perturbations as shares of
    the tube's radius (made lengths in :func:`task_config`), from default_rng([seed, j])."""
    rng = np.random.default_rng([t.seed, j])
    family = str(t.families[rng.integers(len(t.families))])
    inexact = bool(rng.uniform() < t.inexact_share)
    task = {"task": j, "family": family, "case": "inexact" if inexact else "exact"}
    laps = int(rng.integers(1, 3))
    if family == "circle":
        task |= {"radius": rng.uniform(0.4, 1.5), "laps": laps}
    elif family == "lissajous":
        a = rng.uniform(0.6, 1.5)
        task |= {"A": a, "B": a * rng.uniform(0.5, 1.0), "laps": laps}
    elif family == "waypoints":
        length = rng.uniform(1.5, 5.0)
        task |= {
            "length": length,
            "lateral": rng.normal(0.0, 0.3, 3).tolist(),
            "rise": rng.normal(0.0, 0.1, 3).tolist(),
        }
    else:
        task |= {"v0": rng.uniform(0.35, 0.65)}
    task |= {"shift": rng.uniform(0, t.shift) if inexact else 0.0, "shift_dir": _unit(rng).tolist()}
    task |= {"speed": 1.0 + (rng.uniform(-t.speed_error, t.speed_error) if inexact else 0.0)}
    return task | {"offset": rng.uniform(0, t.offset), "offset_dir": _unit(rng).tolist()}


def _reference_keys(t: TasksConfig, task: dict) -> dict:
    """The trajectory's keys of a task (a closed curve flown for whole laps in ``duration``)."""
    duration = t.duration
    f = task.get("laps", 1) / duration
    if task["family"] == "circle":
        r = task["radius"]
        return {
            "trajectory.radius": [r, r, 0.0],
            "trajectory.freq": [f, f, 0.0],
            "trajectory.duration": t.duration,
        }
    if task["family"] == "lissajous":
        w = 2 * np.pi * f
        keys = {"trajectory.A": task["A"], "trajectory.B": task["B"], "trajectory.a": w, "trajectory.b": w}
        return keys | {"trajectory.duration": duration}
    x = np.linspace(0.0, task["length"], 5)
    y, z = np.r_[0.0, task["lateral"], 0.0], 1.0 + np.r_[0.0, task["rise"], 0.0]
    points = np.stack([x, y, z], -1).tolist()
    return {"trajectory.times": np.linspace(0.0, duration, 5).tolist(), "trajectory.points": points}


def task_config(cfg: RmpConfig, task: dict) -> RmpConfig:
    """The config that flies ``task`` (``cfg``'s law, gains, plant and rates), its tube radius
    measured on its reference (REACH_SHARE of the reach) so that the shift and the start's
    offset are lengths inside it."""
    t = cfg.study.tasks
    common = START | {"sim.duration": t.duration, "sim.horizon_block": t.horizon_block}
    if task["family"] == "maze":
        base = with_groups(cfg, {"experiment": task["case"]})
        offset = np.asarray(task["offset_dir"]) * [1.0, 1.0, 0.0] * task["offset"] * MAZE_SCALE
        return replaced(base, common | {"field.v0": task["v0"], "experiment.initial.offset": offset.tolist()})
    base = with_groups(cfg, {"trajectory": task["family"], "field": "tube"})
    probe = replaced(base, _reference_keys(t, task))
    path = TubeField.around(build_trajectory(probe), 0.0, 1.0, extend=float(probe.field["extend"]))
    radius = REACH_SHARE * reach(path).radius
    shift = np.asarray(task["shift_dir"]) * task["shift"] * radius
    offset = np.asarray(task["offset_dir"]) * task["offset"] * radius
    keys = {"field.radius": radius, "field.shift": shift.tolist(), "field.speed": task["speed"]}
    keys |= {"experiment.initial.offset": offset.tolist(), "controller.max_misalignment": None}
    return replaced(probe, common | keys)


def features(experiment: Experiment) -> dict:
    """What the answer may depend on, measured along the reference every 10 ms: the angle
    between p_r' and X(p_r) (largest and mean) [deg], the speed |p_r'| (mean) [m/s], the
    curvature |p' x p''|/|p'|^3 (largest) [1/m], and the thrust margin 1 - max |p_r'' + g e3|
    / f_max that the reference leaves the controller on its plant (a vehicle's own limit)."""
    curve, ctrl = experiment.curve, experiment.flown_controller()
    t = curve.grid(0.01)
    ref = curve.sample(t)
    angle = alignment(experiment.field, curve, t)
    speed = np.linalg.norm(ref.v, axis=-1)
    bend = np.linalg.norm(np.cross(ref.v, ref.a), axis=-1) / np.maximum(speed, 1e-9) ** 3
    thrust = np.linalg.norm(ref.a + ctrl.gravity * np.array([0.0, 0.0, 1.0]), axis=-1)
    return {
        "misalignment_max": float(angle.max()),
        "misalignment_mean": float(angle.mean()),
        "speed_mean": float(speed.mean()),
        "curvature_max": float(bend[speed > 1e-6].max()) if (speed > 1e-6).any() else 0.0,
        "thrust_margin": float(1.0 - thrust.max() / ctrl.saturation.f_max),
    }


def plan(cfgs: Sequence[RmpConfig]) -> list[dict]:
    """The tasks in chunks of ``chunk_size``, each with its experiment and start built and
    checked here, before anything flies (a task they refuse is kept, with its reason, and not
    flown)."""
    cfg = cfgs[0]
    if cfg.controller.name == "euclidean":
        raise UserError(
            "rmp study tasks flies the preconditioner against λ = 0: use controller=preconditioned"
        )
    t = cfg.study.tasks
    s = settings(cfg)
    rates = (1, s.band.refine) if s.band.measured else (1,)
    tasks = []
    for j in range(t.count):
        task = draw(t, j)
        try:
            task_cfg = task_config(cfg, task)
            experiment = Experiment.cached(task_cfg)  # what a flight would refuse: the world, the start
            experiment.start(experiment.gains)
        except UserError as exc:
            task_cfg, task = None, task | {"refused": one_line(exc)}
        tasks.append({"task": task, "config": task_cfg})
    size = t.chunk_size
    return [{"tasks": tasks[i : i + size], "rates": rates} for i in range(0, len(tasks), size)]


def run_chunk(chunk: dict) -> list[dict]:
    """Worker entry point: every task of the chunk at lambda = 0 and each lambda, the same
    gains, at each rate; a row per flight, with the task's features."""
    rows = []
    for item in chunk["tasks"]:
        task, cfg = item["task"], item["config"]
        head = {k: task[k] for k in ("task", "family", "case")}
        if cfg is None:
            rows.append(head | {"refine": 1, "lam": 0.0, "status": "refused", "reason": task["refused"]})
            continue
        t, test = cfg.study.tasks, cfg.sweep.success
        lams = np.array([0.0, *sorted(set(map(float, t.lams)))])
        gains = np.tile([getattr(cfg.gains, k) for k in GAIN_KEYS], (len(lams), 1))
        found = features(Experiment.cached(cfg))
        for refine in chunk["rates"]:
            rate_cfg = (
                cfg
                if refine == 1
                else replaced(cfg, {"sim.control_rate": cfg.sim.control_rate * refine}, check=False)
            )
            result = Experiment.cached(rate_cfg).fly(
                gains, settle_time=test.settle_time, lam=lams, record=False
            )
            for lam, score in zip(lams, score_batch(result, test, "thrust_and_torque")):
                rows.append(head | found | {"refine": refine, "lam": float(lam)} | score)
    return rows


def study(
    cfgs: Sequence[RmpConfig], chunks: list[dict], out: Path, mapper: Mapper, progress: Progress = None
) -> dict:
    """Fly the chunks and build the tables: the tasks with their features, every flight, the
    paired differences, the shares with intervals and effect sizes per lambda and measure, the
    features' rank correlations and the threshold rule with its held-out accuracy."""
    from rmp.studies.tasks import TABLES

    state = Path(out) / STATE
    keys = [chunk_key(c) for c in chunks]
    found = {i: rows for i in range(len(chunks)) if (rows := _kept(state, i, keys[i])) is not None}
    total = sum(len(c["tasks"]) for c in chunks)
    done = sum(len(chunks[i]["tasks"]) for i in found)
    todo = [i for i in range(len(chunks)) if i not in found]
    for j, rows in mapper([chunks[i] for i in todo], run_chunk):
        i = todo[j]
        record = json.dumps({"key": keys[i], "rows": rows}, sort_keys=True)
        write_text(state / f"chunk_{i:05d}.json", record)
        found[i] = json.loads(record)["rows"]  # as a resumed run reads it: the same bytes either way
        done += len(chunks[i]["tasks"])
        if progress:
            progress(done, total)
    flights = pd.DataFrame([row for i in sorted(found) for row in found[i]], columns=_columns(found))
    cfg = cfgs[0]
    tasks = pd.DataFrame([item["task"] for c in chunks for item in c["tasks"]])
    paired = paired_table(flights, pr.band_rule(cfg.compare))
    shares = predictor.shares(paired)
    rules = predictor.rules(paired, tasks, flights, cfg.study.tasks)
    return {
        Path(TABLES["tasks"]): tasks_table(tasks, flights),
        Path(TABLES["flights"]): flights,
        Path(TABLES["paired"]): paired,
        Path(TABLES["shares"]): shares,
        Path(TABLES["predictor"]): rules,
        Path(TABLES["report"]): predictor.report(shares, rules, cfg.study.tasks),
    }


STATE = ".tasks"  # the finished chunks, each with the key of what it flew


def chunk_key(chunk: dict) -> str:
    """What a chunk's rows depend on: its tasks, their configs, the rates and rmp's source."""
    digest = hashlib.sha256(source_hash().encode())
    digest.update(json.dumps(chunk["rates"]).encode())
    for item in chunk["tasks"]:
        digest.update(json.dumps(item["task"], sort_keys=True).encode())
        digest.update(b"refused" if item["config"] is None else canonical_json(item["config"]))
    return digest.hexdigest()


def _kept(state: Path, i: int, key: str) -> list | None:
    """Chunk i's rows from an earlier run when its record holds ``key``, else None (a damaged,
    foreign or stale record is flown again)."""
    path = state / f"chunk_{i:05d}.json"
    try:
        record = json.loads(path.read_text(encoding="utf-8"))
        return record["rows"] if record["key"] == key and isinstance(record["rows"], list) else None
    except (OSError, ValueError, KeyError, TypeError, RecursionError):
        return None


def _columns(found: dict) -> list[str]:
    """The flights' columns in the order a row is made, whichever chunk comes first."""
    columns: dict = {}
    for i in sorted(found):
        for row in found[i]:
            columns |= dict.fromkeys(row)
    return list(columns)


def tasks_table(tasks: pd.DataFrame, flights: pd.DataFrame) -> pd.DataFrame:
    """One row per task: what was drawn, its features and whether it was refused."""
    measured = flights[(flights["refine"] == 1) & (flights["lam"] == 0)].set_index("task")
    shown = tasks.drop(columns=["shift_dir", "offset_dir", "lateral", "rise"], errors="ignore")
    for name in predictor.FEATURES:
        shown[name] = shown["task"].map(measured[name]) if name in measured else np.nan
    if "refused" not in shown:
        shown["refused"] = ""
    return shown.fillna({"refused": ""})


def paired_table(flights: pd.DataFrame, rule: pr.BandRule) -> pd.DataFrame:
    """Per task, lambda and measure: the difference at lambda against lambda = 0, its band and
    verdict (failed where a side failed; a refused task has none)."""
    flown = flights[flights["status"] != "refused"]
    by = {(r["task"], r["refine"], r["lam"]): r for _, r in flown.iterrows()}
    rows = []
    for (task, refine, lam), row in by.items():
        if refine != 1 or lam == 0:
            continue
        base, fine, fine_base = (
            by[task, 1, 0.0],
            by.get((task, rule.refine, lam)),
            by.get((task, rule.refine, 0.0)),
        )
        pair = (None, None) if fine is None else (pr.row_measures(fine), pr.row_measures(fine_base))
        judged, _ = pr.judge_pair(rule, pr.row_measures(row), pr.row_measures(base), *pair)
        head = {"task": task, "family": row["family"], "case": row["case"], "lam": lam}
        head |= {"status": row["status"], "base_status": base["status"]}
        rows += [head | r for r in judged]
    return pd.DataFrame(rows)


def terminal(cfgs, outputs: dict, folder: Path) -> str:
    from rmp.output.terminal import table
    from rmp.studies.tasks import TABLES

    shares = outputs[Path(TABLES["shares"])]
    shown = shares[shares["family"] == "all"][
        [
            "lam",
            "measure",
            "tasks",
            "share_better",
            "share_negligible",
            "share_tie",
            "share_worse",
            "share_failed",
        ]
    ]
    head = outputs[Path(TABLES["report"])].split("\n\n")[1]
    return "\n".join(
        [table(shown, "share of tasks, per lambda and measure (95 % intervals in tasks_shares.csv)"), head]
    )
