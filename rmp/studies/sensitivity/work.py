"""``rmp study sensitivity``: the paired ablation under the parameters the paper does not
report (docs/studies.md).

A seeded design (Latin hypercube or scrambled Sobol) over ``study.sensitivity.ranges``; at
every sample both experiments' paired ablation (rmp compare: the same gains at lambda = 0 and
at each ``study.sensitivity.lams``) is flown in one worker, so the table does not depend on
the number of workers. A sample whose config fails (say, its reference leaves the maze) is a
failed row with the reason. Finished samples are kept in DIR/.sensitivity, so the same
command resumes.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import Sequence

import numpy as np
import pandas as pd

from rmp.config.checks import leaves
from rmp.config.schema import RmpConfig
from rmp.config.values import from_plain, plain, replaced, select
from rmp.errors import RunError, UserError, one_line
from rmp.flights.experiment import check
from rmp.infra import paired as pr
from rmp.infra.executors import Mapper, Progress
from rmp.output import files
from rmp.output.files import write_text

STATE = ".sensitivity"


def ranges(cfg: RmpConfig) -> dict[str, tuple[float, float]]:
    """``study.sensitivity.ranges`` (each [low, high], checked when composed) as dotted key ->
    (low, high); each key must name a real-valued key of the flown config (a user's field has
    no field.v0)."""
    out = {}
    for key, (low, high) in leaves(cfg.study.sensitivity.ranges):
        current = select(cfg, key) if key.split(".")[0] != "study" else None
        if isinstance(current, bool) or not isinstance(current, float):
            raise UserError(f"study.sensitivity.ranges.{key}: '{key}' is not a real-valued config key")
        out[key] = (float(low), float(high))
    return out


def design(cfg: RmpConfig) -> np.ndarray:
    """(samples, parameters) points of the seeded design, scaled to the ranges."""
    from scipy.stats import qmc

    s, bounds = cfg.study.sensitivity, ranges(cfg)
    seed = np.random.default_rng(s.seed)
    if s.method == "lhs":
        unit = qmc.LatinHypercube(d=len(bounds), seed=seed).random(s.samples)
    else:
        unit = qmc.Sobol(d=len(bounds), scramble=True, seed=seed).random(s.samples)
    low, high = np.array(list(bounds.values())).T
    return low + unit * (high - low)


def plan(cfgs: Sequence[RmpConfig]) -> list[dict]:
    """One task per sample: its values and both experiments' configs with them (plain data),
    flown with the paired ablation's settings ``lams`` and the exact tensor."""
    if cfgs[0].controller.name != "preconditioned":
        raise UserError(
            f"rmp study sensitivity needs controller=preconditioned; got {cfgs[0].controller.name}"
        )
    s = cfgs[0].study.sensitivity
    fixed = {"compare.lams": list(s.lams), "compare.tensors": ["exact"], "sim.engine": str(s.engine)}
    fixed["sim.horizon_block"] = s.horizon_block if s.engine == "jax" else 0
    tasks = []
    for j, point in enumerate(design(cfgs[0])):
        values = dict(zip(ranges(cfgs[0]), map(float, point)))
        configs = []
        for cfg in cfgs:
            try:  # what can be checked without flying is checked for every sample now
                run = replaced(cfg, values | fixed)
                check(run, reference=False)
            except UserError as exc:
                raise UserError(f"study.sensitivity sample {j} ({_point(values)}): {exc}") from None
            configs.append(plain(run))
        tasks.append({"sample": j, "values": values, "configs": configs})
    return tasks


def _point(values: dict) -> str:
    return ", ".join(f"{k}={v:.4g}" for k, v in values.items())


def run_sample(task: dict) -> list[dict]:
    """Worker entry point: one sample's paired ablation (whole flights, every measure, each with
    its band), as one record; failed, with the reason, when its config cannot fly."""
    from rmp.infra.executors import connect
    from rmp.studies.compare import work as cp

    record = {"sample": task["sample"], "values": task["values"], "claims": []}
    try:
        cfgs = [from_plain(c) for c in task["configs"]]
        tabs, _ = cp.run(cfgs, cp.plan(cfgs), connect("local", 1))
    except (UserError, RunError) as exc:
        return [record | {"status": "failed", "reason": one_line(exc)}]
    whole = tabs["paired"]
    whole = whole[(whole["segment"] == "all") & (whole["tensor"] == "exact")]
    record["claims"] = whole[list(CLAIM + RESULT)].to_dict("records")
    return [record | {"status": "ok", "reason": "ok"}]


CLAIM = ("experiment", "gain_set", "lam", "measure")  # what a claim is about
RESULT = ("base", "value", "diff", "band", "verdict")


def _fingerprint(tasks: list[dict]) -> str:
    return hashlib.sha256(json.dumps(tasks, sort_keys=True).encode()).hexdigest()


def _record(path: Path) -> tuple[int, dict] | None:
    """(sample, record) of a finished sample's file; None for a damaged one (flown again)."""
    try:
        record = json.loads(path.read_text(encoding="utf-8"))
        return int(record["sample"]), record
    except (OSError, ValueError, KeyError, TypeError, RecursionError):
        return None


