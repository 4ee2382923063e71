"""The stages of the experiment as functions of composed configs.

Each stage returns its outputs (tables and texts keyed by their path under the output
folder) without writing; :func:`write_outputs` writes them once everything is computed,
so bad input never leaves a half-written folder.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Optional, Sequence, Union

import numpy as np
import pandas as pd
from omegaconf import DictConfig, OmegaConf

from rmp.config import to_yaml
from rmp.control import Gains
from rmp.errors import UserError
from rmp.io import write_csv, write_text
from rmp.settings import (
    build_controller,
    build_gains,
    build_initial_state,
    build_maze,
    build_reference,
    build_sim,
    reference_name,
    reference_options,
)
from rmp.simulate import Result, simulate
from rmp.tables import compare_references, reference_frame, reference_summary, vector_field_frame

Output = Union[pd.DataFrame, str]

# The two experiments' reference CSVs, as the paper's figures name them.
REFERENCE_FILES = {"field": "trajectory.csv", "alt_field": "inexact_trajectory.csv"}
TRAJECTORY_COLUMNS = ["t", "q_x", "q_y", "q_z"] + [f"r{i}{j}" for i in (1, 2, 3) for j in (1, 2, 3)]
ERROR_COLUMNS = ["t", "pos_err", "vel_err", "u_norm", "f"]


@dataclass(frozen=True)
class Stage:
    """A stage's outputs by relative path, and the tables it prints."""

    outputs: dict[Path, Output]
    printed: dict[str, pd.DataFrame]


def write_outputs(out: Path, outputs: dict[Path, Output]) -> list[Path]:
    """Write every output atomically under ``out``; CSV for frames, text otherwise."""
    return [
        write_csv(Path(out) / rel, item) if isinstance(item, pd.DataFrame) else write_text(Path(out) / rel, item)
        for rel, item in outputs.items()
    ]


def reference_stage(cfg: DictConfig) -> Stage:
    """Both references, the quiver grid of X, their comparison and the resolved config."""
    maze = build_maze(cfg)
    options = reference_options(cfg)
    curves = {name: build_reference(cfg, name, maze) for name in REFERENCE_FILES}
    outputs: dict[Path, Output] = {}
    rows = []
    for name, curve in curves.items():
        ref = curve.sample(curve.grid(options["csv_dt"]))
        outputs[Path("data") / REFERENCE_FILES[name]] = reference_frame(ref)
        rows.append(reference_summary(name, curve, ref, maze))
    outputs[Path("data") / "vector_field.csv"] = vector_field_frame(
        curves["field"].field, maze, options["quiver_step"], options["quiver_z"]
    )
    outputs[Path("data") / "maze_walls.csv"] = pd.DataFrame(maze.walls, columns=["x0", "y0", "x1", "y1"])
    comparison = compare_references(curves["field"], curves["alt_field"], maze, options["csv_dt"])
    outputs[Path("data") / "reference_comparison.csv"] = comparison
    outputs[Path("config.yaml")] = to_yaml(cfg)
    return Stage(outputs, {"references": pd.DataFrame(rows), "comparison": comparison})


def run_prefix(cfg: DictConfig) -> str:
    """{experiment}_f{fmax:g}_u{taumax:g}_{controller}, the paper's file stem."""
    s = cfg.saturation
    return f"{cfg.experiment.name}_f{s.f_max:g}_u{s.tau_max:g}_{cfg.controller.name}"


def closed_loop(cfg: DictConfig) -> Result:
    """One controller of ``cfg`` on its experiment's reference, with ``cfg.gains``."""
    return closed_loop_batch(cfg, None)


def closed_loop_from_container(container: dict, gains: Optional[list] = None) -> Result:
    """closed_loop_batch of a plain-dict config, recorded: the picklable entry point for workers."""
    return closed_loop_batch(OmegaConf.create(container), gains, record=True)


