"""The robustness Monte-Carlo (docs/studies.md): start offsets, model errors, a constant
force and measurement noise, drawn per sample from its own seeded stream, flown by every law."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np
import pandas as pd

from rmp.config.compose import with_controller
from rmp.config.schema import RmpConfig, RobustnessConfig
from rmp.config.values import replaced
from rmp.control.laws import GAIN_KEYS
from rmp.errors import UserError
from rmp.flights.experiment import Experiment, check
from rmp.output import files
from rmp.studies.executors import Mapper
from rmp.studies.lambda_study import Progress
from rmp.studies.sweep import score_batch

ROBUSTNESS_COLUMNS = (
    "pos_rms",
    "pos_max",
    "pos_final",
    "pos_max_settled",
    "att_max_settled",
    "vel_rms",
    "u2_l2",
    "u2_peak",
    "min_clearance",
)


def draw(settings: RobustnessConfig, sample: int) -> dict:
    """Sample ``sample``'s start offset, model errors and noise seed, from its own stream
    default_rng([seed, sample]): the same for every law and experiment, and for any chunking."""
    rng = np.random.default_rng([settings.seed, sample])
    direction = rng.standard_normal(3)
    offset = direction / np.linalg.norm(direction) * settings.offset_radius * rng.uniform() ** (1 / 3)
    mass = 1.0 + settings.mass * rng.uniform(-1, 1)
    inertia = 1.0 + settings.inertia * rng.uniform(-1, 1, 3)
    direction = rng.standard_normal(3)
    force = direction / np.linalg.norm(direction) * settings.force * rng.uniform()
    return {
        "sample": sample,
        **{f"offset_{c}": v for c, v in zip("xyz", offset)},
        "mass_ratio": mass,
        **{f"inertia_scale_{c}": v for c, v in zip("xyz", inertia)},
        **{f"force_{c}": v for c, v in zip("xyz", force)},
        "noise_seed": int(rng.integers(2**62)),
    }


def robustness_tasks(cfgs: Sequence[RmpConfig]) -> list[dict]:
    """The Monte-Carlo's chunks: per experiment, law and Omega_d method, ``chunk_size``
    samples; what a flight would refuse is refused here (the reference, which no law changes,
    and every sample's start, once per experiment), before anything runs."""
    tasks = []
    for cfg in cfgs:
        r = cfg.study.robustness
        experiment = Experiment.build(cfg)
        start = experiment.curve.position(np.zeros(1))[0] + np.asarray(
            cfg.experiment.initial.offset, dtype=float
        )
        starts = start + np.array([[draw(r, j)[f"offset_{x}"] for x in "xyz"] for j in range(r.samples)])
        outside = ~experiment.maze.inside(starts) | (experiment.maze.clearance(starts) <= 0)
        if outside.any():
            raise UserError(
                f"study.robustness.offset_radius = {r.offset_radius:g} puts the start of sample "
                f"{int(np.argmax(outside))} ({starts[np.argmax(outside)].round(3).tolist()}) outside the maze"
            )
        for c, omega_d in ((c, o) for c in r.controllers for o in r.omega_d):
            law_cfg = replaced(with_controller(cfg, str(c)), {"controller.omega_d": str(omega_d)})
            check(law_cfg, reference=False)
            for first in range(0, r.samples, r.chunk_size):
                tasks.append(
                    {"config": law_cfg, "samples": list(range(first, min(first + r.chunk_size, r.samples)))}
                )
    return tasks


def run_robustness_chunk(task: dict) -> list[dict]:
    """Worker entry point: fly one chunk of Monte-Carlo samples as one batch."""
    from rmp.sim.engine import Noise, Perturbation

    cfg = task["config"]
    settings, test = cfg.study.robustness, cfg.sweep.success
    draws = [draw(settings, s) for s in task["samples"]]

    def column(*names):
        return np.array([[d[n] for n in names] for d in draws])

    def xyz(prefix):
        return column(*(f"{prefix}_{c}" for c in "xyz"))

    n = settings.noise
    perturbation = Perturbation(
        xyz("offset"),
        xyz("inertia_scale"),
        column("mass_ratio")[:, 0],
        xyz("force"),
        Noise((n.position, n.velocity, n.rates, n.attitude), column("noise_seed")[:, 0]),
    )
    gains = np.tile([[float(getattr(cfg.gains, k)) for k in GAIN_KEYS]], (len(draws), 1))
    result = Experiment.build(cfg).fly(gains, settle_time=test.settle_time, perturbation=perturbation)
    head = {
        "experiment": cfg.experiment.name,
        "controller": str(cfg.controller.name),
        "omega_d": str(cfg.controller.omega_d),
    }
    columns = ("status", "success", "reason", "stop_time") + ROBUSTNESS_COLUMNS
    return [
        head | d | {k: s[k] for k in columns}
        for d, s in zip(draws, score_batch(result, test, "thrust_and_torque"))
    ]


def robustness_study(
    cfgs: Sequence[RmpConfig], tasks: list[dict], out: Path, mapper: Mapper, progress: Progress = None
) -> dict[Path, object]:
    """Run the :func:`robustness_tasks` of ``cfgs`` (the Monte-Carlo of docs/studies.md): every
    sample under every law and experiment; returns the per-run table, the summary and the
    resolved config."""
    total, done, chunks = sum(len(t["samples"]) for t in tasks), 0, {}
    for i, rows in mapper(tasks, run_robustness_chunk):
        chunks[i] = rows
        done += len(rows)
        if progress:
            progress(done, total)
    table = pd.DataFrame([row for i in sorted(chunks) for row in chunks[i]])
    return {
        Path(files.ROBUSTNESS): table,
        Path(files.ROBUSTNESS_SUMMARY): robustness_summary(table),
    }


def robustness_summary(table: pd.DataFrame) -> pd.DataFrame:
    """Per experiment, law and Omega_d method: success rate, failures by kind, error and effort
    quantiles, and (paired by sample, against the Euclidean law with the same Omega_d) the
    share of samples with a lower RMS error."""
    rows = []
    for (e, c, o), part in table.groupby(["experiment", "controller", "omega_d"], sort=False):
        ok = part[part["status"] == "ok"]
        row = {
            "experiment": e,
            "controller": c,
            "omega_d": o,
            "samples": len(part),
            "success_rate": part["success"].mean(),
            "diverged": int((part["status"] == "diverged").sum()),
            "collided": int((part["status"] == "collided").sum()),
            "left_maze": int((part["status"] == "left_maze").sum()),
        }
        for column in ("pos_rms", "pos_final", "u2_l2"):
            values = ok[column]
            row |= (
                {f"{column}_median": values.median(), f"{column}_p90": values.quantile(0.9)}
                if len(values)
                else {}
            )
        base = table[
            (table["experiment"] == e) & (table["controller"] == "euclidean") & (table["omega_d"] == o)
        ].set_index("sample")
        if c != "euclidean" and len(base):
            mine = part.set_index("sample")
            both = mine.index.intersection(base.index)
            row["lower_pos_rms_than_euclidean"] = float(
                (mine.loc[both, "pos_rms"] < base.loc[both, "pos_rms"]).mean()
            )
        rows.append(row)
    return pd.DataFrame(rows)


def terminal(cfgs, outputs: dict, folder: Path) -> str:
    """The summary per experiment, law and Omega_d method, as a table."""
    from rmp.output.terminal import table

    return table(outputs[Path(files.ROBUSTNESS_SUMMARY)])
