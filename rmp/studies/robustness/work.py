"""The robustness Monte-Carlo (docs/studies.md): start offsets, model errors, a constant
force and measurement noise, drawn per sample from its own seeded stream.

``paired`` (the default) flies every draw at lambda = 0 and at each lambda of
``study.robustness.lams`` with the same gains (each of compare.gain_sets), so the
preconditioner is the only change, and judges every measure of the paired ablation against
its band (rmp.infra.paired; the measured band flies each draw again at compare.refine times
the rate, the noise held at the configured rate). ``own_gains`` flies each law at its own
configured gains, which mixes the gains and the preconditioner (the paper's protocol).
"""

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
from rmp.infra import paired as pr
from rmp.infra.executors import Mapper, Progress
from rmp.infra.paired import MEASURES, wilson
from rmp.infra.sweep import score_batch
from rmp.infra.verdicts import settings
from rmp.output import files
from rmp.studies.compare.work import gain_sets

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
FAILURES = ("collided", "diverged", "left_maze")
# what drives the failures and the differences: one number per sample and perturbation
DRIVERS = {
    "offset": lambda d: np.linalg.norm(d[["offset_x", "offset_y", "offset_z"]].to_numpy(), axis=1),
    "mass_ratio": lambda d: d["mass_ratio"].to_numpy(),
    **{f"inertia_scale_{c}": (lambda d, c=c: d[f"inertia_scale_{c}"].to_numpy()) for c in "xyz"},
    "force": lambda d: np.linalg.norm(d[["force_x", "force_y", "force_z"]].to_numpy(), axis=1),
}
KEY = ("experiment", "omega_d", "gain_set", "sample")


def draw(settings: RobustnessConfig, sample: int) -> dict:
    """Sample ``sample``'s start offset, model errors and noise seed, from its own stream
    default_rng([seed, sample]): the same for every law, lambda and experiment, and for any
    chunking."""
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


def _check_starts(cfg: RmpConfig, experiment: Experiment) -> None:
    """Every sample's start inside the maze, clear of the walls."""
    r = cfg.study.robustness
    start = experiment.curve.position(np.zeros(1))[0] + np.asarray(cfg.experiment.initial.offset, dtype=float)
    starts = start + np.array([[draw(r, j)[f"offset_{x}"] for x in "xyz"] for j in range(r.samples)])
    outside = ~experiment.maze.inside(starts) | (experiment.maze.clearance(starts) <= 0)
    if outside.any():
        raise UserError(
            f"study.robustness.offset_radius = {r.offset_radius:g} puts the start of sample "
            f"{int(np.argmax(outside))} ({starts[np.argmax(outside)].round(3).tolist()}) outside the maze"
        )


def _chunks(r: RobustnessConfig, task: dict) -> list[dict]:
    return [
        task | {"samples": list(range(first, min(first + r.chunk_size, r.samples)))}
        for first in range(0, r.samples, r.chunk_size)
    ]


def plan(cfgs: Sequence[RmpConfig]) -> list[dict]:
    """The Monte-Carlo's chunks of ``chunk_size`` samples: per experiment, Omega_d method and
    (paired) rate, every gain set at lambda = 0 and each lambda; (own gains) per law. What a
    flight would refuse is refused here (the reference, which no law changes, and every
    sample's start, once per experiment), before anything runs."""
    tasks = []
    for cfg in cfgs:
        r = cfg.study.robustness
        _check_starts(cfg, Experiment.build(cfg))
        if r.protocol == "own_gains":
            for c, omega_d in ((c, o) for c in r.controllers for o in r.omega_d):
                law_cfg = replaced(with_controller(cfg, str(c)), {"controller.omega_d": str(omega_d)})
                check(law_cfg, reference=False)
                gains = [float(getattr(law_cfg.gains, k)) for k in GAIN_KEYS]
                lam = float(law_cfg.controller.lam or 0.0)
                tasks += _chunks(
                    r, {"config": law_cfg, "refine": 1, "sets": {str(c): gains}, "runs": [(gains, lam)]}
                )
            continue
        law = with_controller(cfg, "preconditioned")
        s = settings(law)
        sets = {name: list(g) for name, g in gain_sets(law, s).items()}
        lams = (0.0, *sorted(set(map(float, r.lams))))
        runs = [(list(g), lam) for g in dict.fromkeys(map(tuple, sets.values())) for lam in lams]
        for omega_d in r.omega_d:
            for refine in (1, s.band.refine) if s.band.measured else (1,):
                rate = cfg.sim.control_rate * refine
                run_cfg = replaced(law, {"controller.omega_d": str(omega_d), "sim.control_rate": rate})
                check(run_cfg, reference=False)
                tasks += _chunks(r, {"config": run_cfg, "refine": refine, "sets": sets, "runs": runs})
    return tasks


