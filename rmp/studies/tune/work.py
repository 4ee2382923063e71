"""``rmp tune``: gains (and lambda) tuned by differentiating the flight (docs/tune.md).

The sweep's objective ||u||^2_L2 + 1/4 max ||u||^2 is made smooth (a soft maximum for the
peak) and the success test becomes exterior penalties (soft maxima of the settled errors, a
soft minimum of the wall distance). scipy's L-BFGS-B minimises it over log gains (and
lambda) with gradients from jax.value_and_grad through the compiled flight. Every iterate is
then flown again and judged by the sweep's strict test: the point selected is the strictly
successful iterate of least objective, the start included.
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable, Optional

import numpy as np
import pandas as pd

from rmp.config.schema import RmpConfig
from rmp.control.laws import GAIN_KEYS, REGISTRY
from rmp.errors import UserError
from rmp.flights.experiment import Experiment
from rmp.geometry.arrays import jax_numpy
from rmp.infra.sweep import GAIN_AXES, LAMBDA_AXIS, best_yaml, score_batch
from rmp.output import files
from rmp.output.tables import Output, config_outputs
from rmp.sim.compiled import differentiable_flight, interruptible
from rmp.sim.engine import prepare
from rmp.sim.step import Smoothing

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


def check_tunable(cfg: RmpConfig) -> None:
    """Refuse a config whose flight ``rmp tune`` cannot differentiate with its start held fixed."""
    if cfg.sim.engine != "jax":
        raise UserError("rmp tune differentiates the jax engine's flight: it needs sim.engine=jax")
    initial = cfg.experiment.initial
    if initial.attitude == "desired" or initial.rates != "zero":
        raise UserError(
            "rmp tune holds the start fixed, so it must not depend on the gains: "
            "experiment.initial.attitude=identity or heading, and experiment.initial.rates=zero"
        )
    if cfg.tune.lam and not REGISTRY[cfg.controller.name].preconditioned:
        raise UserError(f"tune.lam=true needs a preconditioned law; controller is {cfg.controller.name}")


def smoothing(cfg: RmpConfig) -> Smoothing:
    """``tune.smooth``: the soft extremes' temperatures."""
    return Smoothing(
        *(float(getattr(cfg.tune.smooth, k)) for k in ("peak", "position", "attitude", "clearance"))
    )


def smooth_objective(m: dict, cfg: RmpConfig, samples: int):
    """(objective, penalty) of one run's running metrics ``m`` (jax arrays): the effort with
    the soft peak, plus ``tune.penalty`` times the squared relative violations of the success
    test and the share of the flight not flown (a run that stops early); with
    ``tune.objective=tracking`` also tracking_weight times the integral of ||e_q||^2."""
    jnp = jax_numpy()
    s, t = cfg.tune, cfg.sweep.success
    key = "u2" if cfg.sweep.effort == "thrust_and_torque" else "tau2"

    def over(value, limit):
        return jnp.maximum(value / limit - 1.0, 0.0) ** 2

    penalty = over(m["pos_settled_soft"][0], t.settle_tol) + over(m["att_settled_soft"][0], t.settle_att_tol)
    penalty = penalty + over(m["pos_final"][0], t.final_tol) + (1.0 - m["count"][0] / samples)
    if t.body_radius > 0:
        penalty = penalty + jnp.maximum(1.0 - m["clearance_soft"][0] / t.body_radius, 0.0) ** 2
    tracking = s.tracking_weight * m["pos2_l2"][0] if s.objective == "tracking" else 0.0
    return m[f"{key}_l2"][0] + 0.25 * m[f"{key}_soft"][0] + tracking + s.penalty * penalty, penalty


