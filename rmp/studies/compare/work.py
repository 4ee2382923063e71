"""The paired ablation (docs/compare.md): the same gains flown with the preconditioner at
lambda and at lambda = 0, so that the only change between two flights is T.

One batched simulation per experiment holds both tensor forms and every gain set at every
lambda (lambda and the form are batch axes); lambda = 0 is the Euclidean law bit for bit. With the measured
band each batch is flown again at ``compare.refine`` times the control rate, and every
measure of every comparison is judged against the numerical error those flights measure
(rmp.infra.paired). The text is rmp.output.verdict's.
"""

from __future__ import annotations

from itertools import zip_longest
from pathlib import Path
from typing import Optional, Sequence

import numpy as np
import pandas as pd

from rmp.config.compose import compose
from rmp.config.schema import RmpConfig
from rmp.config.values import replaced
from rmp.control.laws import GAIN_KEYS
from rmp.errors import UserError
from rmp.flights.experiment import Experiment, build_gains, check
from rmp.infra.traces import Trace, traces
from rmp.infra.verdicts import CompareSettings, settings, tables
from rmp.output import ablation_text, files
from rmp.output import verdict as text


def gain_sets(cfg: RmpConfig, s: CompareSettings) -> dict[str, tuple[float, ...]]:
    """The gain sets ``compare.gain_sets`` names for ``cfg``'s experiment, by label: the
    configured ones, or a law's configured gains for the experiment (conf/gains)."""
    out = {}
    for name in s.gain_sets:
        law = (
            cfg
            if name == "configured"
            else compose([f"experiment={cfg.experiment.name}", f"controller={name}"])
        )
        g = build_gains(law)
        out[name] = tuple(float(getattr(g, k)[0]) for k in GAIN_KEYS)
    return out


def plan(cfgs: Sequence[RmpConfig], extra: Optional[dict[str, dict[str, tuple]]] = None) -> list[dict]:
    """The ablation's batches, one per experiment: every distinct gain set at every lambda for
    each tensor form (lambda = 0 only with the first: it has no tensor); with a measured band
    each again at ``refine`` times the control rate. ``extra``: more gain sets per
    experiment (label -> gains), e.g. a sweep's selection. What a flight would refuse is
    refused here, before anything flies."""
    out = []
    for cfg in cfgs:
        if cfg.controller.name != "preconditioned":
            raise UserError(f"rmp compare needs controller=preconditioned; got {cfg.controller.name}")
        s = settings(cfg)
        e = cfg.experiment.name
        sets = gain_sets(cfg, s) | {k: tuple(map(float, g)) for k, g in (extra or {}).get(e, {}).items()}
        distinct = list(dict.fromkeys(sets.values()))
        for g in distinct:
            if min(g) < 0 or not np.all(np.isfinite(g)):
                raise UserError(f"compare: gains must be finite and >= 0; got {g}")
        rows = [
            (list(g), lam, tensor)
            for k, tensor in enumerate(s.tensors)
            for g in distinct
            for lam in (s.lams if k == 0 else tuple(lam for lam in s.lams if lam > 0))
        ]
        for refine in (1, s.band.refine) if s.band.measured else (1,):
            rate = cfg.sim.control_rate * refine
            run_cfg = replaced(cfg, {"controller.tensor": s.tensors[0], "sim.control_rate": rate})
            check(run_cfg, reference=refine == 1)
            out.append(
                {
                    "config": run_cfg,
                    "experiment": e,
                    "refine": refine,
                    "sets": {n: list(g) for n, g in sets.items()},
                    "gains": [r[0] for r in rows],
                    "lams": [r[1] for r in rows],
                    "tensors": [r[2] for r in rows],
                }
            )
    width = max(len(task["lams"]) for task in out)  # on jax, every batch flies as wide as the widest
    return [task | {"width": width if str(task["config"].sim.engine) == "jax" else 0} for task in out]


