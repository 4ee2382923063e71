"""The robustness Monte-Carlo (docs/studies.md): start offsets, model errors, a constant
force and measurement noise, drawn per sample from its own seeded stream, flown by every law."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np
import pandas as pd
from omegaconf import DictConfig, OmegaConf

from rmp.control.laws import GAIN_KEYS
from rmp.errors import UserError
from rmp.output import files
from rmp.setup.build import with_controller
from rmp.studies.executors import Mapper
from rmp.studies.lambda_study import Progress
from rmp.studies.sweep import success_test, validate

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


def robustness_settings(cfg: DictConfig) -> dict:
    """``study.robustness``, validated, as a plain dict."""
    from rmp.control.laws import LAW_NAMES
    from rmp.setup.build import number

    node, path = cfg.study.robustness, "study.robustness"

    def whole(key):
        return _whole(number(node, key, path, low=0), f"{path}.{key}")

    if whole("samples") > cfg.sweep.max_runs:
        raise UserError(
            f"{path}.samples = {whole('samples')} samples, each flown by every law on every experiment; "
            f"sweep.max_runs is {cfg.sweep.max_runs}: raise it to go ahead"
        )
    noise = node.get("noise")
    if not isinstance(noise, DictConfig):
        raise UserError(f"{path}.noise must map position, velocity, rates, attitude to numbers")
    controllers = list(node.get("controllers") or [])
    bad = [c for c in controllers if c not in LAW_NAMES]
    if not controllers or bad:
        raise UserError(f"{path}.controllers must list some of {', '.join(LAW_NAMES)}; got {controllers!r}")
    omega_d = list(node.get("omega_d") or [])
    if not omega_d or any(o not in ("finite_difference", "autodiff") for o in omega_d):
        raise UserError(f"{path}.omega_d must list some of finite_difference, autodiff; got {omega_d!r}")
    return {
        "samples": whole("samples"),
        "seed": _whole(number(node, "seed", path, low=0, strict=False), f"{path}.seed"),
        "chunk_size": whole("chunk_size"),
        "controllers": controllers,
        "omega_d": omega_d,
        "offset_radius": number(node, "offset_radius", path, low=0, strict=False),
        "mass": number(node, "mass", path, low=0, strict=False, high=0.9),
        "inertia": number(node, "inertia", path, low=0, strict=False, high=0.9),
        "force": number(node, "force", path, low=0, strict=False),
        "noise": [
            number(noise, k, f"{path}.noise", low=0, strict=False)
            for k in ("position", "velocity", "rates", "attitude")
        ],
    }


def _whole(value: float, name: str) -> int:
    if value != int(value):
        raise UserError(f"{name} must be a whole number; got {value:g}")
    return int(value)


def draw(settings: dict, sample: int) -> dict:
    """Sample ``sample``'s start offset, model errors and noise seed, from its own stream
    default_rng([seed, sample]): the same for every law and experiment, and for any chunking."""
    rng = np.random.default_rng([settings["seed"], sample])
    direction = rng.standard_normal(3)
    offset = direction / np.linalg.norm(direction) * settings["offset_radius"] * rng.uniform() ** (1 / 3)
    mass = 1.0 + settings["mass"] * rng.uniform(-1, 1)
    inertia = 1.0 + settings["inertia"] * rng.uniform(-1, 1, 3)
    direction = rng.standard_normal(3)
    force = direction / np.linalg.norm(direction) * settings["force"] * rng.uniform()
    return {
        "sample": sample,
        **{f"offset_{c}": v for c, v in zip("xyz", offset)},
        "mass_ratio": mass,
        **{f"inertia_scale_{c}": v for c, v in zip("xyz", inertia)},
        **{f"force_{c}": v for c, v in zip("xyz", force)},
        "noise_seed": int(rng.integers(2**62)),
    }


def robustness_tasks(cfgs: Sequence[DictConfig]) -> list[dict]:
    """The Monte-Carlo's chunks as plain dicts: per experiment, law and Omega_d method,
    ``chunk_size`` samples;
    every config is checked here (the reference, which no law changes, once per experiment),
    so bad input fails before anything runs."""
    from rmp.setup.build import array

    tasks = []
    for cfg in cfgs:
        settings = robustness_settings(cfg)
        success = success_test(cfg).__dict__
        for k, (c, omega_d) in enumerate(
            (c, o) for c in settings["controllers"] for o in settings["omega_d"]
        ):
            law_cfg = OmegaConf.merge(with_controller(cfg, c), {"controller": {"omega_d": omega_d}})
            maze, curve = validate(law_cfg, reference=k == 0)
            if k == 0:
                start = curve.position(np.zeros(1))[0] + array(
                    cfg.experiment.initial, "offset", "experiment.initial", (3,)
                )
                starts = start + np.array(
                    [[draw(settings, j)[f"offset_{x}"] for x in "xyz"] for j in range(settings["samples"])]
                )
                outside = ~maze.inside(starts) | (maze.clearance(starts) <= 0)
                if outside.any():
                    raise UserError(
                        f"study.robustness.offset_radius = {settings['offset_radius']:g} puts the start "
                        f"of sample "
                        f"{int(np.argmax(outside))} ({starts[np.argmax(outside)].round(3).tolist()}) "
                        f"outside the maze"
                    )
            container = OmegaConf.to_container(law_cfg, resolve=True)
            for first in range(0, settings["samples"], settings["chunk_size"]):
                samples = list(range(first, min(first + settings["chunk_size"], settings["samples"])))
                tasks.append(
                    {"config": container, "samples": samples, "settings": settings, "success": success}
                )
    return tasks


def run_robustness_chunk(task: dict) -> list[dict]:
    """Worker entry point: fly one chunk of Monte-Carlo samples as one batch."""
    from rmp.setup.build import closed_loop_batch
    from rmp.sim.engine import Noise, Perturbation
    from rmp.studies.sweep import SuccessTest, score_batch

    cfg = OmegaConf.create(task["config"])
    settings = task["settings"]
    draws = [draw(settings, s) for s in task["samples"]]

    def column(*names):
        return np.array([[d[n] for n in names] for d in draws])

    def xyz(prefix):
        return column(*(f"{prefix}_{c}" for c in "xyz"))

    perturbation = Perturbation(
        xyz("offset"),
        xyz("inertia_scale"),
        column("mass_ratio")[:, 0],
        xyz("force"),
        Noise(tuple(settings["noise"]), column("noise_seed")[:, 0]),
    )
    gains = np.tile([[float(cfg.gains[k]) for k in GAIN_KEYS]], (len(draws), 1))
    test = SuccessTest(**task["success"])
    result = closed_loop_batch(cfg, gains, settle_time=test.settle_time, perturbation=perturbation)
    head = {
        "experiment": cfg.experiment.name,
        "controller": cfg.controller.name,
        "omega_d": cfg.controller.omega_d,
    }
    columns = ("status", "success", "reason", "stop_time") + ROBUSTNESS_COLUMNS
    return [
        head | d | {k: s[k] for k in columns}
        for d, s in zip(draws, score_batch(result, test, "thrust_and_torque"))
    ]


def robustness_study(
    cfgs: Sequence[DictConfig], tasks: list[dict], out: Path, mapper: Mapper, progress: Progress = None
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
