"""The lambda study (docs/studies.md): lambda at fixed gains, and jointly with the gain grid.

Both are sweeps in the sense of :mod:`rmp.studies.sweep`: fixed chunks of runs, sent as
plain dicts to worker processes, checkpointed, and identical whoever computes them.
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable, Optional, Sequence

import numpy as np
import pandas as pd
from omegaconf import DictConfig, OmegaConf

from rmp.errors import UserError
from rmp.output import files
from rmp.studies.executors import Mapper
from rmp.studies.sweep import GAIN_AXES, LAMBDA_AXIS, SweepPlan, best, plan
from rmp.studies.sweep import run as run_sweep

Progress = Optional[Callable[[int, int], None]]  # (runs done, runs in all)


def _with_grid(cfg: DictConfig, axes: dict[str, str], keep_gain_grid: bool) -> DictConfig:
    """``cfg`` whose sweep grid is ``axes`` (after the gain grid when ``keep_gain_grid``)."""
    container = OmegaConf.to_container(cfg, resolve=True)
    grid = dict(container["sweep"].get("grid") or {}) if keep_gain_grid else {}
    container["sweep"]["grid"] = {**axes, **grid}
    container["sweep"]["chunk_size"] = (
        cfg.study.lam.chunk_size if not keep_gain_grid else cfg.sweep.chunk_size
    )
    merged = OmegaConf.create(container)
    OmegaConf.set_readonly(merged, True)
    return merged


def lambda_plans(cfgs: Sequence[DictConfig]) -> list[tuple[str, str, SweepPlan]]:
    """(experiment, kind, plan) of the lambda study, validated before anything runs: kind
    ``curve`` is lambda at the configured gains, ``joint`` lambda times the gain grid."""
    plans = []
    for cfg in cfgs:
        if cfg.controller.name == "euclidean":
            raise UserError(
                "the lambda study needs controller=preconditioned or controller=hybrid; got euclidean"
            )
        e = cfg.experiment.name
        plans.append(
            (e, "curve", plan(_with_grid(cfg, {LAMBDA_AXIS: cfg.study.lam.curve}, keep_gain_grid=False)))
        )
        if cfg.study.lam.joint not in (None, ""):
            plans.append(
                (e, "joint", plan(_with_grid(cfg, {LAMBDA_AXIS: cfg.study.lam.joint}, keep_gain_grid=True)))
            )
    return plans


def lambda_study(
    cfgs: Sequence[DictConfig],
    plans: list[tuple[str, str, SweepPlan]],
    out: Path,
    mapper: Mapper,
    progress: Progress = None,
) -> dict[Path, object]:
    """Run the :func:`lambda_plans` of ``cfgs`` (checkpoints under ``out``/sweeps); return the tables to
    write."""
    parts: dict[str, list[pd.DataFrame]] = {"curve": [], "joint": []}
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
        gains = {} if kind == "joint" else {a: float(OmegaConf.select(cfg, a)) for a in GAIN_AXES}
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
    return outputs


def _tidy(table: pd.DataFrame) -> pd.DataFrame:
    """lam and the gains by their short names, first; the grid index dropped."""
    table = table.rename(columns={LAMBDA_AXIS: "lam", **{a: a.split(".")[1] for a in GAIN_AXES}})
    first = ["experiment", "controller", "lam", *(a.split(".")[1] for a in GAIN_AXES)]
    return table[first + [c for c in table.columns if c not in first + ["index"]]]