def _label(sets: dict[str, list], gains) -> str:
    return "+".join(name for name, g in sets.items() if tuple(g) == tuple(gains))


def run_robustness_chunk(task: dict) -> list[dict]:
    """Worker entry point: fly one chunk of samples, each at every (gains, lambda) of the
    task, as one batch (the samples' noise held over ``refine`` periods)."""
    from rmp.sim.engine import Noise, Perturbation

    cfg = task["config"]
    r, test = cfg.study.robustness, cfg.sweep.success
    flights = [(draw(r, s), g, lam) for s in task["samples"] for g, lam in task["runs"]]
    draws = pd.DataFrame([d for d, _, _ in flights])

    def xyz(prefix):
        return draws[[f"{prefix}_{c}" for c in "xyz"]].to_numpy()

    n = r.noise
    perturbation = Perturbation(
        xyz("offset"),
        xyz("inertia_scale"),
        draws["mass_ratio"].to_numpy(),
        xyz("force"),
        Noise((n.position, n.velocity, n.rates, n.attitude), draws["noise_seed"].to_numpy(), task["refine"]),
    )
    gains = np.array([g for _, g, _ in flights])
    paired = r.protocol == "paired"
    lams = np.array([lam for _, _, lam in flights]) if paired else None
    result = Experiment.cached(cfg).fly(
        gains, settle_time=test.settle_time, perturbation=perturbation, lam=lams
    )
    head = {"experiment": cfg.experiment.name, "protocol": str(r.protocol)}
    method = {"omega_d": str(cfg.controller.omega_d), "refine": task["refine"]}
    columns = ("status", "success", "reason", "stop_time") + ROBUSTNESS_COLUMNS
    return [
        head
        | {
            "controller": "euclidean" if paired and lam == 0 else str(cfg.controller.name)
        }  # lambda = 0: that law
        | method
        | {"gain_set": _label(task["sets"], g), **dict(zip(GAIN_KEYS, g)), "lam": float(lam)}
        | d
        | {k: s[k] for k in columns}
        for (d, g, lam), s in zip(flights, score_batch(result, test, "thrust_and_torque"))
    ]


def study(
    cfgs: Sequence[RmpConfig], tasks: list[dict], out: Path, mapper: Mapper, progress: Progress = None
) -> dict[Path, object]:
    """Run the :func:`plan` of ``cfgs`` and return the study's tables: the flights
    and (paired) the judged comparisons, their summary, the per-measure shares and the
    drivers; (own gains) the per-law summary."""
    total, done, chunks = sum(len(t["samples"]) * len(t["runs"]) for t in tasks), 0, {}
    for i, rows in mapper(tasks, run_robustness_chunk):
        chunks[i] = rows
        done += len(rows)
        if progress:
            progress(done, total)
    table = pd.DataFrame([row for i in sorted(chunks) for row in chunks[i]])
    if cfgs[0].study.robustness.protocol == "own_gains":
        return {
            Path(files.ROBUSTNESS): table.drop(columns="refine"),
            Path(files.ROBUSTNESS_SUMMARY): own_gains_summary(table),
        }
    tabs = paired_tables(table, pr.band_rule(cfgs[0].compare))
    return {Path(name): tabs[key] for key, name in files.ROBUSTNESS_FILES.items()}