def study(
    cfgs: Sequence[RmpConfig], tasks: list[dict], out: Path, mapper: Mapper, progress: Progress = None
) -> dict[Path, object]:
    """Fly the samples not yet in ``out``/.sensitivity (the same design resumes; another one
    starts over) and return the tables: the samples, the claims per sample (long), their
    distribution over the samples, the drivers."""
    state = Path(out) / STATE
    key = _fingerprint(tasks)
    stamp = state / "fingerprint"
    if not stamp.is_file() or stamp.read_text() != key:  # another design, or samples of unknown origin
        for old in state.glob("sample_*.json"):
            old.unlink()
    write_text(stamp, key)
    records = dict(filter(None, map(_record, sorted(state.glob("sample_*.json")))))
    todo = [t for t in tasks if t["sample"] not in records]
    if progress:
        progress(len(records), len(tasks))
    for _, (record,) in mapper(todo, run_sample):
        text = json.dumps(record, sort_keys=True)
        write_text(state / f"sample_{record['sample']:05d}.json", text)
        records[record["sample"]] = json.loads(text)  # as a resumed run reads it: the same bytes either way
        if progress:
            progress(len(records), len(tasks))
    ordered = [records[i] for i in sorted(records)]
    names = list(tasks[0]["values"]) if tasks else []
    samples = pd.DataFrame(
        [
            {"sample": r["sample"], **{n: r["values"][n] for n in names}, "status": r["status"]}
            | {"reason": r["reason"]}
            for r in ordered
        ]
    )
    claims = pd.DataFrame(
        [{"sample": r["sample"], **c} for r in ordered for c in r["claims"]],
        columns=["sample", *CLAIM, *RESULT],
    )
    share = cfgs[0].study.sensitivity.share
    used = {cfg.experiment.name: cfg.experiment.reference_field for cfg in cfgs}
    return {
        Path(files.SENSITIVITY_SAMPLES): samples,
        Path(files.SENSITIVITY): claims,
        Path(files.SENSITIVITY_SUMMARY): summary(claims, samples, share),
        Path(files.SENSITIVITY_DRIVERS): drivers(samples, claims, names, used),
    }


FLOWN_VERDICTS = ("better", "negligible", "tie", "worse")  # a claim's verdicts where both flew


def summary(claims: pd.DataFrame, samples: pd.DataFrame, share: float) -> pd.DataFrame:
    """Per claim (experiment, gain set, lambda, measure), over the samples whose config flew:
    the shares in which the preconditioner is clearly better, tied, clearly worse, or whose
    comparison failed (a flight stopped early) or is unresolved; the spread of the difference
    over the comparisons that flew; and the claim's verdict over the design: better (worse,
    tie) when at least ``share`` of those samples say so, else ``mixed``. The samples that could
    not fly at all (their reference fails) are counted apart."""
    n, flown_samples = len(samples), int((samples["status"] == "ok").sum()) if len(samples) else 0
    rows = []
    for key, part in claims.groupby(list(CLAIM), sort=False):
        counts = part["verdict"].value_counts()
        shares = {v: float(counts.get(v, 0)) / flown_samples for v in FLOWN_VERDICTS}
        shares["failed"] = float(counts.get("failed", 0) + counts.get("unresolved", 0)) / flown_samples
        flown = part.loc[~part["verdict"].isin(["failed", "unresolved"]), "diff"]
        lead = max(FLOWN_VERDICTS, key=lambda v: shares[v])
        rows.append(
            dict(zip(CLAIM, key))
            | {"samples": n, "samples_flown": flown_samples}
            | {f"share_{v}": x for v, x in shares.items()}
            | {
                "diff_median": float(flown.median()) if len(flown) else 0.0,
                "diff_p10": float(flown.quantile(0.1)) if len(flown) else 0.0,
                "diff_p90": float(flown.quantile(0.9)) if len(flown) else 0.0,
                "verdict": lead if shares[lead] >= share else "mixed",
            }
        )
    return pd.DataFrame(rows)


def null_by_construction(parameter: str, reference_field: str) -> bool:
    """Whether a claim of an experiment whose reference is ``reference_field``'s integral curve
    cannot depend on ``parameter``: a key of the other experiment's reference field (the
    metric's field X is ``field``, which every experiment reads)."""
    section = parameter.split(".")[0]
    return section in ("field", "alt_field") and section not in ("field", reference_field)


def drivers(
    samples: pd.DataFrame, claims: pd.DataFrame, names: Sequence[str], reference_field: dict[str, str]
) -> pd.DataFrame:
    """Spearman's rank correlation of each parameter with each claim's difference over the
    samples whose comparison flew, for the pairs that are not null by construction, with
    Holm's and Benjamini-Hochberg's corrections over all of them (the family of tests)."""
    rows = []
    values = samples.set_index("sample")
    for key, part in claims.groupby(list(CLAIM), sort=False):
        flown = part[~part["verdict"].isin(["failed", "unresolved"])]
        for name in names:
            if null_by_construction(name, reference_field.get(key[0], "field")):
                continue
            test = pr.rank_correlation(values.loc[flown["sample"], name], flown["diff"])
            if test is not None:
                rows.append(dict(zip(CLAIM, key)) | {"parameter": name} | test)
    return pr.corrected(rows, [*CLAIM, "parameter"])


def terminal(cfgs, outputs: dict, folder: Path) -> str:
    """Each claim's shares over the samples and its verdict, as a table."""
    from rmp.output.terminal import table

    frame = outputs[Path(files.SENSITIVITY_SUMMARY)]
    columns = [
        "experiment",
        "gain_set",
        "lam",
        "measure",
        "share_better",
        "share_tie",
        "share_worse",
        "verdict",
    ]
    return table(frame[columns])
