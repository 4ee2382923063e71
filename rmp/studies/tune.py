"""``rmp tune``: gains (and lambda) tuned by differentiating the flight (docs/tune.md).

The sweep's objective ||u||^2_L2 + 1/4 max ||u||^2 is made smooth (a soft maximum for the
peak) and the success test becomes exterior penalties (soft maxima of the settled errors, a
soft minimum of the wall distance). scipy's L-BFGS-B minimises it over log gains (and
lambda) with gradients from jax.value_and_grad through the compiled flight. Every iterate is
then flown again and judged by the sweep's strict test: the point selected is the strictly
successful iterate of least objective, the start included.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Optional

import numpy as np
import pandas as pd
from omegaconf import DictConfig

from rmp.control.laws import GAIN_KEYS, REGISTRY
from rmp.errors import UserError
from rmp.geometry.arrays import jax_numpy
from rmp.output import files
from rmp.output.tables import Output, config_outputs
from rmp.setup.build import batch_setup, build_gains, choice, number, sim_engine
from rmp.sim.compiled import differentiable_flight, interruptible
from rmp.sim.engine import prepare
from rmp.sim.step import Smoothing
from rmp.studies.sweep import (
    EFFORTS,
    GAIN_AXES,
    LAMBDA_AXIS,
    SuccessTest,
    best_yaml,
    score_batch,
    success_test,
)

PATH, COMPARISON = files.TUNE_PATH, files.TUNE_COMPARISON
STRICT = (
    "tune_objective",
    "objective",
    "effort_l2",
    "effort_peak_quarter",
    "pos_rms",
    "pos2_l2",
    "pos_final",
)
STRICT += ("pos_max_settled", "att_max_settled", "min_clearance")
OBJECTIVES = ("paper", "tracking")


@dataclass(frozen=True)
class TuneSettings:
    """conf/tune: what is tuned, how far, the smoothing and the penalty weight."""

    lam: bool
    iterations: int
    gain_bounds: tuple[float, float]
    lam_bounds: tuple[float, float]
    smooth: Smoothing
    penalty: float
    effort: str
    test: SuccessTest
    objective: str = (
        "paper"  # paper: the sweep's | tracking: plus tracking_weight * the integral of ||e_q||^2
    )
    tracking_weight: float = 0.0


def settings(cfg: DictConfig) -> TuneSettings:
    """``cfg.tune``, checked (and that the flight can be differentiated) before anything flies."""
    node = cfg.tune
    if sim_engine(cfg) != "jax":
        raise UserError("rmp tune differentiates the jax engine's flight: it needs sim.engine=jax")
    initial = cfg.experiment.initial
    if initial.attitude != "identity" or initial.rates != "zero":
        raise UserError(
            "rmp tune holds the start fixed, so it must not depend on the gains: "
            "experiment.initial.attitude=identity and experiment.initial.rates=zero"
        )
    lam = bool(node.lam)
    if lam and not REGISTRY[cfg.controller.name].preconditioned:
        raise UserError(f"tune.lam=true needs a preconditioned law; controller is {cfg.controller.name}")
    iterations = number(node, "iterations", "tune", low=0)
    if iterations != int(iterations):
        raise UserError(f"tune.iterations must be a positive integer; got {iterations:g}")
    bounds = {}
    for key, positive in (("gains", True), ("lam", False)):  # gains are tuned in log space
        pair = list(node.bounds[key])
        numbers = len(pair) == 2 and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in pair
        )
        if not numbers or not ((pair[0] > 0) if positive else (pair[0] >= 0)) or not pair[0] < pair[1]:
            raise UserError(
                f"tune.bounds.{key} must be [low, high] with {'0 <' if positive else '0 <='} low < high; "
                f"got {pair}"
            )
        bounds[key] = (float(pair[0]), float(pair[1]))
    smooth = Smoothing(
        *(number(node.smooth, k, "tune.smooth", low=0) for k in ("peak", "position", "attitude", "clearance"))
    )
    return TuneSettings(
        lam,
        int(iterations),
        bounds["gains"],
        bounds["lam"],
        smooth,
        number(node, "penalty", "tune", low=0, strict=False),
        choice(cfg.sweep, "effort", "sweep", EFFORTS),
        success_test(cfg),
        choice(node, "objective", "tune", OBJECTIVES),
        number(node, "tracking_weight", "tune", low=0, strict=False),
    )


def smooth_objective(m: dict, s: TuneSettings, samples: int):
    """(objective, penalty) of one run's running metrics ``m`` (jax arrays): the effort with
    the soft peak, plus ``s.penalty`` times the squared relative violations of the success
    test and the share of the flight not flown (a run that stops early)."""
    jnp = jax_numpy()
    key = "u2" if s.effort == "thrust_and_torque" else "tau2"
    t = s.test

    def over(value, limit):
        return jnp.maximum(value / limit - 1.0, 0.0) ** 2

    penalty = over(m["pos_settled_soft"][0], t.settle_tol) + over(m["att_settled_soft"][0], t.settle_att_tol)
    penalty = penalty + over(m["pos_final"][0], t.final_tol) + (1.0 - m["count"][0] / samples)
    if t.body_radius > 0:
        penalty = penalty + jnp.maximum(1.0 - m["clearance_soft"][0] / t.body_radius, 0.0) ** 2
    tracking = s.tracking_weight * m["pos2_l2"][0] if s.objective == "tracking" else 0.0
    return m[f"{key}_l2"][0] + 0.25 * m[f"{key}_soft"][0] + tracking + s.penalty * penalty, penalty


def objective_and_gradient(cfg: DictConfig, s: TuneSettings) -> tuple[Callable, np.ndarray, list[str]]:
    """(theta -> (objective, penalty, gradient) as numpy, the start theta, the names of theta):
    theta = log gains, then lambda when tuned; compiled once."""
    import jax

    jnp = jax_numpy()
    gains = np.array([[float(cfg.gains[k]) for k in GAIN_KEYS]])
    preconditioned = REGISTRY[cfg.controller.name].preconditioned
    lam0 = float(cfg.controller.lam) if preconditioned else 0.0
    setup = batch_setup(
        cfg, gains, s.test.settle_time, record=False, lam=[lam0] if preconditioned else None, smooth=s.smooth
    )
    flight, refs, _, t = prepare(*setup)
    metrics_of = differentiable_flight(flight, setup[4], refs)

    def loss(theta):
        lam = theta[4] if s.lam else jnp.asarray(lam0)
        value, penalty = smooth_objective(metrics_of(jnp.exp(theta[:4]), lam), s, len(t))
        return value, penalty

    value_and_grad = jax.jit(jax.value_and_grad(loss, has_aux=True))

    last: dict[bytes, tuple] = {}  # the optimiser's point, then its callback's: one flight

    def evaluate(theta: np.ndarray) -> tuple[float, float, np.ndarray]:
        key = np.asarray(theta, dtype=float).tobytes()
        if key not in last:
            (value, penalty), grad = interruptible(value_and_grad, jnp.asarray(theta, dtype=float))
            last.clear()
            last[key] = (float(value), float(penalty), np.asarray(grad, dtype=float))
        return last[key]

    theta0 = np.log(gains[0])
    names = [f"log_{k}" for k in GAIN_KEYS]
    if s.lam:
        theta0, names = np.append(theta0, lam0), names + ["lam"]
    return evaluate, theta0, names


def tune(
    cfg: DictConfig, progress: Optional[Callable[[int, int], None]] = None
) -> tuple[dict[Path, Output], str]:
    """Run ``rmp tune`` on ``cfg`` (its gains are the start); returns its outputs and the
    optimiser's closing message."""
    from scipy.optimize import minimize

    s = settings(cfg)
    build_gains(cfg)
    evaluate, theta0, names = objective_and_gradient(cfg, s)
    bounds = [tuple(np.log(s.gain_bounds))] * 4 + ([s.lam_bounds] if s.lam else [])
    theta0 = np.clip(theta0, [b[0] for b in bounds], [b[1] for b in bounds])
    rows = []

    def record(theta: np.ndarray) -> None:
        value, penalty, grad = evaluate(theta)
        rows.append({"iteration": len(rows), **_point(theta, s, cfg), "smooth_objective": value})
        rows[-1] |= {"penalty": penalty, "grad_norm": float(np.linalg.norm(grad))}
        if progress:
            progress(len(rows) - 1, s.iterations)

    record(theta0)

    def fun(theta):
        value, _, grad = evaluate(theta)
        return value, grad

    result = minimize(
        fun,
        theta0,
        jac=True,
        method="L-BFGS-B",
        bounds=bounds,
        options={"maxiter": s.iterations},
        callback=lambda intermediate_result: record(intermediate_result.x),
    )
    path = pd.DataFrame(rows)
    path = pd.concat([path, _judge(cfg, s, path)], axis=1)
    return outputs(cfg, path), f"L-BFGS-B: {result.message} after {result.nit} iterations\n" + summary(
        path, s
    )


