"""rmp diagnose: the frozen-time linearisation (rmp.geometry.linearisation) along each
experiment's reference, beside flights of both laws (docs/studies.md)."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np
import pandas as pd

from rmp.config.compose import with_controller
from rmp.config.schema import RmpConfig
from rmp.errors import UserError
from rmp.flights.experiment import Experiment, build_gains
from rmp.geometry import linearisation as dg
from rmp.output import files
from rmp.output.tables import Output, Stage, config_outputs, run_frame, walls_frame
from rmp.world.maze import corridor_masks
from rmp.world.reference import field_derivatives


def diagnose_stage(cfgs: Sequence[RmpConfig]) -> Stage:
    """The frozen-time diagnostic (docs/studies.md) along each experiment's reference, with the
    two laws flown for comparison when ``diagnose.simulate``; one config per experiment,
    its controller the preconditioned law."""
    outputs: dict[Path, Output] = {}
    summaries = []
    for cfg in cfgs:
        if cfg.controller.name != "preconditioned":
            raise UserError(f"rmp diagnose needs controller=preconditioned; got {cfg.controller.name}")
        d, e = cfg.diagnose, cfg.experiment.name
        experiment = Experiment.build(cfg)
        euclid_cfg = with_controller(cfg, "euclidean", cfg.gains if d.gains == "same" else None)
        gains = {"euclidean": build_gains(euclid_cfg)} | {
            name: experiment.gains for name in ("section5", "full")
        }
        ref = experiment.curve.sample(experiment.curve.grid(d.dt))
        cols = frozen_time(experiment, ref, gains)
        if d.simulate:
            flights = (
                ("euclidean", Experiment.build(euclid_cfg, experiment)),
                ("preconditioned", experiment),
            )
            for name, flown in flights:
                frame = run_frame(flown.fly(), 0)
                cols[f"pos_err_{name}"] = np.interp(ref.t, frame["t"], frame["pos_err"])
        table = pd.DataFrame(cols)
        outputs[files.DATA / files.diagnose_csv(e)] = table
        summaries.append(_diagnose_summary(e, experiment.controller.law.linearised, table, d.simulate))
    summary = pd.concat(summaries, ignore_index=True)
    outputs[files.DATA / files.WALLS] = walls_frame(experiment.maze)
    outputs[Path(files.DIAGNOSE_SUMMARY)] = summary
    outputs |= config_outputs(cfgs, ("experiment",))
    title = "frozen-time diagnostic, in % of each corridor's time (share_of_time: of the whole flight's)"
    return Stage(outputs, {title: summary})


def frozen_time(experiment: Experiment, ref, gains: dict) -> dict[str, np.ndarray]:
    """The columns of one experiment's diagnostic along the reference samples ``ref``: for each
    diagnosed law (with ``gains`` by law) the spectral abscissa and the six eigenvalues of the
    error dynamics; for the preconditioned ones the added stiffness and damping (along the
    motion, and their symmetric range); whether the flown law's preconditioner helps or hurts
    (diagnose.tol)."""
    cfg, law = experiment.cfg, experiment.controller.law
    X, DX, H = field_derivatives(experiment.field, "hessian", ref.p, cfg.sim.engine == "jax")
    lam, tol = float(law.lam), cfg.diagnose.tol
    cols: dict[str, np.ndarray] = {"t": ref.t, "x": ref.p[:, 0], "y": ref.p[:, 1], "z": ref.p[:, 2]}
    cols |= {"corridor": experiment.maze.corridor_index(ref.p) + 1, "speed": np.linalg.norm(ref.v, axis=-1)}
    abscissa = {}
    for name in dg.DIAGNOSED_LAWS:
        g = gains[name]
        w, dK, dD = dg.frozen_spectrum(name, lam, X, DX, H, ref.v, g.kq[0], g.kv[0], law.tensor)
        abscissa[name] = w.real[:, 0]
        cols |= {f"{name}_abscissa": abscissa[name]}
        if name != "euclidean":
            lo, hi = dg.symmetric_range(dK)
            dlo, dhi = dg.symmetric_range(dD)
            cols |= {f"{name}_stiffness_t": dg.tangential(dK, ref.v), f"{name}_stiffness_min": lo}
            cols |= {f"{name}_stiffness_max": hi, f"{name}_damping_t": dg.tangential(dD, ref.v)}
            cols |= {f"{name}_damping_min": dlo, f"{name}_damping_max": dhi}
        cols |= {
            f"{name}_eig{k + 1}_{part}": getattr(w[:, k], part) for k in range(6) for part in ("real", "imag")
        }
    damping, stiffness = cols[f"{law.linearised}_damping_t"], cols[f"{law.linearised}_stiffness_t"]
    delta = abscissa[law.linearised] - abscissa["euclidean"]
    return cols | {
        "helps": ((damping > tol) & (stiffness > -tol)).astype(int),
        "hurts": ((damping < -tol) | (stiffness < -tol)).astype(int),
        "abscissa_change": delta,
        "slower": (delta > tol).astype(int),
        "faster": (delta < -tol).astype(int),
    }


def _diagnose_summary(experiment: str, law: str, table: pd.DataFrame, fly: bool) -> pd.DataFrame:
    """Per corridor: the share of time the preconditioner helps or hurts (adds or removes damping
    and stiffness along the motion, as the Remark's conditions), makes the slowest mode slower or
    faster, and (when flown) how that lines up with the simulations."""
    rows = []
    for label, mask in corridor_masks(table["corridor"].to_numpy()):
        part = table[mask]
        row = {
            "experiment": experiment,
            "law": law,
            "corridor": label,
            "share_of_time": mask.mean(),
            "helps": part["helps"].mean(),
            "hurts": part["hurts"].mean(),
            "slower": part["slower"].mean(),
            "faster": part["faster"].mean(),
        }
        if fly:
            lower = (part["pos_err_preconditioned"] < part["pos_err_euclidean"]).to_numpy()
            ratio = np.log(table["pos_err_preconditioned"].to_numpy() / table["pos_err_euclidean"].to_numpy())
            gaining = (np.gradient(ratio, table["t"].to_numpy()) < 0)[mask]
            helps, hurts = part["helps"].to_numpy() == 1, part["hurts"].to_numpy() == 1

            def share(event, given):
                return float(event[given].mean()) if given.any() else np.nan

            row |= {
                "precond_lower_error": lower.mean(),
                "precond_gaining": gaining.mean(),
                "gaining_where_helps": share(gaining, helps),
                "gaining_where_hurts": share(gaining, hurts),
                "lower_where_helps": share(lower, helps),
                "lower_where_hurts": share(lower, hurts),
            }
        rows.append(row)
    return pd.DataFrame(rows)
