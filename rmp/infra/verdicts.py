"""The paired ablation's tables from its Traces: one row per flight (``runs``), per comparison,
segment and measure (``paired``, long), per comparison (``verdicts``: tracking, effort, success,
the outcome) and the paper's protocol; each difference judged against its band
(rmp.infra.paired). The text made of them is rmp.output.verdict's."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np
import pandas as pd

from rmp.config.schema import RmpConfig
from rmp.control.laws import GAIN_KEYS
from rmp.infra import paired as pr
from rmp.infra.paired import MEASURES, BandRule
from rmp.infra.traces import Trace, decay_rate, slow_rate
from rmp.world.maze import corridor_masks


@dataclass(frozen=True)
class CompareSettings:
    """What the ablation flies and judges by (``compare``): the lambdas (0 first, the law's own
    among them), the tensors and gain sets, the band, the transient's end, the fit window."""

    lams: tuple[float, ...]
    lam: float  # the law's configured lambda, the verdict's lead
    tensors: tuple[str, ...]
    gain_sets: tuple[str, ...]
    band: BandRule
    transient_tol: float
    fit_window: tuple[float, float]
    plant: str  # in words: 'the ideal body', "rotorpy's hummingbird (plant=multirotor)"


def settings(cfg: RmpConfig) -> CompareSettings:
    """``cfg.compare`` (checked when composed) with the law's lambda."""
    c, lam = cfg.compare, float(cfg.controller.lam or 0.0)
    return CompareSettings(
        tuple(sorted({0.0, lam, *map(float, c.lams)})),
        lam,
        tuple(map(str, c.tensors)),
        tuple(c.gain_sets),
        pr.band_rule(c),
        c.transient_tol,
        (float(c.fit_window[0]), float(c.fit_window[1])),
        plant_words(cfg),
    )


def plant_words(cfg: RmpConfig) -> str:
    """The plant a config flies, and the trajectory when it is not the maze's, in words."""
    kind = str(cfg.plant.kind)
    plant = "the ideal body" if kind == "ideal" else f"rotorpy's {cfg.vehicle.name} (plant={kind})"
    where = str(cfg.trajectory.kind)
    return plant if where == "maze" else f"{plant}, {where}"


def _segments(base: Trace, n: int, tol: float) -> tuple[float, dict[str, np.ndarray]]:
    """The split time (the baseline's ||e_q|| first below ``tol``) and each segment's mask."""
    t = base.t[:n]
    below = np.flatnonzero(base.pos[:n] < tol)
    split = float(t[below[0]]) if len(below) else float(t[-1]) + base.dt * base.refine
    masks = {"all": np.ones(n, bool), "transient": t < split, "rest": t >= split}
    masks |= {f"corridor {c}": mask for c, mask in corridor_masks(base.corridor[:n])[1:]}
    return split, masks


def _label(sets: dict[str, list], gains: tuple) -> str:
    return "+".join(name for name, g in sets.items() if tuple(g) == tuple(gains))


def _pointwise(rule: BandRule, name: str, a: Trace, b: Trace, fa, fb, n: int) -> np.ndarray:
    """Each sample's verdict on series ``name`` (pos, vel, u2) as :meth:`BandRule.direction`
    (-1 clearly lower, 0 tied, +1 clearly higher): against the pointwise band of the same
    samples of the refined flights (a tie where a refined flight stopped), or the fixed band."""
    x, y = getattr(a, name)[:n], getattr(b, name)[:n]
    measure = f"{name}_rms" if name != "u2" else "u2_l2"
    if not rule.measured:
        return rule.direction(measure, x, y)

    def fine(trace):
        values = np.full(n, np.nan)
        m = min(n, len(trace.t))
        values[:m] = getattr(trace, name)[:m]
        return values

    return rule.direction(measure, x, y, fine(fa), fine(fb))  # NaN past a stop: no finite band, a tie


def _judged(rule: BandRule, name: str, a: Trace, b: Trace, fine: tuple, n: int, mask) -> dict:
    """One measure of one comparison and segment: both values, the difference at both rates and
    extrapolated, its band, the verdict. The finer rate's values are taken over the part all
    four flights (both rates) flew; where a refined flight ends differently from its own at the
    configured rate the verdict is ``unresolved``, and where a flight at the configured rate
    fails, ``failed``."""
    va, vb = a.measure(name, n, mask), b.measure(name, n, mask)
    resolved, finer = True, ()
    if rule.measured:
        fa, fb = fine
        m = min(n, len(fa.t), len(fb.t))
        resolved = fa.status == a.status and fb.status == b.status and mask[:m].any()
        finer = tuple(f.measure(name, m, mask[:m]) if mask[:m].any() else v for f, v in ((fa, va), (fb, vb)))
    j = rule.judge(name, va, vb, *finer)
    flew = a.status == "ok" and b.status == "ok"
    if not flew and MEASURES[name].kind != "success":
        verdict = "failed"
    else:
        verdict = j.verdict if resolved else "unresolved"
    row = {
        "measure": name,
        "base": vb,
        "value": va,
        "diff": j.diff,
        "rel_diff": (va - vb) / abs(vb) if vb else 0.0,
    }
    row |= pr.row_of(j, verdict)
    series = MEASURES[name].series
    if series is not None:
        direction = _pointwise(rule, series, a, b, *fine, n)
        better, tie, worse = pr.shares(direction[mask])
        row |= {"share_better": better, "share_tie": tie, "share_worse": worse}
    return row


