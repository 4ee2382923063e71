"""The paired ablation (docs/compare.md): the same gains flown with the preconditioner at
lambda and at lambda = 0, so that the only change between two flights is T.

One batched simulation per experiment and tensor form holds every gain set at every lambda
(lambda is a batch axis); lambda = 0 is the Euclidean law bit for bit. The tables compare
each flight with its lambda = 0 twin sample by sample, with a tie band: differences below
the numerical error of the sampled-data loop are ties, never a win.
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
from rmp.output.report import pct
from rmp.world.maze import corridor_masks

GAIN_SOURCES = ("euclidean", "preconditioned", "configured")  # compare.gain_sets: whose gains


@dataclass(frozen=True)
class TieBand:
    """Two errors a, b tie when |a - b| <= max(absolute, relative * max(|a|, |b|))."""

    position: float  # [m]
    velocity: float  # [m/s]
    relative: float

    def text(self) -> str:
        return (
            f"max({1000 * self.position:g} mm, {100 * self.relative:g} %) in position, "
            f"max({100 * self.velocity:g} cm/s, {100 * self.relative:g} %) in velocity"
        )


@dataclass(frozen=True)
class CompareSettings:
    """``compare``, validated: the lambdas (0 first, the law's own among them), tensors, gain sets."""

    lams: tuple[float, ...]
    lam: float  # the law's configured lambda, the verdict's lead
    tensors: tuple[str, ...]
    gain_sets: tuple[str, ...]
    tie: TieBand
    transient_tol: float
    fit_window: tuple[float, float]


def settings(cfg: DictConfig) -> CompareSettings:
    """``cfg.compare`` checked, with one-line errors naming the key."""
    from rmp.geometry.metric import FORMS
    from rmp.setup.build import array, number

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
    band = TieBand(
        *(number(tie, k, "compare.tie", low=0, strict=False) for k in ("position", "velocity", "relative"))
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
    set at every lambda (lambda = 0 only in the first tensor's batch: it has no tensor).
    ``extra``: more gain sets per experiment (label -> gains), e.g. a sweep's selection.
    Everything is validated here, before anything flies."""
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
        for k, tensor in enumerate(s.tensors):
            container = OmegaConf.to_container(cfg, resolve=True)
            container["controller"]["tensor"] = tensor
            validate(OmegaConf.create(container), reference=k == 0)
            lams = s.lams if k == 0 else tuple(lam for lam in s.lams if lam > 0)
            rows = [(list(g), lam) for g in distinct for lam in lams]
            out.append(
                {
                    "config": container,
                    "experiment": e,
                    "tensor": tensor,
                    "sets": {n: list(g) for n, g in sets.items()},
                    "gains": [r[0] for r in rows],
                    "lams": [r[1] for r in rows],
                }
            )
    return out


def run_task(task: dict):
    """Worker entry point: fly one batch, recorded (a Result)."""
    from rmp.setup.build import closed_loop_batch

    return closed_loop_batch(
        OmegaConf.create(task["config"]), np.array(task["gains"]), record=True, lam=np.array(task["lams"])
    )


@dataclass(frozen=True)
class Flight:
    """One flight of the ablation: its labels and its series up to its stop."""

    experiment: str
    tensor: str
    lam: float
    gains: tuple[float, ...]
    status: str
    message: str
    t: np.ndarray
    pos: np.ndarray  # ||e_q|| [m]
    vel: np.ndarray  # ||e_v|| [m/s]
    u2: np.ndarray  # f^2 + ||tau||^2
    corridor: np.ndarray  # 1, 2, 3: the corridor of p_d
    period: float


def flights(task: dict, result, maze) -> list[Flight]:
    """The flights of one finished task."""
    out = []
    s = result.series
    for i, (g, lam) in enumerate(zip(task["gains"], task["lams"])):
        n = result.stop[i] + 1
        p_d = s.p[i, :n] - s.e_q[i, :n]
        out.append(
            Flight(
                task["experiment"],
                task["tensor"],
                float(lam),
                tuple(g),
                result.status[i],
                result.message[i],
                result.t[:n],
                np.linalg.norm(s.e_q[i, :n], axis=-1),
                np.linalg.norm(s.e_v[i, :n], axis=-1),
                s.f[i, :n] ** 2 + np.sum(s.tau[i, :n] ** 2, -1),
                maze.corridor_index(p_d) + 1,
                float(result.t[1] - result.t[0]),
            )
        )
    return out


def clear_shares(
    a: np.ndarray, b: np.ndarray, absolute: float, relative: float
) -> tuple[float, float, float]:
    """Shares of samples at which a is clearly below b, ties with it, is clearly above it."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    band = np.maximum(absolute, relative * np.maximum(np.abs(a), np.abs(b)))
    d = a - b
    return float(np.mean(d < -band)), float(np.mean(np.abs(d) <= band)), float(np.mean(d > band))


def verdict(a: float, b: float, absolute: float, relative: float) -> str:
    """``better`` (a clearly below b), ``tie`` or ``worse``, with the same band as :func:`clear_shares`."""
    better, _, worse = clear_shares(np.array([a]), np.array([b]), absolute, relative)
    return "better" if better else "worse" if worse else "tie"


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


def _segments(base: Flight, n: int, tol: float) -> tuple[float, dict[str, np.ndarray]]:
    """The split time (the baseline's ||e_q|| first below ``tol``) and each segment's mask."""
    t = base.t[:n]
    below = np.flatnonzero(base.pos[:n] < tol)
    split = float(t[below[0]]) if len(below) else float(t[-1]) + base.period
    masks = {"all": np.ones(n, bool), "transient": t < split, "rest": t >= split}
    masks |= {f"corridor {c}": mask for c, mask in corridor_masks(base.corridor[:n])[1:]}
    return split, masks


def _label(sets: dict[str, list], gains: tuple) -> str:
    return "+".join(name for name, g in sets.items() if tuple(g) == tuple(gains))


def tables(
    all_flights: list[Flight], sets: dict[str, dict[str, list]], s: CompareSettings
) -> dict[str, pd.DataFrame]:
    """``runs`` (one row per flight), ``paired`` (per flight with lambda > 0 and segment, against
    its lambda = 0 twin), ``protocol`` (the paper's: each law with its own gains) and ``why``."""
    base = {(f.experiment, f.gains): f for f in all_flights if f.lam == 0}
    runs, paired = [], []
    for f in all_flights:
        label = _label(sets[f.experiment], f.gains)
        runs.append(
            {
                "experiment": f.experiment,
                "gain_set": label,
                **dict(zip(GAIN_KEYS, f.gains)),
                "tensor": "none" if f.lam == 0 else f.tensor,
                "lam": f.lam,
                "status": f.status,
                "message": f.message,
                "stop_time": float(f.t[-1]),
                "pos_rms": _rms(f.pos),
                "vel_rms": _rms(f.vel),
                "u2_l2": float(np.sum(f.u2[:-1]) * f.period),
                "decay_rate": decay_rate(f.t, f.pos, s.fit_window),
                "slow_rate": slow_rate(f.gains[1], f.gains[2]),
            }
        )
        if f.lam == 0:
            continue
        b = base[(f.experiment, f.gains)]
        n = min(len(f.t), len(b.t))
        split, masks = _segments(b, n, s.transient_tol)
        for segment, mask in masks.items():
            if not mask.any():
                continue
            row = {
                "experiment": f.experiment,
                "gain_set": label,
                **dict(zip(GAIN_KEYS, f.gains)),
                "tensor": f.tensor,
                "lam": f.lam,
                "segment": segment,
                "t_from": float(b.t[:n][mask][0]),
                "t_to": float(b.t[:n][mask][-1]),
                "split_time": split,
                "status": f.status,
                "message": f.message,
                "base_status": b.status,
            }
            for name, x, y, band in (
                ("pos", f.pos, b.pos, s.tie.position),
                ("vel", f.vel, b.vel, s.tie.velocity),
            ):
                x, y = x[:n][mask], y[:n][mask]
                row |= {
                    f"{name}_rms_base": _rms(y),
                    f"{name}_rms": _rms(x),
                    f"d_{name}_rms": _rms(x) - _rms(y),
                    f"{name}_int_base": float(y.sum() * f.period),
                    f"{name}_int": float(x.sum() * f.period),
                    f"d_{name}_int": float((x.sum() - y.sum()) * f.period),
                }
                row |= dict(
                    zip(
                        (f"{name}_better", f"{name}_tie", f"{name}_worse"),
                        clear_shares(x, y, band, s.tie.relative),
                    )
                )
            ux, uy = f.u2[:n][mask], b.u2[:n][mask]
            row |= {
                "u2_l2_base": float(uy.sum() * f.period),
                "u2_l2": float(ux.sum() * f.period),
                "d_u2_l2": float((ux.sum() - uy.sum()) * f.period),
            }
            row["tie_position"] = s.tie.position
            row["verdict"] = (
                "failed"
                if f.status != "ok" or b.status != "ok"  # a truncated twin is no comparison
                else verdict(row["pos_rms"], row["pos_rms_base"], s.tie.position, s.tie.relative)
            )
            paired.append(row)
    return {
        "runs": pd.DataFrame(runs),
        "paired": pd.DataFrame(paired),
        "protocol": protocol(all_flights, sets, s),
    }


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x))))