def objective_and_gradient(experiment: Experiment) -> tuple[Callable, np.ndarray, list[str]]:
    """(theta -> (objective, penalty, gradient) as numpy, the start theta, the names of theta):
    theta = log gains, then lambda when tuned; compiled once."""
    import jax

    jnp = jax_numpy()
    cfg = experiment.cfg
    s = cfg.tune
    gains = np.array([[float(getattr(cfg.gains, k)) for k in GAIN_KEYS]])
    preconditioned = REGISTRY[cfg.controller.name].preconditioned
    lam0 = cfg.controller.lam if preconditioned else 0.0
    setup = experiment.setup(
        gains,
        cfg.sweep.success.settle_time,
        record=False,
        lam=[lam0] if preconditioned else None,
        smooth=smoothing(cfg),
    )
    flight, refs, _, t = prepare(*setup)
    metrics_of = differentiable_flight(flight, setup.x0, refs)

    def loss(theta):
        lam = theta[4] if s.lam else jnp.asarray(lam0)
        value, penalty = smooth_objective(metrics_of(jnp.exp(theta[:4]), lam), cfg, len(t))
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
    cfg: RmpConfig, progress: Optional[Callable[[int, int], None]] = None
) -> tuple[dict[Path, Output], str]:
    """Run ``rmp tune`` on ``cfg`` (its gains are the start); returns its outputs and the
    optimiser's closing message."""
    from scipy.optimize import minimize

    check_tunable(cfg)
    s, experiment = cfg.tune, Experiment.build(cfg)
    evaluate, theta0, names = objective_and_gradient(experiment)
    bounds = [tuple(np.log(s.bounds.gains))] * 4 + ([tuple(s.bounds.lam)] if s.lam else [])
    theta0 = np.clip(theta0, [b[0] for b in bounds], [b[1] for b in bounds])
    rows = []

    def record(theta: np.ndarray) -> None:
        value, penalty, grad = evaluate(theta)
        rows.append({"iteration": len(rows), **_point(theta, cfg), "smooth_objective": value})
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
    path = pd.concat([path, _judge(experiment, path)], axis=1)
    return outputs(cfg, path), f"L-BFGS-B: {result.message} after {result.nit} iterations\n" + summary(
        path, str(s.objective)
    )


def summary(path: pd.DataFrame, objective: str) -> str:
    """The start and the selected point in one line each: the objective tuned, the paper's
    objective, the RMS position error and the success test."""
    ok = path[path["success"]]
    chosen = ok.sort_values(["tune_objective", "iteration"]).iloc[0] if len(ok) else None
    lines = []
    for label, row in (("start", path.iloc[0]), ("selected", chosen)):
        if row is None:
            lines.append("selected: none (no iterate passes the strict success test)")
            continue
        paper = "" if objective == "paper" else f", the paper's objective {row['objective']:.6g}"
        test = "passed" if row["success"] else "failed: " + row["reason"]
        lines.append(
            f"{label}: {objective} objective {row['tune_objective']:.6g}{paper}, RMS position error "
            f"{row['pos_rms']:.4g} m, success test {test}"
        )
    return "\n".join(lines)


def _point(theta: np.ndarray, cfg: RmpConfig) -> dict:
    point = {axis: float(np.exp(theta[i])) for i, axis in enumerate(GAIN_AXES)}
    if REGISTRY[cfg.controller.name].preconditioned:
        point[LAMBDA_AXIS] = float(theta[4]) if cfg.tune.lam else cfg.controller.lam
    return point


def _judge(experiment: Experiment, path: pd.DataFrame) -> pd.DataFrame:
    """Every iterate flown again (one batch) and judged by the sweep's strict test."""
    cfg = experiment.cfg
    test, s = cfg.sweep.success, cfg.tune
    lam = path[LAMBDA_AXIS].to_numpy() if LAMBDA_AXIS in path else None
    result = experiment.fly(
        path[list(GAIN_AXES)].to_numpy(), settle_time=test.settle_time, record=False, lam=lam
    )
    scored = pd.DataFrame(score_batch(result, test, str(cfg.sweep.effort)))
    weight = s.tracking_weight if s.objective == "tracking" else 0.0
    scored["tune_objective"] = scored["objective"] + weight * scored["pos2_l2"]
    return scored[["success", "reason", "status", *STRICT]]


def outputs(cfg: RmpConfig, path: pd.DataFrame) -> dict[Path, Output]:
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


def terminal(outputs: dict) -> str:
    """The start, the optimiser's last iterate and the point selected, side by side."""
    from rmp.output.terminal import table

    shown = outputs[Path(COMPARISON)].drop(columns=["smooth_objective", "penalty"])
    return table(shown.set_index("point").T.rename_axis("point").reset_index())