def run_task(task: dict):
    """Worker entry point: fly one batch, recorded; (its Result, None for a refined batch; its
    Traces). A batch narrower than ``task["width"]`` flies with its last run repeated up to it,
    and those repeats are dropped: batches of one width share a compiled program (the jax
    engine pads a batch to 2, 4, ..., 64 runs), whatever the number of gain sets or lambdas."""
    cfg = task["config"]
    experiment = Experiment.cached(cfg)
    runs = len(task["lams"])
    gains, lams, tensors = (_widened(task[k], task.get("width", 0)) for k in ("gains", "lams", "tensors"))
    result = experiment.fly(
        np.array(gains),
        record=True,
        lam=np.array(lams),
        tensor=tensors,
        settle_time=cfg.sweep.success.settle_time,
    )
    result = result.take(slice(0, runs))
    return (result if task["refine"] == 1 else None), traces(task, result, experiment.maze)


def _widened(rows: list, width: int) -> list:
    """``rows`` with the last repeated up to ``width`` (as they are when already as wide)."""
    return rows + rows[-1:] * max(width - len(rows), 0)


def why(cfgs: Sequence[RmpConfig], runs: pd.DataFrame, s_of: dict[str, CompareSettings]) -> pd.DataFrame:
    """Per experiment and gain set: k_q, k_v, the slow root, the fitted decay rates at lambda = 0
    and at the law's lambda, and the damping the preconditioner adds along the reference there
    (``rmp diagnose``'s frozen-time linearisation, tangential part)."""
    from rmp.geometry import linearisation as dg
    from rmp.world.reference import field_derivatives, reference_autodiff

    rows = []
    for cfg in cfgs:
        e, s = cfg.experiment.name, s_of[cfg.experiment.name]
        experiment = Experiment.build(cfg)
        law, field = experiment.controller.law, experiment.field
        autodiff = reference_autodiff(field, str(cfg.sim.engine))  # jets: nothing to compile per field
        ref = experiment.curve.sample(experiment.curve.grid(0.01))
        if law.linearised == "full":
            X, DX, H = field_derivatives(field, "hessian", ref.p, autodiff)
        else:  # Section V's law adds no stiffness: no second derivatives needed
            X, DX = field_derivatives(field, "jacobian", ref.p, autodiff)
            H = np.zeros(DX.shape + (3,))
        lam = s.lam
        dK, dD = dg.added_stiffness_damping(law.linearised, lam * X, lam * DX, lam * H, ref.v, s.tensors[0])
        damping, stiffness = dg.tangential(dD, ref.v), dg.tangential(dK, ref.v)
        part = runs[runs["experiment"] == e]
        for label, group in part.groupby("gain_set", sort=False):
            flown = group[group["tensor"].isin(["none", s.tensors[0]])].set_index("lam")
            r0, r1 = flown.loc[0.0], flown.loc[lam]
            rows.append(
                {
                    "experiment": e,
                    "gain_set": label,
                    "kq": r0["kq"],
                    "kv": r0["kv"],
                    "slow_rate": r0["slow_rate"],
                    "decay_rate_lam0": r0["decay_rate"],
                    "lam": lam,
                    "decay_rate": r1["decay_rate"],
                    "added_damping_min": float(damping.min()),
                    "added_damping_median": float(np.median(damping)),
                    "added_damping_max": float(damping.max()),
                    "added_damping_max_over_kv": float(np.abs(damping).max() / r0["kv"])
                    if r0["kv"]
                    else np.inf,
                    "added_stiffness_min": float(stiffness.min()),
                    "added_stiffness_max": float(stiffness.max()),
                }
            )
    return pd.DataFrame(rows)


def run(cfgs: Sequence[RmpConfig], work: list[dict], mapper, progress=None):
    """Fly the :func:`plan` ``work`` with ``mapper`` and build the tables: (tables by name,
    the Results of the batches at the configured rate, by task position)."""
    s_of = {cfg.experiment.name: settings(cfg) for cfg in cfgs}
    results, coarse, fine, done = {}, [], {}, 0
    total = sum(len(t["lams"]) for t in work)
    order = _schedule(work)
    for j, (result, flown) in mapper([work[i] for i in order], run_task):
        i = order[j]
        if result is not None:
            results[i] = result
        for trace in flown:
            if trace.refine == 1:
                coarse.append(trace)
            else:
                fine[trace.key] = trace
        done += len(work[i]["lams"])
        if progress:
            progress(done, total)
    coarse.sort(key=lambda t: _position(work, t))
    sets = {task["experiment"]: task["sets"] for task in work}
    tabs = tables(coarse, fine, sets, next(iter(s_of.values())))
    tabs["why"] = why(cfgs, tabs["runs"], s_of)
    return tabs, results


