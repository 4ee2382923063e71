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
from omegaconf import DictConfig, OmegaConf

from rmp.errors import RunError, UserError, one_line
from rmp.output import files
from rmp.output.files import write_text
from rmp.setup.build import choice, number
from rmp.studies.executors import Mapper
from rmp.studies.lambda_study import Progress
from rmp.studies.sweep import _leaves

METHODS = ("lhs", "sobol")
STATE = ".sensitivity"
VERDICTS = ("better", "tie", "worse", "failed")


def settings(cfg: DictConfig) -> dict:
    """``study.sensitivity``, validated, as a plain dict (ranges as dotted key -> (low, high))."""
    node, path = cfg.study.sensitivity, "study.sensitivity"
    samples, seed = number(node, "samples", path, low=0), number(node, "seed", path, low=0, strict=False)
    if samples != int(samples) or seed != int(seed):
        raise UserError(f"{path}.samples and {path}.seed must be whole numbers; got {samples:g}, {seed:g}")
    method = choice(node, "method", path, METHODS)
    if method == "sobol" and int(samples) & (int(samples) - 1):
        raise UserError(f"{path}.method=sobol needs a power of 2 samples; got {int(samples)}")
    lams = [float(v) for v in node.lams]
    if not lams or min(lams) <= 0:
        raise UserError(f"{path}.lams must list lambdas > 0; got {lams}")
    ranges = {}
    container = OmegaConf.to_container(cfg, resolve=True)
    keys = dict(_leaves({k: v for k, v in container.items() if k != "study"}))  # what a range may name
    for key, pair in _leaves(OmegaConf.to_container(node.ranges)):
        low_high = isinstance(pair, list) and len(pair) == 2
        if not low_high or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in pair):
            raise UserError(f"{path}.ranges.{key} must be [low, high]; got {pair!r}")
        if not pair[0] < pair[1]:
            raise UserError(f"{path}.ranges.{key} must have low < high; got {pair}")
        current = keys.get(key)
        if isinstance(current, bool) or not isinstance(current, float):
            raise UserError(f"{path}.ranges.{key}: '{key}' is not a real-valued config key")
        ranges[key] = (float(pair[0]), float(pair[1]))
    if not ranges:
        raise UserError(f"{path}.ranges is empty: nothing to sample")
    engine = choice(node, "engine", path, ("numpy", "jax"))
    return {
        "samples": int(samples),
        "seed": int(seed),
        "method": method,
        "lams": lams,
        "ranges": ranges,
        "engine": engine,
    }


def design(s: dict) -> np.ndarray:
    """(samples, parameters) points of the seeded design, scaled to the ranges."""
    from scipy.stats import qmc

    d = len(s["ranges"])
    if s["method"] == "lhs":
        unit = qmc.LatinHypercube(d=d, seed=np.random.default_rng(s["seed"])).random(s["samples"])
    else:
        unit = qmc.Sobol(d=d, scramble=True, seed=np.random.default_rng(s["seed"])).random(s["samples"])
    low, high = np.array(list(s["ranges"].values())).T
    return low + unit * (high - low)


def sensitivity_tasks(cfgs: Sequence[DictConfig]) -> list[dict]:
    """One task per sample: its values and both experiments' configs with them (plain dicts),
    flown with the paired ablation's settings ``lams`` and the exact tensor."""
    s = settings(cfgs[0])
    if cfgs[0].controller.name != "preconditioned":
        raise UserError(
            f"rmp study sensitivity needs controller=preconditioned; got {cfgs[0].controller.name}"
        )
    tasks = []
    for j, point in enumerate(design(s)):
        values = dict(zip(s["ranges"], map(float, point)))
        configs = []
        for cfg in cfgs:
            run = OmegaConf.create(OmegaConf.to_container(cfg, resolve=True))
            for key, value in values.items():
                OmegaConf.update(run, key, value, merge=False)
            OmegaConf.update(run, "compare.lams", s["lams"], merge=False)
            OmegaConf.update(run, "compare.tensors", ["exact"], merge=False)
            OmegaConf.update(run, "sim.engine", s["engine"], merge=False)
            configs.append(OmegaConf.to_container(run))
        tasks.append({"sample": j, "values": values, "configs": configs})
    return tasks


