"""The lambda study (docs/studies.md): lambda at fixed gains, and jointly with the gain grid.

Both are sweeps in the sense of :mod:`rmp.infra.sweep`: fixed chunks of runs, sent as
plain dicts to worker processes, checkpointed, and identical whoever computes them.
"""

from __future__ import annotations

from pathlib import Path
from typing import Optional, Sequence

import numpy as np
import pandas as pd

from rmp.config.schema import RmpConfig
from rmp.config.values import replaced, select
from rmp.errors import UserError
from rmp.infra import paired as pr
from rmp.infra.executors import Mapper, Progress
from rmp.infra.sweep import GAIN_AXES, LAMBDA_AXIS, SweepPlan, best
from rmp.infra.sweep import plan as sweep_plan
from rmp.infra.sweep import run as run_sweep
from rmp.output import files


def _with_grid(cfg: RmpConfig, axes: dict[str, str], keep_gain_grid: bool, refine: int = 1) -> RmpConfig:
    """``cfg`` whose sweep grid is ``axes`` (after the gain grid when ``keep_gain_grid``), at
    ``refine`` times the control rate."""
    grid = dict(cfg.sweep.grid) if keep_gain_grid else {}
    return replaced(
        cfg,
        {
            "sim.control_rate": cfg.sim.control_rate * refine,
            "sweep.grid": {**axes, **grid},
            "sweep.chunk_size": cfg.study.lam.chunk_size if not keep_gain_grid else cfg.sweep.chunk_size,
        },
    )


def plan(cfgs: Sequence[RmpConfig]) -> list[tuple[str, str, SweepPlan]]:
    """(experiment, kind, plan) of the lambda study, validated before anything runs: kind
    ``curve`` is lambda at the configured gains, ``joint`` lambda times the gain grid, and
    ``joint_fine`` the same at compare.refine times the control rate, for the map's measured
    band (compare.band=paired or sum)."""
    plans = []
    for cfg in cfgs:
        if cfg.controller.name == "euclidean":
            raise UserError(
                "the lambda study needs controller=preconditioned or controller=hybrid; got euclidean"
            )
        e = cfg.experiment.name
        plans.append(
            (
                e,
                "curve",
                sweep_plan(_with_grid(cfg, {LAMBDA_AXIS: cfg.study.lam.curve}, keep_gain_grid=False)),
            )
        )
        if cfg.study.lam.joint not in (None, ""):
            band = pr.band_rule(cfg.compare)
            for kind, refine in [("joint", 1)] + ([("joint_fine", band.refine)] if band.measured else []):
                grid = {LAMBDA_AXIS: cfg.study.lam.joint}
                plans.append((e, kind, sweep_plan(_with_grid(cfg, grid, keep_gain_grid=True, refine=refine))))
    return plans


def study(
    cfgs: Sequence[RmpConfig],
    plans: list[tuple[str, str, SweepPlan]],
    out: Path,
    mapper: Mapper,
    progress: Progress = None,
) -> dict[Path, object]:
    """Run the :func:`plan` of ``cfgs`` (checkpoints under ``out``/sweeps); return the tables to
    write."""
    parts: dict[str, list[pd.DataFrame]] = {"curve": [], "joint": [], "joint_fine": []}
    best_rows = []
    total, before = sum(len(p.grid) for *_, p in plans), 0
    for e, kind, sweep in plans:
        table = run_sweep(
            sweep,
            out / "sweeps" / f"lambda_{kind}_{e}",
            mapper,
            stale="restart",
            progress=None if progress is None else (lambda d, n, b=before: progress(b + d, total)),
        )
        before += len(sweep.grid)
        cfg = sweep.cfg
        gains = {} if kind != "curve" else {a: float(select(cfg, a)) for a in GAIN_AXES}
        parts[kind].append(table.assign(experiment=e, controller=cfg.controller.name, **gains))
        if kind == "joint":
            for lam, rows in table.groupby(LAMBDA_AXIS, sort=True):
                top = best(rows)
                pick = top.iloc[0] if len(top) else None
                best_rows.append(
                    {"experiment": e, "lam": lam, "successes": int(rows["success"].sum()), "runs": len(rows)}
                    | {a.split(".")[1]: (np.nan if pick is None else pick[a]) for a in GAIN_AXES}
                    | {
                        k: (np.nan if pick is None else pick[k])
                        for k in ("objective", "effort_l2", "pos_rms", "pos_final")
                    }
                )
    outputs: dict[Path, object] = {}
    for kind, name in (("curve", files.LAMBDA_STUDY), ("joint", files.LAMBDA_JOINT)):
        if parts[kind]:
            outputs[Path(name)] = _tidy(pd.concat(parts[kind], ignore_index=True))
    if best_rows:
        outputs[Path(files.LAMBDA_JOINT_BEST)] = pd.DataFrame(best_rows)  # empty cells where none succeeded
    if parts["joint"]:
        rule = pr.band_rule(cfgs[0].compare)
        fine = pd.concat(parts["joint_fine"], ignore_index=True) if parts["joint_fine"] else None
        outputs |= lambda_map(pd.concat(parts["joint"], ignore_index=True), fine, rule)
    return outputs