def _schedule(work: list[dict]) -> list[int]:
    """The order in which the batches go to the workers: each refined (longer) batch followed by
    one at the configured rate, so that two workers start on two programs at once (neither
    waits for the other's compile) and end together. The tables keep ``work``'s order."""
    fine = [i for i, task in enumerate(work) if task["refine"] != 1]
    coarse = [i for i, task in enumerate(work) if task["refine"] == 1]
    return [i for pair in zip_longest(fine, coarse) for i in pair if i is not None]


def _position(work: list[dict], trace: Trace) -> tuple[int, int]:
    """Where a trace's flight is in ``work`` (task, run): the tables' order, whatever the order
    in which the workers finish."""
    found = _find(work, trace.experiment, trace.refine, trace.gains, trace.lam, trace.tensor)
    if found is None:
        raise KeyError(trace.key)
    return found


def _find(work: list[dict], experiment: str, refine: int, gains, lam: float, tensor) -> Optional[tuple]:
    """(task, run) of the flight of ``experiment`` at ``refine`` times the rate with ``gains`` at
    ``lam`` (and ``tensor`` when lam > 0: lambda = 0 has no tensor), or None."""
    for i, task in enumerate(work):
        if task["refine"] != refine or task["experiment"] != experiment:
            continue
        for j, (g, value, form) in enumerate(zip(task["gains"], task["lams"], task["tensors"])):
            if value == lam and tuple(g) == tuple(gains) and (not lam or form == tensor):
                return i, j
    return None


def context(cfgs: Sequence[RmpConfig], paper: Optional[dict[str, tuple[float, str]]] = None) -> text.Context:
    """What the verdict's text needs to know of the settings."""
    s = settings(cfgs[0])
    return text.Context(
        s.band.text(), s.band.practical_text(), s.lam, s.tensors, s.transient_tol, s.fit_window, paper or {}
    )


def flown_result(work: list[dict], results: dict, experiment: str, gains, lam: float, tensor: Optional[str]):
    """The flight of ``experiment`` with ``gains`` at ``lam`` (and ``tensor`` when lam > 0), as a
    Result of one run; lambda = 0 is the Euclidean law's flight."""
    found = _find(work, experiment, 1, gains, lam, tensor)
    if found is not None:
        return results[found[0]].take(found[1])
    raise UserError(
        f"the ablation did not fly {experiment} with gains {tuple(gains)} at lambda = {lam:g}"
        + ("" if lam == 0 else f" ({tensor} tensor); add it to compare.lams / compare.tensors")
    )


FILES = files.COMPARE_FILES


def outputs(tabs: dict[str, pd.DataFrame], ctx: text.Context) -> dict[Path, object]:
    """The ablation's files: its tables and COMPARE.md."""
    out: dict[Path, object] = {Path(name): tabs[key] for key, name in FILES.items()}
    out[Path(files.COMPARE_MD)] = ablation_text.compare_markdown(tabs, ctx)
    return out


def study(cfgs: Sequence[RmpConfig], work: list[dict], out: Path, mapper, progress=None) -> dict:
    """``rmp compare``: fly ``work`` and return the ablation's files (its tables and COMPARE.md)."""
    tabs, _ = run(cfgs, work, mapper, progress)
    return outputs(tabs, context(cfgs))


def terminal(cfgs: Sequence[RmpConfig], written: dict, folder: Path) -> str:
    """The verdict of the files ``written``, in at most six lines."""
    tabs = {key: written[Path(name)] for key, name in FILES.items()}
    return "\n".join(ablation_text.terminal_lines(tabs, context(cfgs), str(Path(folder) / files.COMPARE_MD)))