def protocol(all_flights: list[Flight], sets: dict[str, dict[str, list]], s: CompareSettings) -> pd.DataFrame:
    """The paper's protocol, each law with its own gains: the preconditioned law (``*preconditioned``
    gains, lambda = the law's, first tensor) against the Euclidean law (``*euclidean`` gains), and
    the control that removes the preconditioner: the same preconditioned gains at lambda = 0."""
    find = {(f.experiment, f.gains, f.lam, f.tensor if f.lam else None): f for f in all_flights}
    rows = []
    for e, named in sets.items():
        for name, g in named.items():
            partner = (
                name[: -len("preconditioned")] + "euclidean" if name.endswith("preconditioned") else None
            )
            if partner not in named:
                continue
            euclid = find[(e, tuple(named[partner]), 0.0, None)]
            for lam in (s.lam, 0.0):
                f = find[(e, tuple(g), lam, s.tensors[0] if lam else None)]
                n = min(len(f.t), len(euclid.t))
                better, tie, worse = clear_shares(f.pos[:n], euclid.pos[:n], s.tie.position, s.tie.relative)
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
                        "pos_rms": _rms(f.pos[:n]),
                        "pos_rms_euclid": _rms(euclid.pos[:n]),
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


TITLES = {"exact": "the integral curve of X", "inexact": "the curve that is not integral for X"}