def summary(path: pd.DataFrame, s: TuneSettings) -> str:
    """The start and the selected point in one line each: the objective tuned, the paper's
    objective, the RMS position error and the success test."""
    ok = path[path["success"]]
    chosen = ok.sort_values(["tune_objective", "iteration"]).iloc[0] if len(ok) else None
    lines = []
    for label, row in (("start", path.iloc[0]), ("selected", chosen)):
        if row is None:
            lines.append("selected: none (no iterate passes the strict success test)")
            continue
        lines.append(
            f"{label}: {s.objective} objective {row['tune_objective']:.6g}, the paper's objective "
            f"{row['objective']:.6g}, RMS position error {row['pos_rms']:.4g} m, success test "
            f"{'passed' if row['success'] else 'failed: ' + row['reason']}"
        )
    return "\n".join(lines)


def _point(theta: np.ndarray, s: TuneSettings, cfg: DictConfig) -> dict:
    point = {axis: float(np.exp(theta[i])) for i, axis in enumerate(GAIN_AXES)}
    if REGISTRY[cfg.controller.name].preconditioned:
        point[LAMBDA_AXIS] = float(theta[4]) if s.lam else float(cfg.controller.lam)
    return point


def _judge(cfg: DictConfig, s: TuneSettings, path: pd.DataFrame) -> pd.DataFrame:
    """Every iterate flown again (one batch) and judged by the sweep's strict test."""
    from rmp.setup.build import closed_loop_batch

    lam = path[LAMBDA_AXIS].to_numpy() if LAMBDA_AXIS in path else None
    result = closed_loop_batch(
        cfg, path[list(GAIN_AXES)].to_numpy(), settle_time=s.test.settle_time, record=False, lam=lam
    )
    scored = pd.DataFrame(score_batch(result, s.test, s.effort))
    weight = s.tracking_weight if s.objective == "tracking" else 0.0
    scored["tune_objective"] = scored["objective"] + weight * scored["pos2_l2"]
    return scored[["success", "reason", "status", *STRICT]]