MAP_MEASURES = {  # the sweep table's column of each measure of rmp.infra.paired
    "pos_rms": "pos_rms",
    "vel_rms": "vel_rms",
    "pos_settled": "pos_max_settled",
    "u2_l2": "effort_l2",
    "u2_peak": "effort_peak_quarter",
    "success": "success",
}


def _measures(row) -> dict:
    out = {name: float(row[column]) for name, column in MAP_MEASURES.items()}
    return out | {"u2_peak": 4 * out["u2_peak"], "status": row["status"]}


def lambda_map(joint: pd.DataFrame, fine: Optional[pd.DataFrame], rule) -> dict[Path, pd.DataFrame]:
    """Every (lambda > 0, gains) of the joint sweep against lambda = 0 at the same gains, every
    measure judged with ``rule``'s band (rmp.infra.paired), and where on the map each falls:
    better in tracking, in effort, in both, tied, a trade-off, worse, failed."""
    keys = ["experiment", *GAIN_AXES]
    index = {tuple(r[k] for k in keys) + (r[LAMBDA_AXIS],): r for _, r in joint.iterrows()}
    refined = (
        {} if fine is None else {tuple(r[k] for k in keys) + (r[LAMBDA_AXIS],): r for _, r in fine.iterrows()}
    )
    long, points = [], []
    for key, row in index.items():
        lam = key[-1]
        base = index.get(key[:-1] + (0.0,))
        if lam == 0 or base is None:
            continue
        fa, fb = (refined.get(key), refined.get(key[:-1] + (0.0,))) if fine is not None else (None, None)
        rows, kinds = pr.judge_pair(
            rule,
            _measures(row),
            _measures(base),
            None if fa is None else _measures(fa),
            None if fb is None else _measures(fb),
        )
        head = {"experiment": key[0], "lam": lam} | {a.split(".")[1]: v for a, v in zip(GAIN_AXES, key[1:-1])}
        head |= {"status": row["status"], "base_status": base["status"]}
        long += [head | r for r in rows]
        points.append(head | kinds | {"category": pr.category(kinds)})
    points = pd.DataFrame(points)
    counts = (
        points.groupby(["experiment", "lam"])["category"].value_counts().unstack(fill_value=0)
        if len(points)
        else pd.DataFrame()
    )
    summary = (
        counts.reindex(columns=list(pr.CATEGORIES), fill_value=0).reset_index() if len(points) else counts
    )
    return {
        Path(files.LAMBDA_MAP): pd.DataFrame(long),
        Path(files.LAMBDA_MAP_POINTS): points,
        Path(files.LAMBDA_MAP_SUMMARY): summary,
    }


def _tidy(table: pd.DataFrame) -> pd.DataFrame:
    """lam and the gains by their short names, first; the grid index dropped."""
    table = table.rename(columns={LAMBDA_AXIS: "lam", **{a: a.split(".")[1] for a in GAIN_AXES}})
    first = ["experiment", "controller", "lam", *(a.split(".")[1] for a in GAIN_AXES)]
    return table[first + [c for c in table.columns if c not in first + ["index"]]]


def terminal(cfgs, outputs: dict, folder: Path) -> str:
    """The lambda curve at the configured gains, as a table."""
    from rmp.output.terminal import table

    frame = outputs[Path(files.LAMBDA_STUDY)]
    return table(frame[["experiment", "lam", "success", "pos_rms", "effort_l2", "objective"]])