def _lams(values) -> str:
    return ", ".join(f"{v:g}" for v in values) if len(values) else "none"


def _mm(x: float) -> str:
    return f"{1000 * x:+.2f} mm"


def overall_lambdas(paired: pd.DataFrame, tensor: str) -> dict[str, dict[str, list[float]]]:
    """Per experiment: the lambdas at which every gain set's verdict (whole flight) is better,
    tie or worse, those where they differ (``mixed``), and those where some flight failed."""
    out = {}
    whole = paired[(paired["segment"] == "all") & (paired["tensor"] == tensor)]
    for e, part in whole.groupby("experiment", sort=False):
        by = {"better": [], "tie": [], "worse": [], "mixed": [], "failed": []}
        for lam, rows in part.groupby("lam"):
            kinds = set(rows["verdict"])
            by["failed" if "failed" in kinds else kinds.pop() if len(kinds) == 1 else "mixed"].append(
                float(lam)
            )
        out[e] = by
    return out


def verdict_text(
    tabs: dict[str, pd.DataFrame],
    s_of: dict[str, CompareSettings],
    paper: Optional[dict[str, tuple[float, str]]] = None,
) -> str:
    """The verdict in markdown; every number and every claim is read off the tables.
    ``paper``: per experiment, the paper's share of time with the lower error and its wording."""
    paired, protocol_t, why_t = tabs["paired"], tabs["protocol"], tabs["why"]
    lines = []
    any_s = next(iter(s_of.values()))
    first = any_s.tensors[0]
    summary = overall_lambdas(paired, first)
    lead = [
        f"**Verdict.** Flown with the same gains, with the preconditioner at λ and without it (λ = 0), "
        f"compared by the RMS position error with a tie band of {any_s.tie.text()} (the sampled-data "
        f"loop's own error is about 0.5 mm at 500 Hz):"
    ]
    for e, by in summary.items():
        lam = s_of[e].lam
        at = next((k for k, v in by.items() if lam in v), "tie")
        parts = [
            f"at the law's λ = {lam:g} the preconditioner is **{_word(at)}** for every gain set"
            if at != "mixed"
            else f"at the law's λ = {lam:g} the gain sets disagree"
        ]
        for kind in ("better", "worse", "mixed", "failed"):
            if by[kind]:
                parts.append(f"{_lead_word(kind)} at λ = {_lams(by[kind])}")
        lead.append(f"- on {TITLES.get(e, e)} (`{e}`): " + "; ".join(parts) + ".")
    for tensor in any_s.tensors[1:]:
        for e, by in overall_lambdas(paired, tensor).items():
            parts = [
                f"{_lead_word(kind)} at λ = {_lams(by[kind])}"
                for kind in ("better", "worse", "mixed", "failed")
                if by[kind]
            ]
            lead.append(
                f"- with the {tensor} tensor on `{e}`: "
                + ("; ".join(parts) if parts else "tied at every λ")
                + "."
            )
    lines += lead + [""]
    for e, s in s_of.items():
        part = paired[paired["experiment"] == e]
        whole = part[part["segment"] == "all"]
        title = TITLES.get(e, e)
        lines += [f"### {title[0].upper() + title[1:]} (`{e}`)", ""]
        lines += [
            "ΔRMS position error (preconditioned − λ = 0, whole flight) and verdict, by gain set, "
            "tensor and λ:",
            "",
        ]
        lams = sorted(whole["lam"].unique())
        head = "| gain set (kR, kq, kv, kΩ) | tensor | " + " | ".join(f"λ = {v:g}" for v in lams) + " |"
        rows_md = [head, "|" + "---|" * (2 + len(lams))]
        for (label, tensor), group in whole.groupby(["gain_set", "tensor"], sort=False):
            g = tuple(group.iloc[0][k] for k in GAIN_KEYS)
            cells = []
            for v in lams:
                r = group[group["lam"] == v]
                cells.append(
                    "" if r.empty else f"{_mm(r.iloc[0]['d_pos_rms'])} ({_word(r.iloc[0]['verdict'])})"
                )
            rows_md.append(f"| {label} {_gains(g)} | {tensor} | " + " | ".join(cells) + " |")
        lines += rows_md + [""]
        failed = whole[whole["verdict"] == "failed"]
        for r in failed.itertuples():
            lines.append(
                f"- {r.gain_set} gains, {r.tensor} tensor, λ = {r.lam:g}: **{r.status}** ({r.message})."
            )
        rest = part[(part["segment"] == "rest") & (part["lam"] == s.lam) & (part["tensor"] == first)]
        for r in rest.itertuples():
            lines.append(
                f"- {r.gain_set} gains at λ = {s.lam:g}, after the transient (from t = "
                f"{r.split_time:.2f} s, when "
                f"the λ = 0 flight's ‖e_q‖ first falls below {1000 * s.transient_tol:g} mm): the "
                f"preconditioned "
                f"flight is clearly better {pct(r.pos_better)}, tied {pct(r.pos_tie)}, clearly worse "
                f"{pct(r.pos_worse)} of the time (ΔRMS {_mm(r.d_pos_rms)})."
            )
        corridors = part[
            part["segment"].str.startswith("corridor") & (part["lam"] == s.lam) & (part["tensor"] == first)
        ]
        for label, group in corridors.groupby("gain_set", sort=False):
            lines.append(
                f"- {label} gains at λ = {s.lam:g}, ΔRMS by corridor of p_d: "
                + ", ".join(
                    f"{r.segment[-1]}: {_mm(r.d_pos_rms)} ({_word(r.verdict)})" for r in group.itertuples()
                )
                + "."
            )
        for r in protocol_t[protocol_t["experiment"] == e].groupby("precond_gains", sort=False):
            label, group = r
            own, bare = group[group["lam"] == s.lam].iloc[0], group[group["lam"] == 0].iloc[0]
            tie_here = whole[
                (whole["gain_set"].str.split("+").apply(lambda names: label in names))
                & (whole["lam"] == s.lam)
                & (whole["tensor"] == first)
            ]
            same = not tie_here.empty and tie_here.iloc[0]["verdict"] == "tie"
            shared = bare.pos_rms == bare.pos_rms_euclid and bare.lower_fraction == 0
            sentence = (
                f"- The paper's protocol, each law with its own gains ({label} against "
                f"{own.euclid_gains}): the "
                f"preconditioned law has the lower position error {pct(own.lower_fraction)} of the time "
                f"(clearly lower {pct(own.better)}, tied {pct(own.tie)}, clearly higher {pct(own.worse)})"
            )
            if paper and e in paper:
                sentence += f"; the paper reports {paper[e][1]}"
            if shared:
                sentence += (
                    f". Both laws' {label.split('_')[0]} gains are the same here, so the protocol compares "
                    "the preconditioner alone"
                )
            else:
                sentence += (
                    f". With the same {label} gains and no preconditioner (λ = 0) the share is "
                    f"{pct(bare.lower_fraction)}"
                )
                sentence += (
                    f": λ = {s.lam:g} and λ = 0 tie, so this share measures the two gain sets, not the "
                    "preconditioner"
                    if same
                    else f"; the preconditioner itself moves the RMS error by "
                    f"{_mm(own.pos_rms - bare.pos_rms)}"
                )
            if own.tie >= 0.5:
                sentence += (
                    f"; the flights tie {pct(own.tie)} of the time, where 'lower' records differences below "
                    "the tie band"
                )
            sentence += "."
            if paper and e in paper and abs(own.lower_fraction - paper[e][0]) > 0.1:
                sentence += (
                    f" This differs from the paper's share by "
                    f"{100 * abs(own.lower_fraction - paper[e][0]):.0f} "
                    f"percentage points; with ties removed the preconditioned law is clearly better "
                    f"{pct(own.better)} of the time. The set-up the paper does not report (fields, success "
                    "test, start) is this project's own (docs/experiment.md)."
                )
            lines.append(sentence)
        for r in why_t[why_t["experiment"] == e].itertuples():
            lines.append(
                f"- Why, {r.gain_set} gains: along the reference the preconditioner at λ = {r.lam:g} "
                f"adds damping "
                f"from {r.added_damping_min:+.3f} to {r.added_damping_max:+.3f} /s (median "
                f"{r.added_damping_median:+.3f}), at most {pct(r.added_damping_max_over_kv)} of k_v = "
                f"{r.kv:g}; "
                f"the slow root of s² + k_v s + k_q decays at {r.slow_rate:.3f} /s, and log‖e_q‖ on "
                f"{s.fit_window[0]:g}–{s.fit_window[1]:g} s decays at {_rate(r.decay_rate_lam0)} (λ = 0) and "
                f"{_rate(r.decay_rate)} (λ = {r.lam:g})."
            )
        lines.append("")
    return "\n".join(lines)