def outputs(cfg: DictConfig, path: pd.DataFrame) -> dict[Path, Output]:
    """tune_path.csv, tune_comparison.csv (the grid's best, the optimiser's last iterate, the
    point selected), the selected point as a gains file, config.yaml."""
    name = f"{cfg.experiment.name}_{cfg.controller.name}"
    ok = path[path["success"]]
    chosen = ok.sort_values(["tune_objective", "iteration"]).iloc[0] if len(ok) else None
    rows = [("start", path.iloc[0]), ("optimiser's last iterate", path.iloc[-1])]
    rows += (
        [("selected: least objective among strictly successful iterates", chosen)]
        if chosen is not None
        else []
    )
    columns = ["iteration", *[c for c in path.columns if c.startswith(("gains.", "controller."))]]
    columns += ["smooth_objective", "penalty", "success", "reason", *STRICT]
    comparison = pd.DataFrame([{"point": label} | row[columns].to_dict() for label, row in rows])
    out: dict[Path, Output] = {Path(PATH): path, Path(COMPARISON): comparison}
    if chosen is not None:
        axes = list(GAIN_AXES) + ([LAMBDA_AXIS] if LAMBDA_AXIS in path else [])
        out[Path(files.best_gains(f"tuned_{name}"))] = best_yaml(chosen, axes, cfg, PATH)
    return out | config_outputs([cfg])
