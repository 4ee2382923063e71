"""``rmp study peer``: rmp's Euclidean law beside rotorpy's own Lee et al. controller (SE3Control),
with its own gains and with gains matched to rmp's, on the same vehicle, reference and start
(docs/vehicle.md). One task per experiment and controller, so the table does not depend on
the number of workers."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np
import pandas as pd

from rmp.config.schema import RmpConfig
from rmp.config.values import replaced
from rmp.errors import UserError
from rmp.flights.experiment import Experiment, check
from rmp.infra.executors import Mapper, Progress, in_order
from rmp.output import files

FLOWN = {  # label -> plant.peer
    "rmp euclidean": None,
    "SE3Control, matched gains": "matched",
    "SE3Control, its gains": "own",
}
MEASURES = ("pos_rms", "pos_max", "pos_max_settled", "pos_final", "vel_rms", "u2_l2", "u2_peak", "tau2_l2")


def plan(cfgs: Sequence[RmpConfig]) -> list[dict]:
    """Per experiment, the three flights on plant=rotorpy, checked before anything flies."""
    out = []
    for cfg in cfgs:
        if cfg.controller.name != "euclidean":
            raise UserError(
                f"rmp study peer flies Lee et al.'s law: controller=euclidean; got {cfg.controller.name}"
            )
        for label, peer in FLOWN.items():
            run_cfg = replaced(cfg, {"plant.kind": "rotorpy", "plant.peer": peer})
            check(run_cfg, reference=peer is None)
            out.append({"config": run_cfg, "experiment": cfg.experiment.name, "controller": label})
    return out


TRACE_STEP = 0.01  # [s] between the samples of peer_traces.csv


def run_task(task: dict) -> tuple[dict, pd.DataFrame]:
    """One flight: its row (status and measures) and its position error every TRACE_STEP."""
    cfg = task["config"]
    result = Experiment.cached(cfg).fly(record=True, settle_time=cfg.sweep.success.settle_time)
    row = {
        "experiment": task["experiment"],
        "vehicle": str(cfg.vehicle.name),
        "controller": task["controller"],
    }
    row |= {"status": str(result.status[0]), "message": result.message[0]}
    every = max(1, int(round(TRACE_STEP * cfg.sim.control_rate)))
    k = np.arange(0, int(result.stop[0]) + 1, every)
    trace = pd.DataFrame(
        {
            "experiment": task["experiment"],
            "controller": task["controller"],
            "t": result.t[k],
            "pos_err": np.linalg.norm(result.series.e_q[0, k], axis=-1),
        }
    )
    return row | {m: float(result.metrics[m][0]) for m in MEASURES}, trace


def study(
    cfgs: Sequence[RmpConfig], tasks: list[dict], out: Path, mapper: Mapper, progress: Progress = None
) -> dict:
    found = in_order(mapper, tasks, run_task, progress)
    return {
        Path(files.PEER): pd.DataFrame([row for row, _ in found]),
        Path(files.PEER_TRACES): pd.concat([trace for _, trace in found], ignore_index=True),
    }


def findings(frame: pd.DataFrame) -> list[str]:
    """Per experiment, each controller's settled and RMS position error and effort, or how its
    run ended; each sentence from the table."""
    lines = []
    for experiment, part in frame.groupby("experiment", sort=False):
        said = []
        for r in part.itertuples():
            if r.status != "ok":
                said.append(f"{r.controller}: {r.message}")
                continue
            said.append(
                f"{r.controller}: settled {r.pos_max_settled:.3g} m, RMS {r.pos_rms:.3g} m, "
                f"||u||^2_L2 {r.u2_l2:.4g}"
            )
        lines.append(f"{experiment} on the {part['vehicle'].iloc[0]}: " + "; ".join(said))
    return lines


def terminal(cfgs, outputs: dict, folder: Path) -> str:
    from rmp.output.terminal import table

    frame = outputs[Path(files.PEER)]
    shown = frame[["experiment", "controller", "status", "pos_rms", "pos_max_settled", "pos_final", "u2_l2"]]
    return "\n".join(
        [table(shown, "rmp's Lee et al. law and rotorpy's, on rotorpy's vehicle"), *findings(frame)]
    )