def _word(kind: str) -> str:
    return {
        "better": "clearly better",
        "tie": "tied",
        "worse": "clearly worse",
        "mixed": "mixed",
        "failed": "failed",
    }[kind]


def _lead_word(kind: str) -> str:
    return {
        "better": "clearly better for every gain set",
        "worse": "clearly worse for every gain set",
        "mixed": "better for some gain sets, tied or worse for others",
        "failed": "at least one flight fails (collides, leaves the maze or diverges)",
    }[kind]


def _gains(g) -> str:
    return "(" + ", ".join(f"{v:g}" for v in g) + ")"


def _rate(x: float) -> str:
    return "— (not flown there)" if not np.isfinite(x) else f"{x:.3f} /s"


def run(
    cfgs: Sequence[DictConfig],
    work: list[dict],
    mapper,
    progress=None,
    paper: Optional[dict[str, tuple[float, str]]] = None,
):
    """Fly the :func:`tasks` ``work`` with ``mapper`` and build the tables and the verdict:
    (tables by name, verdict markdown, the Results by task position)."""
    from rmp.setup.build import build_maze

    s_of = {cfg.experiment.name: settings(cfg) for cfg in cfgs}
    results, done = {}, 0
    for i, result in mapper(work, run_task):
        results[i] = result
        done += len(work[i]["lams"])
        if progress:
            progress(done, sum(len(t["lams"]) for t in work))
    mazes = {cfg.experiment.name: build_maze(cfg) for cfg in cfgs}
    all_flights = [
        f for i, task in enumerate(work) for f in flights(task, results[i], mazes[task["experiment"]])
    ]
    sets = {task["experiment"]: task["sets"] for task in work}
    tabs = tables(all_flights, sets, next(iter(s_of.values())))
    tabs["why"] = why(cfgs, tabs["runs"], s_of)
    return tabs, verdict_text(tabs, s_of, paper), results


