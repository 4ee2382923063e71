"""The paired ablation (docs/compare.md): the same gains flown with the preconditioner at
lambda and at lambda = 0, so that the only change between two flights is T.

One batched simulation per experiment and tensor form holds every gain set at every lambda
(lambda is a batch axis); lambda = 0 is the Euclidean law bit for bit. With the measured
band each batch is flown again at ``compare.refine`` times the control rate, and every
measure of every comparison is judged against the numerical error those flights measure
(rmp.studies.paired). The text is rmp.output.verdict's.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Optional, Sequence

import numpy as np
import pandas as pd
from omegaconf import DictConfig, OmegaConf

from rmp.control.laws import GAIN_KEYS
from rmp.errors import UserError
from rmp.output import files
from rmp.output import verdict as text
from rmp.studies import paired as pr
from rmp.studies.paired import MEASURES, BandRule
from rmp.studies.sweep import SuccessTest, success_test
from rmp.world.maze import corridor_masks

GAIN_SOURCES = ("euclidean", "preconditioned", "configured")  # compare.gain_sets: whose gains
SERIES = ("pos", "vel", "u2")  # the per-sample series of a trace


@dataclass(frozen=True)
class CompareSettings:
    """``compare``, validated: the lambdas (0 first, the law's own among them), tensors, gain
    sets, the band, the transient's end, the fit window; and the sweep's success test."""

    lams: tuple[float, ...]
    lam: float  # the law's configured lambda, the verdict's lead
    tensors: tuple[str, ...]
    gain_sets: tuple[str, ...]
    band: BandRule
    transient_tol: float
    fit_window: tuple[float, float]
    success: SuccessTest


def settings(cfg: DictConfig) -> CompareSettings:
    """``cfg.compare`` checked, with one-line errors naming the key."""
    from rmp.geometry.metric import FORMS
    from rmp.setup.build import array, choice, number

    node, path = cfg.compare, "compare"
    lams = node.get("lams")
    values = list(OmegaConf.to_container(lams)) if OmegaConf.is_list(lams) else None
    if not values or any(
        isinstance(v, bool) or not isinstance(v, (int, float)) or not np.isfinite(v) or v <= 0 for v in values
    ):
        raise UserError(
            f"compare.lams must be a non-empty list of numbers > 0 (lambda = 0 is always flown); got {lams!r}"
        )
    lam = number(cfg.controller, "lam", "controller", low=0, strict=False)
    tensors = _names(node, "tensors", path, FORMS)
    gain_sets = _names(node, "gain_sets", path, GAIN_SOURCES)
    tie = node.get("tie")
    if not isinstance(tie, DictConfig):
        raise UserError("compare.tie must map position, velocity, relative to numbers")
    band = pr.band_rule(
        choice(node, "band", path, pr.BAND_MODES),
        number(node, "refine", path, low=1, strict=False),
        *(number(tie, k, "compare.tie", low=0, strict=False) for k in ("position", "velocity", "relative")),
    )
    window = array(node, "fit_window", path, (2,))
    if not 0 <= window[0] < window[1]:
        raise UserError(
            f"compare.fit_window must be [start, end] with 0 <= start < end; got {window.tolist()}"
        )
    return CompareSettings(
        tuple(sorted({0.0, lam, *map(float, values)})),
        lam,
        tensors,
        gain_sets,
        band,
        number(node, "transient_tol", path, low=0),
        (float(window[0]), float(window[1])),
        success_test(cfg),
    )


def _names(node: DictConfig, key: str, path: str, allowed: Sequence[str]) -> tuple[str, ...]:
    value = node.get(key)
    names = list(OmegaConf.to_container(value)) if OmegaConf.is_list(value) else None
    if not names or any(n not in allowed for n in names) or len(set(names)) != len(names):
        raise UserError(f"{path}.{key} must list distinct values of {', '.join(allowed)}; got {value!r}")
    return tuple(names)


def gain_sets(cfg: DictConfig, s: CompareSettings) -> dict[str, tuple[float, ...]]:
    """The gain sets ``compare.gain_sets`` names for ``cfg``'s experiment, by label."""
    from rmp.setup.build import build_gains

    out = {}
    for name in s.gain_sets:
        g = build_gains(cfg if name == "configured" else _configured_of(cfg, name))
        out[name] = tuple(float(getattr(g, k)[0]) for k in GAIN_KEYS)
    return out


def _configured_of(cfg: DictConfig, law: str) -> DictConfig:
    """``law``'s configured gains for the experiment (conf/gains), whatever cfg.gains says."""
    from rmp.setup.compose import compose

    return compose([f"experiment={cfg.experiment.name}", f"controller={law}"])


def tasks(cfgs: Sequence[DictConfig], extra: Optional[dict[str, dict[str, tuple]]] = None) -> list[dict]:
    """The ablation's batches as plain dicts, one per experiment and tensor: every distinct gain
    set at every lambda (lambda = 0 only in the first tensor's batch: it has no tensor); with
    the measured band each again at ``refine`` times the control rate. ``extra``: more gain
    sets per experiment (label -> gains), e.g. a sweep's selection. Everything is validated
    here, before anything flies."""
    from rmp.studies.sweep import validate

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
        for refine in (1, s.band.refine) if s.band.measured else (1,):
            for k, tensor in enumerate(s.tensors):
                container = OmegaConf.to_container(cfg, resolve=True)
                container["controller"]["tensor"] = tensor
                container["sim"]["control_rate"] = float(cfg.sim.control_rate) * refine
                validate(OmegaConf.create(container), reference=k == 0 and refine == 1)
                lams = s.lams if k == 0 else tuple(lam for lam in s.lams if lam > 0)
                rows = [(list(g), lam) for g in distinct for lam in lams]
                out.append(
                    {
                        "config": container,
                        "experiment": e,
                        "tensor": tensor,
                        "refine": refine,
                        "sets": {n: list(g) for n, g in sets.items()},
                        "gains": [r[0] for r in rows],
                        "lams": [r[1] for r in rows],
                        "success": s.success.__dict__,
                    }
                )
    return out


@dataclass(frozen=True)
class Trace:
    """One flight on the comparison's control grid t_k = k T: per period k the sums of
    ||e_q||^2, ||e_v||^2 and of the held ||u||^2 over its samples (one; r for a flight at r
    times the rate), their count, the largest ||e_q|| and ||u||^2, the values at t_k, and
    the corridor of p_d(t_k); up to the flight's stop. ``dt``: the flight's own period."""

    experiment: str
    tensor: str
    lam: float
    gains: tuple[float, ...]
    refine: int
    status: str
    message: str
    success: bool
    reason: str
    t: np.ndarray
    dt: float
    settle_time: float
    count: np.ndarray
    pos2: np.ndarray
    vel2: np.ndarray
    u2_sum: np.ndarray
    pos_max: np.ndarray
    u2_max: np.ndarray
    pos: np.ndarray  # ||e_q(t_k)|| [m]
    vel: np.ndarray  # ||e_v(t_k)|| [m/s]
    u2: np.ndarray  # ||u(t_k)||^2
    corridor: np.ndarray  # 1, 2, 3: the corridor of p_d(t_k)

    @property
    def key(self) -> tuple:
        return (self.experiment, None if self.lam == 0 else self.tensor, self.lam, self.gains)

    def measure(self, name: str, n: int, mask: Optional[np.ndarray] = None) -> float:
        """Measure ``name`` over the first n periods, restricted to ``mask`` (n,) when given."""
        m = np.ones(n, bool) if mask is None else mask
        if name == "pos_rms":
            return float(np.sqrt(self.pos2[:n][m].sum() / self.count[:n][m].sum()))
        if name == "vel_rms":
            return float(np.sqrt(self.vel2[:n][m].sum() / self.count[:n][m].sum()))
        if name == "u2_l2":
            return float(self.u2_sum[:n][m].sum() * self.dt)
        if name == "u2_peak":
            return float(self.u2_max[:n][m].max())
        if name == "pos_settled":
            settled = m & (self.t[:n] >= self.settle_time - 1e-9)
            return float(self.pos_max[:n][settled].max()) if settled.any() else 0.0
        return float(self.success)


def traces(task: dict, result, maze) -> list[Trace]:
    """The flights of one finished task as Traces on the control grid of rate / refine."""
    from rmp.studies.sweep import judge

    test, r = SuccessTest(**task["success"]), task["refine"]
    s, dt = result.series, float(result.t[1] - result.t[0])
    last = int(np.floor(result.t[-1] / (dt * r) + 1e-9)) * r  # the comparison's grid ends at t_{N}
    out = []
    for i, (g, lam) in enumerate(zip(task["gains"], task["lams"])):
        n = min(int(result.stop[i]), last) + 1
        pos, vel = (np.linalg.norm(a[i, :n], axis=-1) for a in (s.e_q, s.e_v))
        u2 = s.f[i, :n] ** 2 + np.sum(s.tau[i, :n] ** 2, -1)
        block = np.arange(n) // r
        starts = np.arange(0, n, r)
        held = np.where(np.arange(n) < last, u2, 0.0)  # the last sample's input is not held
        metrics = {k: float(v[i]) for k, v in result.metrics.items()}
        ok, reason = judge(result.status[i], result.message[i], metrics, test)
        p_d = s.p[i, :n:r] - s.e_q[i, :n:r]
        out.append(
            Trace(
                task["experiment"],
                task["tensor"],
                float(lam),
                tuple(g),
                r,
                result.status[i],
                result.message[i],
                ok,
                reason,
                result.t[:n:r],
                dt,
                test.settle_time,
                np.bincount(block).astype(float),
                np.bincount(block, pos**2),
                np.bincount(block, vel**2),
                np.bincount(block, held),
                np.maximum.reduceat(pos, starts),
                np.maximum.reduceat(u2, starts),
                pos[::r],
                vel[::r],
                u2[::r],
                maze.corridor_index(p_d) + 1,
            )
        )
    return out


def run_task(task: dict):
    """Worker entry point: fly one batch, recorded; (its Result, None for a refined batch; its
    Traces)."""
    from rmp.setup.build import build_maze, closed_loop_batch

    cfg = OmegaConf.create(task["config"])
    result = closed_loop_batch(
        cfg,
        np.array(task["gains"]),
        record=True,
        lam=np.array(task["lams"]),
        settle_time=task["success"]["settle_time"],
    )
    return (result if task["refine"] == 1 else None), traces(task, result, build_maze(cfg))


def decay_rate(t: np.ndarray, pos: np.ndarray, window: tuple[float, float]) -> float:
    """-slope of the least-squares line through log||e_q|| on ``window`` (NaN if not flown there)."""
    mask = (t >= window[0]) & (t <= window[1]) & (pos > 0)
    if mask.sum() < 2 or t[-1] < window[1]:
        return np.nan
    return float(-np.polyfit(t[mask], np.log(pos[mask]), 1)[0])


def slow_rate(kq: float, kv: float) -> float:
    """The decay rate of the slow root of s^2 + k_v s + k_q (the real part when complex)."""
    disc = kv * kv - 4 * kq
    return float((kv - np.sqrt(disc)) / 2 if disc >= 0 else kv / 2)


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
    """The band of each sample's difference of series ``name`` (pos, vel, u2): the flights'
    pointwise errors (inf where a refined flight stopped) or the fixed band."""
    x, y = getattr(a, name)[:n], getattr(b, name)[:n]
    if not rule.measured:
        return rule.band(f"{name}_rms" if name != "u2" else "u2_l2", x, y)

    def error(coarse, fine):
        values = np.full(n, np.inf)
        m = min(n, len(fine.t))
        values[:m] = rule.error(getattr(coarse, name)[:m], getattr(fine, name)[:m])
        return values

    return error(a, fa) + error(b, fb) + pr.ROUNDING * np.maximum(np.abs(x), np.abs(y))


def _judged(rule: BandRule, name: str, a: Trace, b: Trace, fine: tuple, n: int, mask) -> dict:
    """One measure of one comparison and segment: both values, the difference, its band, the
    verdict. The errors are taken over the part all four flights (both rates) flew; where a
    refined flight ends differently from its own at the configured rate the verdict is
    ``unresolved``, and where a flight at the configured rate fails, ``failed``."""
    va, vb = a.measure(name, n, mask), b.measure(name, n, mask)
    err_a = err_b = None
    resolved = True
    if rule.measured:
        fa, fb = fine
        m = min(n, len(fa.t), len(fb.t))
        resolved = fa.status == a.status and fb.status == b.status and mask[:m].any()
        if mask[:m].any():
            err_a, err_b = (
                rule.error(x.measure(name, m, mask[:m]), f.measure(name, m, mask[:m]))
                for x, f in ((a, fa), (b, fb))
            )
        else:
            err_a = err_b = 0.0
    band = float(rule.band(name, va, vb, err_a, err_b))
    flew = a.status == "ok" and b.status == "ok"
    if not flew and MEASURES[name].kind != "success":
        verdict = "failed"
    else:
        verdict = pr.judge(name, va, vb, band) if resolved else "unresolved"
    row = {"measure": name, "base": vb, "value": va, "diff": va - vb}
    row |= {"rel_diff": (va - vb) / abs(vb) if vb else 0.0, "band": band, "verdict": verdict}
    series = MEASURES[name].series
    if series is not None:
        band_k = _pointwise(rule, series, a, b, *fine, n)
        x, y = getattr(a, series)[:n][mask], getattr(b, series)[:n][mask]
        better, tie, worse = pr.shares(x, y, band_k[mask])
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
        head |= {"tensor": f.tensor, "status": f.status, "base_status": b.status, "split_time": split}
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
        verdicts.append(head | kinds | {"outcome": pr.outcome(judged)} | messages)
    return {
        "runs": pd.DataFrame(runs),
        "paired": pd.DataFrame(paired),
        "verdicts": pd.DataFrame(verdicts),
        "protocol": protocol(coarse, fine, sets, s),
    }


def _run_row(f: Trace, fine: Optional[Trace], s: CompareSettings) -> dict:
    """One flight's row: status, every measure over the whole flight, the fitted decay rate and
    the slow root; with the measured band also the refined flight's measures and the error."""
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
                band = _pointwise(s.band, "pos", f, euclid, fine.get(f.key), fine.get(euclid.key), n)
                better, tie, worse = pr.shares(f.pos[:n], euclid.pos[:n], band)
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


def why(cfgs: Sequence[DictConfig], runs: pd.DataFrame, s_of: dict[str, CompareSettings]) -> pd.DataFrame:
    """Per experiment and gain set: k_q, k_v, the slow root, the fitted decay rates at lambda = 0
    and at the law's lambda, and the damping the preconditioner adds along the reference there
    (``rmp diagnose``'s frozen-time linearisation, tangential part)."""
    from rmp.geometry import linearisation as dg
    from rmp.setup.build import (
        autodiff,
        build_controller,
        build_field,
        build_maze,
        build_reference,
        reference_name,
    )
    from rmp.world.reference import field_derivatives

    rows = []
    for cfg in cfgs:
        e, s = cfg.experiment.name, s_of[cfg.experiment.name]
        maze = build_maze(cfg)
        curve = build_reference(cfg, reference_name(cfg), maze)
        law = build_controller(cfg, maze).law
        field = build_field(cfg, "field", maze)
        ref = curve.sample(curve.grid(0.01))
        if law.form == "full":
            X, DX, H = field_derivatives(field, "hessian", ref.p, autodiff(cfg))
        else:  # Section V's law adds no stiffness: no second derivatives needed
            X, DX = field_derivatives(field, "jacobian", ref.p, autodiff(cfg))
            H = np.zeros(DX.shape + (3,))
        lam = s.lam
        dK, dD = dg.added_stiffness_damping(law.form, lam * X, lam * DX, lam * H, ref.v, s.tensors[0])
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


def run(cfgs: Sequence[DictConfig], work: list[dict], mapper, progress=None):
    """Fly the :func:`tasks` ``work`` with ``mapper`` and build the tables: (tables by name,
    the Results of the batches at the configured rate, by task position)."""
    s_of = {cfg.experiment.name: settings(cfg) for cfg in cfgs}
    results, coarse, fine, done = {}, [], {}, 0
    total = sum(len(t["lams"]) for t in work)
    for i, (result, flown) in mapper(work, run_task):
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


def _position(work: list[dict], trace: Trace) -> tuple[int, int]:
    """Where a trace's flight is in ``work`` (task, run): the tables' order, whatever the order
    in which the workers finish."""
    for i, task in enumerate(work):
        if task["refine"] != trace.refine or task["experiment"] != trace.experiment:
            continue
        if trace.lam and task["tensor"] != trace.tensor:
            continue
        for j, (g, lam) in enumerate(zip(task["gains"], task["lams"])):
            if lam == trace.lam and tuple(g) == trace.gains:
                return i, j
    raise KeyError(trace.key)


def context(cfgs: Sequence[DictConfig], paper: Optional[dict[str, tuple[float, str]]] = None) -> text.Context:
    """What the verdict's text needs to know of the settings."""
    s = settings(cfgs[0])
    return text.Context(s.band.text(), s.lam, s.tensors, s.transient_tol, s.fit_window, paper or {})


def flown_result(work: list[dict], results: dict, experiment: str, gains, lam: float, tensor: Optional[str]):
    """The flight of ``experiment`` with ``gains`` at ``lam`` (and ``tensor`` when lam > 0), as a
    Result of one run; lambda = 0 is the Euclidean law's flight."""
    for i, task in enumerate(work):
        if task["experiment"] != experiment or task["refine"] != 1 or (lam > 0 and task["tensor"] != tensor):
            continue
        for j, (g, value) in enumerate(zip(task["gains"], task["lams"])):
            if value == lam and tuple(g) == tuple(gains):
                return results[i].take(j)
    raise UserError(
        f"the ablation did not fly {experiment} with gains {tuple(gains)} at lambda = {lam:g}"
        + ("" if lam == 0 else f" ({tensor} tensor); add it to compare.lams / compare.tensors")
    )


FILES = files.COMPARE_FILES


def outputs(tabs: dict[str, pd.DataFrame], ctx: text.Context) -> dict[Path, object]:
    """The ablation's files: its tables and COMPARE.md."""
    out: dict[Path, object] = {Path(name): tabs[key] for key, name in FILES.items()}
    out[Path(files.COMPARE_MD)] = text.compare_markdown(tabs, ctx)
    return out


def compare_study(cfgs: Sequence[DictConfig], work: list[dict], out: Path, mapper, progress=None) -> dict:
    """``rmp compare``: fly ``work`` and return the ablation's files (its tables and COMPARE.md)."""
    tabs, _ = run(cfgs, work, mapper, progress)
    return outputs(tabs, context(cfgs))


def terminal(cfgs: Sequence[DictConfig], written: dict, folder: Path) -> str:
    """The verdict of the files ``written``, in at most six lines."""
    tabs = {key: written[Path(name)] for key, name in FILES.items()}
    return "\n".join(text.terminal_lines(tabs, context(cfgs), str(Path(folder) / files.COMPARE_MD)))