def run_sample(task: dict) -> list[dict]:
    """Worker entry point: one sample's paired ablation, as one row (failed, with the reason,
    when its config cannot fly)."""
    from rmp.studies import compare as cp
    from rmp.studies.executors import connect

    row = {"sample": task["sample"], **task["values"]}
    try:
        cfgs = [OmegaConf.create(c) for c in task["configs"]]
        work = cp.tasks(cfgs)
        tabs, _, _ = cp.run(cfgs, work, connect("local", 1))
    except (UserError, RunError) as exc:
        return [row | {"status": "failed", "reason": one_line(exc)}]
    whole = tabs["paired"]
    whole = whole[(whole["segment"] == "all") & (whole["tensor"] == "exact")]
    for r in whole.itertuples():
        claim = f"{r.experiment}_{r.gain_set}_lam{r.lam:g}"
        delta = float("nan") if r.verdict == "failed" else float(r.d_pos_rms)  # no truncated flights
        row |= {f"{claim}_d_pos_rms": delta, f"{claim}_verdict": r.verdict}
    return [row | {"status": "ok", "reason": "ok"}]


def _fingerprint(tasks: list[dict]) -> str:
    return hashlib.sha256(json.dumps(tasks, sort_keys=True).encode()).hexdigest()


def sensitivity_study(
    cfgs: Sequence[DictConfig], tasks: list[dict], out: Path, mapper: Mapper, progress: Progress = None
) -> dict[Path, object]:
    """Fly the samples not yet in ``out``/.sensitivity (the same design resumes; another one
    starts over) and return the tables: one row per sample, the claims' distribution, the
    drivers."""
    state = Path(out) / STATE
    key = _fingerprint(tasks)
    stamp = state / "fingerprint"
    if not stamp.is_file() or stamp.read_text() != key:  # another design, or samples of unknown origin
        for old in state.glob("sample_*.json"):
            old.unlink()
    write_text(stamp, key)
    rows = {}
    for path in state.glob("sample_*.json"):
        row = json.loads(path.read_text())
        rows[row["sample"]] = row
    todo = [t for t in tasks if t["sample"] not in rows]
    if progress:
        progress(len(rows), len(tasks))
    for _, (row,) in mapper(todo, run_sample):
        write_text(state / f"sample_{row['sample']:05d}.json", json.dumps(row, sort_keys=True))
        rows[row["sample"]] = row
        if progress:
            progress(len(rows), len(tasks))
    names = list(tasks[0]["values"]) if tasks else []
    table = pd.DataFrame([rows[i] for i in sorted(rows)])
    fixed = ["sample", *names, "status", "reason"]  # then the claims, sorted: fresh or read back alike
    table = table[fixed + sorted(c for c in table.columns if c not in fixed)]
    return {
        Path(files.SENSITIVITY): table,
        Path(files.SENSITIVITY_SUMMARY): summary(table),
        Path(files.SENSITIVITY_DRIVERS): drivers(table, names),
    }


def _claims(table: pd.DataFrame) -> list[str]:
    return [c[: -len("_verdict")] for c in table.columns if c.endswith("_verdict")]


def summary(table: pd.DataFrame) -> pd.DataFrame:
    """Per claim (experiment, gain set, lambda): the share of samples in which the
    preconditioner is clearly better, tied, clearly worse or failed, and the spread of ΔRMS."""
    rows = []
    n = len(table)
    for claim in _claims(table):
        experiment, rest = claim.split("_", 1)
        gain_set, lam = rest.rsplit("_lam", 1)
        verdicts = table[f"{claim}_verdict"].fillna("failed")
        delta = table[f"{claim}_d_pos_rms"].dropna()
        rows.append(
            {"experiment": experiment, "gain_set": gain_set, "lam": float(lam), "samples": n}
            | {f"share_{v}": float((verdicts == v).sum() / n) for v in VERDICTS}
            | {
                "share_sample_failed": float((table["status"] != "ok").sum() / n),
                "d_pos_rms_median": float(delta.median()) if len(delta) else float("nan"),
                "d_pos_rms_p10": float(delta.quantile(0.1)) if len(delta) else float("nan"),
                "d_pos_rms_p90": float(delta.quantile(0.9)) if len(delta) else float("nan"),
            }
        )
    return pd.DataFrame(rows)


def drivers(table: pd.DataFrame, names: Sequence[str]) -> pd.DataFrame:
    """Spearman's rank correlation of each parameter with each claim's ΔRMS, over the samples
    that flew (NaN where fewer than 3 did, or where either is constant)."""
    from scipy.stats import spearmanr

    rows = []
    for claim in _claims(table):
        delta = table[f"{claim}_d_pos_rms"]
        flown = delta.notna()
        for name in names:
            x, y = table.loc[flown, name], delta[flown]
            ok = flown.sum() >= 3 and x.nunique() > 1 and y.nunique() > 1
            rho, p = spearmanr(x, y) if ok else (np.nan, np.nan)
            rows.append({"claim": claim, "parameter": name, "spearman": float(rho), "p_value": float(p)})
    return pd.DataFrame(rows)