def tables(
    coarse: list[Trace], fine: dict[tuple, Trace], sets: dict[str, dict[str, list]], s: CompareSettings
) -> dict[str, pd.DataFrame]:
    """``runs`` (one row per flight), ``paired`` (per comparison, segment and measure, long),
    ``verdicts`` (per comparison: tracking, effort, success and the outcome) and ``protocol``
    (the paper's: each law with its own gains)."""
    base = {(t.experiment, t.gains): t for t in coarse if t.lam == 0}
    runs, paired, verdicts = [], [], []
    for f in coarse:
        label = _label(sets[f.experiment], f.gains)
        head = {"experiment": f.experiment, "gain_set": label, **dict(zip(GAIN_KEYS, f.gains))}
        head |= {"tensor": "none" if f.lam == 0 else f.tensor, "lam": f.lam}
        runs.append(head | _run_row(f, fine.get(f.key), s))
        if f.lam == 0:
            continue
        b = base[(f.experiment, f.gains)]
        pair = (fine.get(f.key), fine.get(b.key))
        n = min(len(f.t), len(b.t))
        split, masks = _segments(b, n, s.transient_tol)
        head |= {"tensor": f.tensor, "plant": s.plant, "status": f.status, "base_status": b.status}
        head |= {"split_time": split, "band_rule": s.band.mode, "practical": s.band.practical}
        judged = {}
        for segment, mask in masks.items():
            if not mask.any():
                continue
            where = {"segment": segment, "t_from": float(b.t[:n][mask][0]), "t_to": float(b.t[:n][mask][-1])}
            for name, m in MEASURES.items():
                if segment == "all" or m.segments:
                    row = head | where | _judged(s.band, name, f, b, pair, n, mask)
                    paired.append(row)
                    if segment == "all":
                        judged[name] = row["verdict"]
        kinds = {
            k: pr.kind_verdict([v for n_, v in judged.items() if MEASURES[n_].kind == k]) for k in pr.KINDS
        }
        messages = {"message": f.message, "base_message": b.message}
        if s.band.measured:
            messages |= {"status_fine": pair[0].status, "base_status_fine": pair[1].status}
        verdicts.append(
            head | kinds | {"outcome": pr.outcome(judged), "category": pr.category(kinds)} | messages
        )
    return {
        "runs": pd.DataFrame(runs),
        "paired": pd.DataFrame(paired),
        "verdicts": pd.DataFrame(verdicts),
        "protocol": protocol(coarse, fine, sets, s),
    }


def _run_row(f: Trace, fine: Optional[Trace], s: CompareSettings) -> dict:
    """One flight's row: status, every measure over the whole flight, the fitted decay rate and
    the slow root; with a measured band also the refined flight's measures and the error."""
    n = len(f.t)
    row = {"status": f.status, "message": f.message, "stop_time": float(f.t[-1]), "reason": f.reason}
    row |= {name: f.measure(name, n) for name in MEASURES}
    row |= {
        "decay_rate": decay_rate(f.t, f.pos, s.fit_window),
        "slow_rate": slow_rate(f.gains[1], f.gains[2]),
    }
    if fine is not None:
        m = min(n, len(fine.t))  # the error over the part both rates flew
        row["status_fine"] = fine.status
        for name in MEASURES:
            row[f"{name}_fine"] = fine.measure(name, len(fine.t))
            row[f"{name}_error"] = float(s.band.error(f.measure(name, m), fine.measure(name, m)))
    return row


def protocol(
    coarse: list[Trace], fine: dict[tuple, Trace], sets: dict[str, dict[str, list]], s: CompareSettings
) -> pd.DataFrame:
    """The paper's protocol, each law with its own gains: the preconditioned law (``*preconditioned``
    gains, lambda = the law's, first tensor) against the Euclidean law (``*euclidean`` gains), and
    the control that removes the preconditioner: the same preconditioned gains at lambda = 0.
    The shares use the position error's pointwise band."""
    find = {t.key: t for t in coarse}
    rows = []
    for e, named in sets.items():
        for name, g in named.items():
            partner = (
                name[: -len("preconditioned")] + "euclidean" if name.endswith("preconditioned") else None
            )
            if partner not in named:
                continue
            euclid = find[(e, None, 0.0, tuple(named[partner]))]
            for lam in (s.lam, 0.0):
                f = find[(e, s.tensors[0] if lam else None, lam, tuple(g))]
                n = min(len(f.t), len(euclid.t))
                direction = _pointwise(s.band, "pos", f, euclid, fine.get(f.key), fine.get(euclid.key), n)
                better, tie, worse = pr.shares(direction)
                rows.append(
                    {
                        "experiment": e,
                        "precond_gains": name,
                        "euclid_gains": partner,
                        "lam": lam,
                        "status": f.status,
                        "lower_fraction": float(np.mean(f.pos[:n] < euclid.pos[:n])),
                        "better": better,
                        "tie": tie,
                        "worse": worse,
                        "pos_rms": f.measure("pos_rms", n),
                        "pos_rms_euclid": euclid.measure("pos_rms", n),
                    }
                )
    columns = ["experiment", "precond_gains", "euclid_gains", "lam", "status", "lower_fraction"]
    columns += ["better", "tie", "worse", "pos_rms", "pos_rms_euclid"]
    return pd.DataFrame(rows, columns=columns)  # no rows without a preconditioned/euclidean pair
