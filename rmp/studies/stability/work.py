"""``rmp study stability``: contraction along the flight (Section VI's open stability question;
docs/studies.md).

Each experiment's gain sets (compare.gain_sets) are flown at lambda = 0 (the Euclidean law) and
at each ``study.stability.lams`` through the compiled flight, and jax.jacfwd gives the flight
map's sensitivity to the start, J(t) = dx(t)/dx0 in the 12-dimensional error coordinates
(rmp.sim.compiled.start_jacobian). Over each window [a, b] of ``study.stability.window`` the
finite-time exponent is (log s(b) - log s(a)) / (b - a), s the largest singular value of J's
tracking rows (e_q, e_v) or of all its rows. Beside it: the frozen-time diagnostic's spectral
abscissa (rmp.geometry.linearisation) over the window, the slow root of s^2 + k_v s + k_q and
the share of saturated samples. Each flight is flown again at compare.refine times the
control rate; a window's numerical error is |rate - fine rate| r/(r - 1), and a window is
judged against the same window at lambda = 0 with rmp compare's band (compare.band: the
difference's own error, kept in sign at both rates, or the sum of both errors; ``fixed`` has
no meaning for an exponent and is read as ``sum``). The Jacobian needs jax: the study flies on
it whatever sim.engine says.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Sequence

import numpy as np
import pandas as pd

from rmp.config.schema import RmpConfig
from rmp.config.values import replaced
from rmp.control.laws import GAIN_KEYS
from rmp.errors import UserError
from rmp.flights.experiment import Experiment
from rmp.geometry.linearisation import frozen_spectrum
from rmp.infra.executors import Mapper, Progress, in_order
from rmp.infra.paired import BandRule, band_rule
from rmp.infra.traces import slow_rate
from rmp.infra.verdicts import settings
from rmp.output import files
from rmp.sim.step import CODES
from rmp.studies.compare.work import gain_sets
from rmp.world.reference import field_derivatives

TRACKING = slice(0, 6)  # the rows e_q, e_v of the error state


def slow_root(kq: float, kv: float) -> float:
    """The largest real part of the roots of s^2 + k_v s + k_q (Remark, the Euclidean law)."""
    return -slow_rate(kq, kv)


def attitude_root(kR: float, kOmega: float, inertia, torque_input: str) -> float:
    """The slowest root over the body axes (inertia: J's diagonal) of the linearised attitude
    loop: J_i s^2 + k_Omega s + k_R (``moment``) or s^2 + k_Omega s + k_R (``acceleration``)."""
    J = np.ones(3) if torque_input == "acceleration" else np.asarray(inertia, dtype=float)
    return max(slow_root(kR / j, kOmega / j) for j in J)


def window_rates(J: np.ndarray, t: np.ndarray, size: int, rows: slice = slice(None)) -> np.ndarray:
    """(log s(b) - log s(a)) / (t_b - t_a) over consecutive windows of ``size`` samples, s the
    largest singular value of J[k][rows] (J: (K, n, n))."""
    s = np.linalg.svd(J[:, rows], compute_uv=False)[:, 0]
    k = np.arange(0, len(t) - size, size)
    return (np.log(s[k + size]) - np.log(s[k])) / (t[k + size] - t[k])


def plan(cfgs: Sequence[RmpConfig]) -> list[dict]:
    """One task per experiment and gain set (a progress line each): the set at lambda = 0 and
    at each study.stability.lams, on the jax engine."""
    out = []
    for cfg in cfgs:
        if cfg.controller.name != "preconditioned":
            raise UserError(f"rmp study stability needs controller=preconditioned; got {cfg.controller.name}")
        if cfg.study.stability.window * cfg.sim.control_rate < 2:
            raise UserError(
                f"study.stability.window must hold at least 2 control periods of sim.control_rate = "
                f"{cfg.sim.control_rate:g} Hz; got {cfg.study.stability.window:g} s"
            )
        jax_cfg = replaced(cfg, {"sim.engine": "jax"}, check=False)
        experiment = Experiment.cached(jax_cfg)  # the workers (threads: jax) reuse it
        experiment.start(experiment.gains)  # refuses a start outside the maze now
        sets = gain_sets(cfg, settings(cfg))
        lams = [0.0, *sorted(set(map(float, cfg.study.stability.lams)))]
        out += [{"config": jax_cfg, "sets": sets, "runs": [(label, lam) for lam in lams]} for label in sets]
    return out


def run_experiment(task: dict) -> list[dict]:
    """The windows of every run of one task (an experiment's gain set at each lambda)."""
    from rmp.sim.compiled import start_jacobian
    from rmp.sim.engine import prepare

    cfg, sets, runs = task["config"], task["sets"], task["runs"]
    gains = np.array([sets[label] for label, _ in runs])
    lams = np.array([lam for _, lam in runs])
    size = max(2, int(round(cfg.study.stability.window * cfg.sim.control_rate)))
    r = cfg.compare.refine
    fine_cfg = replaced(cfg, {"sim.control_rate": cfg.sim.control_rate * r}, check=False)
    flown = {}
    for rate, run_cfg in ((1, cfg), (r, fine_cfg)):
        experiment = Experiment.cached(run_cfg)
        setup = experiment.setup(gains, lam=lams, record=False)
        flight, refs, _, t = prepare(*setup)
        flown[rate] = (start_jacobian(flight, setup.x0, refs), refs, t)
    var, refs, t = flown[1]
    fine, _, t_fine = flown[r]
    law = experiment.controller.law
    p, v = np.asarray(refs.p), np.asarray(refs.v)
    X, DX, H = field_derivatives(experiment.field, "hessian", p, False)
    sat = cfg.saturation
    saturated = (
        (var.f >= sat.f_max)
        | (var.f <= sat.f_min)
        | (np.linalg.norm(var.tau, axis=-1) >= sat.tau_max * (1 - 1e-9))  # scaled to the limit, to rounding
    )
    starts = np.arange(0, len(t) - size, size)
    corridor = experiment.maze.corridor_index(p[starts + size // 2]) + 1
    rows = []
    for b, (label, lam) in enumerate(runs):
        kq, kv = gains[b, GAIN_KEYS.index("kq")], gains[b, GAIN_KEYS.index("kv")]
        abscissa = frozen_spectrum(law.linearised, lam, X, DX, H, v, kq, kv, law.tensor)[0].real[:, 0]
        kR, kOmega = gains[b, GAIN_KEYS.index("kR")], gains[b, GAIN_KEYS.index("kOmega")]
        attitude = attitude_root(kR, kOmega, cfg.body.inertia, str(cfg.body.torque_input))
        tracking = window_rates(var.J[:, b], t, size, TRACKING)
        state = window_rates(var.J[:, b], t, size)
        tracking_fine = window_rates(fine.J[:, b], t_fine, size * r, TRACKING)
        stop = int(var.stop[b])
        for w, a in enumerate(starts):
            if a + size > stop or (a + size) * r > int(fine.stop[b]):  # it stopped (a wall, the bound)
                break
            window = slice(a, a + size + 1)
            rows.append(
                {
                    "experiment": cfg.experiment.name,
                    "gain_set": label,
                    **dict(zip(GAIN_KEYS, map(float, gains[b]))),
                    "lam": float(lam),
                    "law": "euclidean" if lam == 0 else law.form,
                    "status": str(CODES[int(var.status[b])]),
                    "window": w,
                    "t_start": float(t[a]),
                    "t_end": float(t[a + size]),
                    "corridor": int(corridor[w]),
                    "ftle_tracking": float(tracking[w]),
                    "ftle_tracking_fine": float(tracking_fine[w]),
                    "ftle_tracking_error": float(abs(tracking[w] - tracking_fine[w]) * r / (r - 1)),
                    "ftle_state": float(state[w]),
                    "frozen_abscissa": float(abscissa[window].mean()),
                    "frozen_abscissa_max": float(abscissa[window].max()),
                    "slow_root": slow_root(kq, kv),
                    "attitude_root": attitude,
                    "saturated": float(saturated[window, b].mean()),
                }
            )
    return rows


def study(
    cfgs: Sequence[RmpConfig], tasks: list[dict], out: Path, mapper: Mapper, progress: Progress = None
) -> dict[Path, object]:
    """The windows of every run (with their verdicts against lambda = 0) and their summary."""
    table = pd.DataFrame([row for rows in in_order(mapper, tasks, run_experiment, progress) for row in rows])
    table["verdict"] = contraction_verdicts(table, band_rule(cfgs[0].compare))
    return {Path(files.STABILITY): table, Path(files.STABILITY_SUMMARY): summary(table)}


def contraction_verdicts(table: pd.DataFrame, rule: BandRule) -> pd.Series:
    """Per window of a lambda > 0 flight, against the same window of its lambda = 0 flight (same
    experiment and gains): ``faster`` or ``slower`` when the tracking exponents differ clearly
    under ``rule`` (rmp.infra.paired; each exponent also at compare.refine times the control
    rate), else ``tie``; empty at lambda = 0."""
    rule = replace(rule, mode="sum") if rule.mode == "fixed" else rule
    key = ["experiment", "gain_set", "window"]
    base = table[table["lam"] == 0].set_index(key)[["ftle_tracking", "ftle_tracking_fine"]]
    b = base.reindex(pd.MultiIndex.from_frame(table[key])).to_numpy()
    step = rule.direction(
        "ftle_tracking", table["ftle_tracking"], b[:, 0], table["ftle_tracking_fine"], b[:, 1]
    )
    verdict = np.array(["faster", "tie", "slower"])[step + 1]
    return pd.Series(np.where(table["lam"].to_numpy() == 0, "", verdict), index=table.index)


def summary(table: pd.DataFrame) -> pd.DataFrame:
    """Per experiment, gain set and lambda: the windows, the median tracking exponent and its
    numerical error, its median gap to the frozen-time abscissa in windows with and without
    saturation, and (lambda > 0) the shares of windows that contract faster, tie or slower
    than at lambda = 0 (:func:`contraction_verdicts`)."""
    verdicts = table["verdict"]
    rows = []
    for (e, g, lam), part in table.groupby(["experiment", "gain_set", "lam"], sort=False):
        gap = (part["ftle_tracking"] - part["frozen_abscissa"]).abs()
        free = part["saturated"] == 0
        judged = verdicts[part.index]
        rows.append(
            {
                "experiment": e,
                "gain_set": g,
                "lam": lam,
                "status": part["status"].iloc[0],
                "windows": len(part),
                "ftle_tracking_median": part["ftle_tracking"].median(),
                "ftle_tracking_error_median": part["ftle_tracking_error"].median(),
                "frozen_abscissa_median": part["frozen_abscissa"].median(),
                "slow_root": part["slow_root"].iloc[0],
                "attitude_root": part["attitude_root"].iloc[0],
                "gap_unsaturated_median": gap[free].median() if free.any() else np.nan,
                "gap_saturated_median": gap[~free].median() if (~free).any() else np.nan,
                "windows_saturated": int((~free).sum()),
                **{
                    f"share_{v}": float((judged == v).mean()) if lam > 0 else np.nan
                    for v in ("faster", "tie", "slower")
                },
            }
        )
    return pd.DataFrame(rows)


def terminal(cfgs, outputs: dict, folder: Path) -> str:
    from rmp.output.terminal import table

    frame = outputs[Path(files.STABILITY_SUMMARY)]
    columns = ["experiment", "gain_set", "lam", "status", "windows", "ftle_tracking_median"]
    columns += ["frozen_abscissa_median", "slow_root", "attitude_root", "gap_unsaturated_median"]
    shares = ["share_faster", "share_tie", "share_slower"]
    shown = frame[columns + shares].astype({c: object for c in shares})
    shown.loc[frame["lam"] == 0, shares] = ""  # lambda = 0 is the base
    title = "finite-time exponents of the tracking error [1/s]; windows faster, tied, slower than lambda = 0"
    return table(shown, title)
