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
    build_field,
    build_gains,
    build_initial_state,
    build_maze,
    build_reference,
    build_sim,
    reference_name,
    choice,
    flag,
    number,
    reference_options,
)
from rmp.simulate import Perturbation, Result, simulate
from rmp.tables import compare_references, reference_frame, reference_summary, vector_field_frame, walls_frame

Output = Union[pd.DataFrame, str]
EXPERIMENTS = ("exact", "inexact")   # Section V-A (an integral curve of X) and V-B (another curve)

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
    outputs[Path("data") / "maze_walls.csv"] = walls_frame(maze)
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
                      record: Optional[bool] = None, lam: Optional[np.ndarray] = None,
                      perturbation: Optional[Perturbation] = None) -> Result:
    """``cfg``'s controller for a batch of gain sets (rows kR, kq, kv, kOmega; None: cfg.gains)
    and, when given, one lambda and one perturbation (start, plant, noise) per run.

    Time series are kept when ``record`` (default: only for cfg.gains, a batch of one).
    """
    maze = build_maze(cfg)
    curve = build_reference(cfg, reference_name(cfg), maze)
    ctrl = build_controller(cfg, maze)
    batch = build_gains(cfg) if gains is None else Gains.of(*np.asarray(gains, dtype=float).T)
    if gains is not None and (np.asarray(gains) < 0).any():
        raise UserError("gains must be >= 0")
    if lam is not None:
        lam = np.broadcast_to(np.asarray(lam, dtype=float), (len(batch),))
        if ctrl.law.name == "euclidean" or (lam < 0).any():
            raise UserError("controller.lam must be >= 0, for the preconditioned or hybrid law")
        ctrl = replace(ctrl, law=replace(ctrl.law, lam=lam))
    opts = replace(build_sim(cfg, curve.t_f), record=gains is None if record is None else record,
                   settle_time=settle_time)
    x0 = build_initial_state(cfg, ctrl, curve, batch, maze, None if perturbation is None else perturbation.offset)
    if perturbation is None:
        return simulate(ctrl, curve, maze, batch, x0, opts)
    return simulate(ctrl, curve, maze, batch, x0, opts, perturbation.plant(ctrl.body), perturbation.noise)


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
        outputs[Path("data") / f"{prefix}_errors_control.csv"] = frame[ERROR_COLUMNS + [c for c in ("precond_on",) if c in frame]]
        name = cfg.controller.name
        frames[name] = frame
        summary[name] = {"gains": {k: float(cfg.gains[k]) for k in cfg.gains}} | _run_summary(result)
        rows.append({"controller": name} | {k: v for k, v in summary[name].items() if k != "gains"})
    if "euclidean" in frames and len(frames) > 1:
        # each law against the Euclidean one; the Euclidean against the preconditioned (or the other)
        rival = "preconditioned" if "preconditioned" in frames else next(n for n in frames if n != "euclidean")
        summary["comparison"] = {name: lower_error_fractions(frame, frames["euclidean" if name != "euclidean" else rival])
                                 for name, frame in frames.items()}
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