def paired_tables(table: pd.DataFrame, rule: pr.BandRule) -> dict[str, pd.DataFrame]:
    """The paired protocol's tables from its flights (both rates): ``runs`` (one row per
    flight at the configured rate, with the finer rate's measures and the error), ``paired``
    (per sample, lambda and measure, long), ``verdicts`` (per sample and lambda: the kinds, the
    outcome and which side failed), ``summary``, ``measures`` and ``drivers``."""
    coarse = table[table["refine"] == 1].drop(columns="refine").reset_index(drop=True)
    fine = {(*(row[c] for c in KEY), row["lam"]): row for _, row in table[table["refine"] > 1].iterrows()}
    base = {tuple(row[c] for c in KEY): row for _, row in coarse[coarse["lam"] == 0].iterrows()}
    runs, paired, verdicts = [], [], []
    for _, row in coarse.iterrows():
        key = tuple(row[c] for c in KEY)
        f = fine.get((*key, row["lam"]))
        mine, extra = pr.row_measures(row), {}
        if f is not None:
            extra["status_fine"] = f["status"]
            for name, value in pr.row_measures(f).items():
                if name != "status":
                    extra[f"{name}_fine"] = value
                    extra[f"{name}_error"] = float(rule.error(mine[name], value))
        runs.append(dict(row) | extra)
        if row["lam"] == 0:
            continue
        b, fb = base[key], fine.get((*key, 0.0))
        pair = (None, None) if f is None else (pr.row_measures(f), pr.row_measures(fb))
        rows, kinds = pr.judge_pair(rule, mine, pr.row_measures(b), *pair)
        head = dict(zip(KEY, key)) | {"lam": row["lam"], "status": row["status"], "base_status": b["status"]}
        paired += [head | r for r in rows]
        verdicts.append(
            head | kinds | {"outcome": pr.outcome(dict(zip(MEASURES, (r["verdict"] for r in rows))))}
        )
    verdicts = pd.DataFrame(verdicts)
    failed, base_failed = verdicts["status"] != "ok", verdicts["base_status"] != "ok"
    verdicts["fails"] = np.select(
        [failed & base_failed, base_failed, failed], ["both", "lambda_0", "lambda"], "neither"
    )
    paired = pd.DataFrame(paired)
    return {
        "runs": pd.DataFrame(runs),
        "paired": paired,
        "verdicts": verdicts,
        "summary": paired_summary(verdicts),
        "measures": measure_shares(paired),
        "drivers": drivers(coarse, paired),
    }


GROUP = ["experiment", "omega_d", "gain_set", "lam"]


def paired_summary(verdicts: pd.DataFrame) -> pd.DataFrame:
    """Per experiment, Omega_d method, gain set and lambda: the failures of each side by kind
    and as paired outcomes, with 95 % intervals of each side's failure rate, and the share of
    samples with each outcome (better, trade-off, worse, tie, failed, unresolved)."""
    rows = []
    for key, part in verdicts.groupby(GROUP, sort=False):
        n = len(part)
        row = dict(zip(GROUP, key)) | {"samples": n}
        for side, status in (("lambda_0", "base_status"), ("lambda", "status")):
            k = int((part[status] != "ok").sum())
            lo, hi = wilson(k, n)
            row |= {f"{side}_failed": k, f"{side}_failed_lo": float(lo), f"{side}_failed_hi": float(hi)}
            row |= {f"{side}_{kind}": int((part[status] == kind).sum()) for kind in FAILURES}
        row |= {f"fails_{w}": int((part["fails"] == w).sum()) for w in ("both", "lambda_0", "lambda")}
        for o in pr.OUTCOMES:
            row[f"share_{o.replace('-', '_')}"] = float((part["outcome"] == o).mean())
        rows.append(row)
    return pd.DataFrame(rows)