def flown_result(work: list[dict], results: dict, experiment: str, gains, lam: float, tensor: Optional[str]):
    """The flight of ``experiment`` with ``gains`` at ``lam`` (and ``tensor`` when lam > 0), as a
    Result of one run; lambda = 0 is the Euclidean law's flight."""
    for i, task in enumerate(work):
        if task["experiment"] != experiment or (lam > 0 and task["tensor"] != tensor):
            continue
        for j, (g, value) in enumerate(zip(task["gains"], task["lams"])):
            if value == lam and tuple(g) == tuple(gains):
                return results[i].take(j)
    raise UserError(
        f"the ablation did not fly {experiment} with gains {tuple(gains)} at lambda = {lam:g}"
        + ("" if lam == 0 else f" ({tensor} tensor); add it to compare.lams / compare.tensors")
    )


FILES = files.COMPARE_FILES


def outputs(tabs: dict[str, pd.DataFrame], text: str) -> dict[Path, object]:
    """The ablation's files: its four tables and COMPARE.md."""
    out: dict[Path, object] = {Path(name): tabs[key] for key, name in FILES.items()}
    out[Path(files.COMPARE_MD)] = (
        "# Does preconditioning help? The paired ablation\n\nWritten by `rmp compare` "
        "(docs/compare.md); every number is computed from the CSVs beside this file.\n\n" + text + "\n"
    )
    return out