def diagnose_stage(cfgs: Sequence[DictConfig]) -> Stage:
    """The frozen-time diagnostic (docs/studies.md) along each experiment's reference, with the
    two laws flown for comparison when ``diagnose.simulate``; one config per experiment,
    its controller the preconditioned law."""
    from rmp import diagnose as dg

    outputs: dict[Path, Output] = {}
    summaries = []
    for cfg in cfgs:
        node, path = cfg.diagnose, "diagnose"
        dt, tol = number(node, "dt", path, low=0), number(node, "tol", path, low=0, strict=False)
        mode = choice(node, "gains", path, ("same", "own"))
        fly = flag(node, "simulate", path)
        if cfg.controller.name != "preconditioned":
            raise UserError(f"rmp diagnose needs controller=preconditioned; got {cfg.controller.name}")
        maze = build_maze(cfg)
        curve = build_reference(cfg, reference_name(cfg), maze)
        law = build_controller(cfg, maze).law
        field = build_field(cfg, "field", maze)
        e = cfg.experiment.name
        euclid_cfg = with_controller(cfg, "euclidean", cfg.gains if mode == "same" else None)
        gains = {"euclidean": build_gains(euclid_cfg)} | {name: build_gains(cfg) for name in ("section5", "full")}
        ref = curve.sample(curve.grid(dt))
        X, DX, H = field.with_hessian(ref.p)
        lam = float(law.lam)
        cols: dict[str, np.ndarray] = {"t": ref.t, "x": ref.p[:, 0], "y": ref.p[:, 1], "z": ref.p[:, 2],
                                       "corridor": maze.corridor_index(ref.p) + 1, "speed": np.linalg.norm(ref.v, axis=-1)}
        abscissa = {}
        for name in dg.DIAGNOSED_LAWS:
            dK, dD = dg.added_stiffness_damping(name, lam * X, lam * DX, lam * H, ref.v, law.tensor)
            g = gains[name]
            K, D = g.kq[0] * np.eye(3) + dK, g.kv[0] * np.eye(3) + dD
            w = dg.eigenvalues(dg.error_matrix(K, D))
            abscissa[name] = w.real[:, 0]
            cols |= {f"{name}_abscissa": abscissa[name]}
            if name != "euclidean":
                lo, hi = dg.symmetric_range(dK)
                dlo, dhi = dg.symmetric_range(dD)
                cols |= {f"{name}_stiffness_t": dg.tangential(dK, ref.v), f"{name}_stiffness_min": lo,
                         f"{name}_stiffness_max": hi, f"{name}_damping_t": dg.tangential(dD, ref.v),
                         f"{name}_damping_min": dlo, f"{name}_damping_max": dhi}
            cols |= {f"{name}_eig{k + 1}_{part}": getattr(w[:, k], part) for k in range(6) for part in ("real", "imag")}
        flown = law.form
        damping, stiffness = cols[f"{flown}_damping_t"], cols[f"{flown}_stiffness_t"]
        delta = abscissa[flown] - abscissa["euclidean"]
        cols |= {"helps": ((damping > tol) & (stiffness > -tol)).astype(int),
                 "hurts": ((damping < -tol) | (stiffness < -tol)).astype(int),
                 "abscissa_change": delta, "slower": (delta > tol).astype(int), "faster": (delta < -tol).astype(int)}
        if fly:
            for name, run_cfg in (("euclidean", euclid_cfg), ("preconditioned", cfg)):
                frame = closed_loop(run_cfg).frame(0)
                cols[f"pos_err_{name}"] = np.interp(ref.t, frame["t"], frame["pos_err"])
        table = pd.DataFrame(cols)
        outputs[Path("data") / f"diagnose_{e}.csv"] = table
        summaries.append(_diagnose_summary(e, flown, table, fly))
    summary = pd.concat(summaries, ignore_index=True)
    outputs[Path("data") / "maze_walls.csv"] = walls_frame(maze)
    outputs[Path("diagnose_summary.csv")] = summary
    outputs[Path("config.yaml")] = "---\n".join(to_yaml(c) for c in cfgs)
    return Stage(outputs, {"frozen-time diagnostic (fractions of time)": summary})


def with_controller(cfg: DictConfig, controller: str, gains: Optional[DictConfig] = None) -> DictConfig:
    """``cfg`` flying ``controller`` (itself if it already does and no ``gains`` are given),
    with ``gains``, else that law's configured gains for the experiment; the rest as in ``cfg``."""
    if cfg.controller.name == controller and gains is None:
        return cfg
    from rmp.config import compose

    law = compose([f"experiment={cfg.experiment.name}", f"controller={controller}"])
    container = OmegaConf.to_container(cfg, resolve=True)
    container |= {"controller": OmegaConf.to_container(law.controller, resolve=True),
                  "gains": OmegaConf.to_container(law.gains if gains is None else gains, resolve=True)}
    return OmegaConf.create(container)


def _diagnose_summary(experiment: str, law: str, table: pd.DataFrame, fly: bool) -> pd.DataFrame:
    """Per corridor: the share of time the preconditioner helps or hurts (adds or removes damping
    and stiffness along the motion, as the Remark's conditions), makes the slowest mode slower or
    faster, and (when flown) how that lines up with the simulations."""
    rows = []
    groups = [("all", np.ones(len(table), bool))] + [(str(c), (table["corridor"] == c).to_numpy()) for c in sorted(table["corridor"].unique())]
    for label, mask in groups:
        part = table[mask]
        row = {"experiment": experiment, "law": law, "corridor": label, "share_of_time": mask.mean(),
               "helps": part["helps"].mean(), "hurts": part["hurts"].mean(),
               "slower": part["slower"].mean(), "faster": part["faster"].mean()}
        if fly:
            lower = (part["pos_err_preconditioned"] < part["pos_err_euclidean"]).to_numpy()
            ratio = np.log(table["pos_err_preconditioned"].to_numpy() / table["pos_err_euclidean"].to_numpy())
            gaining = (np.gradient(ratio, table["t"].to_numpy()) < 0)[mask]
            helps, hurts = part["helps"].to_numpy() == 1, part["hurts"].to_numpy() == 1
            share = lambda event, given: float(event[given].mean()) if given.any() else np.nan  # noqa: E731
            row |= {"precond_lower_error": lower.mean(), "precond_gaining": gaining.mean(),
                    "gaining_where_helps": share(gaining, helps), "gaining_where_hurts": share(gaining, hurts),
                    "lower_where_helps": share(lower, helps), "lower_where_hurts": share(lower, hurts)}
        rows.append(row)
    return pd.DataFrame(rows)