def measure_shares(paired: pd.DataFrame) -> pd.DataFrame:
    """Per experiment, Omega_d method, gain set, lambda and measure: the shares of samples in
    which the preconditioner is clearly better, tied, clearly worse, and in which a side
    failed or the finer rate ends otherwise; Wilson intervals of the better and worse shares;
    the median difference over the samples both sides flew."""
    rows = []
    for key, part in paired.groupby([*GROUP, "measure"], sort=False):
        n = len(part)
        row = dict(zip([*GROUP, "measure"], key)) | {"samples": n}
        for v in pr.VERDICTS:
            k = int((part["verdict"] == v).sum())
            row[f"share_{v}"] = k / n
            if v in ("better", "worse"):
                lo, hi = wilson(k, n)
                row |= {f"share_{v}_lo": float(lo), f"share_{v}_hi": float(hi)}
        flown = part[~part["verdict"].isin(["failed", "unresolved"])]
        row["median_diff"] = float(flown["diff"].median()) if len(flown) else np.nan
        rows.append(row)
    return pd.DataFrame(rows).dropna(axis=1, how="all")


def drivers(flights: pd.DataFrame, paired: pd.DataFrame) -> pd.DataFrame:
    """Spearman's rank correlation of each perturbation (the start offset's size, the mass
    ratio, the inertia scales, the force's size) with each side's failure (lambda = 0 and each
    lambda) and with each measure's paired difference over the samples both sides flew; Holm's
    and Benjamini-Hochberg's corrections over the whole family. Measurement noise has the same
    standard deviations in every sample: it is no driver over the samples."""

    def tests(key: dict, target: str, x: pd.DataFrame, y) -> list[dict]:
        found = ((name, pr.rank_correlation(of(x), y)) for name, of in DRIVERS.items())
        return [key | {"target": target, "parameter": name} | test for name, test in found if test]

    rows = []
    for key, part in flights.groupby(GROUP, sort=False):
        rows += tests(dict(zip(GROUP, key)), "failed", part, (part["status"] != "ok").to_numpy(float))
    draws = flights[flights["lam"] == 0].set_index(list(KEY))
    for key, part in paired.groupby([*GROUP, "measure"], sort=False):
        flown = part[~part["verdict"].isin(["failed", "unresolved"])]
        x = draws.loc[list(zip(*(flown[c] for c in KEY)))] if len(flown) else draws.iloc[:0]
        rows += tests(dict(zip(GROUP, key[:-1])), key[-1], x, flown["diff"].to_numpy())
    return pr.corrected(rows, [*GROUP, "target", "parameter"])


def own_gains_summary(table: pd.DataFrame) -> pd.DataFrame:
    """Per experiment, law and Omega_d method, each law at its own gains: success rate,
    failures by kind, error and effort quantiles, and (by sample, against the Euclidean law
    with the same Omega_d) the share of samples with a lower RMS error."""
    rows = []
    for (e, c, o), part in table.groupby(["experiment", "controller", "omega_d"], sort=False):
        ok = part[part["status"] == "ok"]
        row = {"experiment": e, "protocol": "own_gains", "controller": c, "omega_d": o, "samples": len(part)}
        row |= {"success_rate": part["success"].mean()}
        row |= {kind: int((part["status"] == kind).sum()) for kind in FAILURES}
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
    """The summary as a table: (paired) per experiment, gain set and lambda, each side's
    failures and the outcomes' shares; (own gains) per law."""
    from rmp.output.terminal import table

    frame = outputs[Path(files.ROBUSTNESS_SUMMARY)]
    if "lam" not in frame:
        return table(frame)
    columns = [*GROUP, "samples", "lambda_0_failed", "lambda_failed", "fails_both"]
    columns += [f"share_{o.replace('-', '_')}" for o in pr.OUTCOMES]
    return table(frame[columns], "each sample's draw at lambda = 0 and at lambda, the same gains")