def closed_loop_batch(cfg: DictConfig, gains: Optional[np.ndarray], settle_time: float = 0.0,
                      record: Optional[bool] = None) -> Result:
    """``cfg``'s controller for a batch of gain sets (rows kR, kq, kv, kOmega; None: cfg.gains).

    Time series are kept when ``record`` (default: only for cfg.gains, a batch of one).
    """
    maze = build_maze(cfg)
    curve = build_reference(cfg, reference_name(cfg), maze)
    ctrl = build_controller(cfg, maze)
    batch = build_gains(cfg) if gains is None else Gains.of(*np.asarray(gains, dtype=float).T)
    if gains is not None and (np.asarray(gains) < 0).any():
        raise UserError("gains must be >= 0")
    opts = replace(build_sim(cfg, curve.t_f), record=gains is None if record is None else record,
                   settle_time=settle_time)
    return simulate(ctrl, curve, maze, batch, build_initial_state(cfg, ctrl, curve, batch, maze), opts)


def _run_summary(result: Result) -> dict:
    m = {k: float(v[0]) for k, v in result.metrics.items()}
    return {"status": result.status[0], "message": result.message[0],
            "stop_time": float(result.t[result.stop[0]])} | m


def lower_error_fractions(a: pd.DataFrame, b: pd.DataFrame) -> dict[str, float]:
    """Fraction of the common samples at which run a has the lower position / velocity error."""
    n = min(len(a), len(b))
    return {f"{col}_lower_fraction": float(np.mean(a[col].to_numpy()[:n] < b[col].to_numpy()[:n]))
            for col in ("pos_err", "vel_err")}


def simulate_stage(cfgs: Sequence[DictConfig], results: Optional[Sequence[Result]] = None,
                   references: Optional[Stage] = None) -> Stage:
    """The closed-loop runs of ``cfgs`` (one per controller; ``results`` if already run) with
    the paper's CSVs, the references (``references`` if already built), config.yaml and
    summary.json."""
    stage = references or reference_stage(cfgs[0])
    outputs = {k: v for k, v in stage.outputs.items() if k.name != "config.yaml"}
    summary, frames, rows = {}, {}, []
    for k, cfg in enumerate(cfgs):
        result = closed_loop(cfg) if results is None else results[k]
        frame = result.frame(0)
        prefix = run_prefix(cfg)
        outputs[Path("data") / f"{prefix}_trajectory.csv"] = frame[TRAJECTORY_COLUMNS]
        outputs[Path("data") / f"{prefix}_errors_control.csv"] = frame[ERROR_COLUMNS]
        name = cfg.controller.name
        frames[name] = frame
        summary[name] = {"gains": {k: float(cfg.gains[k]) for k in cfg.gains}} | _run_summary(result)
        rows.append({"controller": name} | {k: v for k, v in summary[name].items() if k != "gains"})
    if len(frames) == 2:
        (na, fa), (nb, fb) = frames.items()
        summary["comparison"] = {na: lower_error_fractions(fa, fb), nb: lower_error_fractions(fb, fa)}
    outputs[Path("summary.json")] = json.dumps(summary, indent=2) + "\n"
    outputs[Path("config.yaml")] = (
        to_yaml(cfgs[0]) if len(cfgs) == 1
        else "---\n".join(to_yaml(c) for c in cfgs)  # one YAML document per controller
    )
    table = pd.DataFrame(rows)[["controller", "status", "pos_rms", "pos_max", "pos_final",
                                 "vel_rms", "u2_l2", "u2_peak"]]
    return Stage(outputs, {"runs": table})


def sweep_outputs(plan, table: pd.DataFrame) -> tuple[dict[Path, Output], pd.DataFrame]:
    """The sweep table, the best gains file and config.yaml; and the best five rows."""
    from rmp.sweep import METRIC_COLUMNS, best, best_yaml

    name = f"{plan.cfg.experiment.name}_{plan.cfg.controller.name}"
    columns = ["index", *plan.grid.axes, "success", "reason", "status", *METRIC_COLUMNS]
    outputs: dict[Path, Output] = {Path(f"sweep_{name}.csv"): table[columns]}
    top = best(table, 5)
    if len(top):
        outputs[Path(f"best_{name}.yaml")] = best_yaml(top.iloc[0], plan.grid.axes, plan.cfg, f"sweep_{name}.csv")
    outputs[Path("config.yaml")] = to_yaml(plan.cfg)
    shown = top[[*plan.grid.axes, "objective", "effort_l2", "effort_peak_quarter", "pos_rms", "pos_final"]]
    return outputs, shown
