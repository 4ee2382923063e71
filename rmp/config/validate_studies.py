"""The checks of the sections that commands and studies read (sweep, study.*, diagnose, compare,
tune), each a one-line UserError naming the key; called by rmp.config.validate."""

from __future__ import annotations

import math

from rmp.config import schema
from rmp.config.checks import array, choice, leaves, number, shown, whole
from rmp.control.laws import REGISTRY
from rmp.errors import UserError

GAIN_SOURCES = ("euclidean", "preconditioned", "configured")  # compare.gain_sets: whose gains


def sweep(cfg) -> None:
    s, path = cfg.sweep, "sweep.success"
    whole(s.chunk_size, "sweep.chunk_size")
    whole(s.max_runs, "sweep.max_runs")
    t = s.success
    number(t.final_tol, f"{path}.final_tol", low=0)
    number(t.settle_time, f"{path}.settle_time", low=0, strict=False)
    number(t.settle_tol, f"{path}.settle_tol", low=0)
    number(t.settle_att_tol, f"{path}.settle_att_tol", low=0)
    number(t.body_radius, f"{path}.body_radius", low=0, strict=False)


def study_lambda(cfg) -> None:
    whole(cfg.study.lam.chunk_size, "study.lam.chunk_size")


def robustness(cfg) -> None:
    r, path = cfg.study.robustness, "study.robustness"
    samples = whole(r.samples, f"{path}.samples")
    whole(r.seed, f"{path}.seed", strict=False)
    whole(r.chunk_size, f"{path}.chunk_size")
    lambdas(r.lams, f"{path}.lams")
    laws = len(r.controllers) if r.protocol == "own_gains" else len(cfg.compare.gain_sets) * (1 + len(r.lams))
    flights(cfg, f"{path}.samples", samples, laws * len(r.omega_d), "laws or gain sets x lambdas x omega_d")
    if not r.controllers:
        raise UserError(f"{path}.controllers must list some of {', '.join(REGISTRY)}; got []")
    if not r.omega_d or any(o not in ("finite_difference", "autodiff") for o in r.omega_d):
        raise UserError(
            f"{path}.omega_d must list some of finite_difference, autodiff; got {shown(list(r.omega_d))}"
        )
    number(r.offset_radius, f"{path}.offset_radius", low=0, strict=False)
    number(r.mass, f"{path}.mass", low=0, strict=False, high=0.9)
    number(r.inertia, f"{path}.inertia", low=0, strict=False, high=0.9)
    number(r.force, f"{path}.force", low=0, strict=False)
    for k in ("position", "velocity", "rates", "attitude"):
        number(getattr(r.noise, k), f"{path}.noise.{k}", low=0, strict=False)


MAX_LAM = 1e3  # lambda: beyond, g_lambda's condition number (1 + lambda^2 |X|^2) passes 1e6 (docs/studies.md)
FLIGHT_S = 0.02  # [s] of one flight, for the estimates of refusals (as the sweep's)


def lambdas(values, key: str, zero: bool = False) -> None:
    """A non-empty list of lambdas in (0, MAX_LAM] ([0, MAX_LAM] where ``zero``)."""
    if not values or any(
        not math.isfinite(v) or not (0 <= v if zero else 0 < v) or v > MAX_LAM for v in values
    ):
        why = "" if zero else " (lambda = 0 is always flown)"
        raise UserError(
            f"{key} must list lambdas in {'[' if zero else '('}0, {MAX_LAM:g}]{why}; "
            f"got {shown(list(values))}"
        )


def flights(cfg, key: str, count: int, each: int, what: str) -> None:
    """Refuse ``count`` (of ``key``) of ``each`` flights beyond sweep.max_runs flights, with the
    time they would take."""
    from rmp.config.sweep_syntax import raise_limit

    total = count * each
    if total > cfg.sweep.max_runs:
        raise UserError(
            f"{key} = {count} makes {total:.3g} flights ({each} a sample: {what}), about "
            f"{total * FLIGHT_S / 3600:.3g} h at {FLIGHT_S * 1e3:g} ms each; "
            f"{raise_limit(cfg.sweep.max_runs, total)}"
        )


def geodesics(cfg) -> None:
    g, path = cfg.study.geodesics, "study.geodesics"
    lambdas(g.lams, f"{path}.lams", zero=True)
    if not g.angles or any(not math.isfinite(a) or not 0 <= a <= 180 for a in g.angles):
        raise UserError(
            f"{path}.angles must be a non-empty list of degrees in [0, 180]; got {list(g.angles)}"
        )
    starts = whole(g.starts, f"{path}.starts")
    whole(g.seed, f"{path}.seed", strict=False)
    number(g.margin, f"{path}.margin", low=0, strict=False)
    length = number(g.length, f"{path}.length", low=0)
    spacing = number(g.spacing, f"{path}.spacing", low=0, high=length)
    number(g.rtol, f"{path}.rtol", low=0, high=1e-3)
    number(g.atol, f"{path}.atol", low=0)
    count = starts * len(g.angles) * len(g.lams)
    if count > cfg.sweep.max_runs or count * length / spacing > 1e8:
        raise UserError(
            f"{path}: {count} geodesics of {length:g} m every {spacing:g} m is too much "
            f"(sweep.max_runs is {cfg.sweep.max_runs}, at most 1e8 points): fewer starts, angles or lams"
        )


def stability(cfg) -> None:
    s, path = cfg.study.stability, "study.stability"
    lambdas(s.lams, f"{path}.lams")
    number(s.window, f"{path}.window", low=0, high=1e3)


def sensitivity(cfg) -> None:
    s, path = cfg.study.sensitivity, "study.sensitivity"
    samples, seed = (
        number(s.samples, f"{path}.samples", low=0),
        number(s.seed, f"{path}.seed", low=0, strict=False),
    )
    if samples != int(samples) or seed != int(seed):
        raise UserError(f"{path}.samples and {path}.seed must be whole numbers; got {samples:g}, {seed:g}")
    lambdas(s.lams, f"{path}.lams")
    each = (1 + len(s.lams)) * len(cfg.compare.gain_sets)
    flights(cfg, f"{path}.samples", int(samples), each, "lambdas x gain sets")
    if s.method == "sobol" and int(samples) & (int(samples) - 1):
        raise UserError(f"{path}.method=sobol needs a power of 2 samples; got {int(samples)}")
    number(s.share, f"{path}.share", low=0.5, high=1.0)
    choice(s.engine, f"{path}.engine", ("numpy", "jax"))
    whole(s.horizon_block, f"{path}.horizon_block", strict=False)
    ranges = list(leaves(s.ranges))
    if not ranges:
        raise UserError(f"{path}.ranges is empty: nothing to sample")
    for key, pair in ranges:
        low_high = isinstance(pair, list) and len(pair) == 2
        if not low_high or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in pair):
            raise UserError(f"{path}.ranges.{key} must be [low, high]; got {shown(pair)}")
        if not pair[0] < pair[1]:
            raise UserError(f"{path}.ranges.{key} must have low < high; got {pair}")


TASK_FAMILIES = ("circle", "lissajous", "waypoints", "maze")  # rmp study tasks (rmp.studies.tasks)
MAX_TASKS = 10_000  # each task is several flights at two rates


def tasks(cfg) -> None:
    s, path = cfg.study.tasks, "study.tasks"
    count = whole(s.count, f"{path}.count", low=2)
    if count > MAX_TASKS:
        raise UserError(
            f"{path}.count must be <= {MAX_TASKS} (each task flies 2 x (1 + lams) flights); got {count}"
        )
    whole(s.seed, f"{path}.seed", strict=False)
    if not s.families or len(set(s.families)) != len(s.families):
        raise UserError(f"{path}.families must list distinct families of {', '.join(TASK_FAMILIES)}")
    for family in s.families:
        choice(family, f"{path}.families", TASK_FAMILIES)
    lambdas(s.lams, f"{path}.lams")
    number(s.duration, f"{path}.duration", low=0.5, high=60.0)
    number(s.inexact_share, f"{path}.inexact_share", low=0.0, strict=False, high=1.0)
    number(s.shift, f"{path}.shift", low=0.0, strict=False, high=0.9)
    number(s.speed_error, f"{path}.speed_error", low=0.0, strict=False, high=0.9)
    number(s.offset, f"{path}.offset", low=0.0, strict=False, high=0.9)
    if s.shift + s.offset >= 1.0:
        raise UserError(f"{path}.shift + {path}.offset must be < 1: the start must lie inside the tube")
    number(s.holdout, f"{path}.holdout", low=0.0, high=0.9)
    choice(s.measure, f"{path}.measure", ("pos_rms", "vel_rms", "pos_settled", "u2_l2", "u2_peak"))
    whole(s.chunk_size, f"{path}.chunk_size", low=1)
    whole(s.horizon_block, f"{path}.horizon_block", strict=False)


def diagnose(cfg) -> None:
    d = cfg.diagnose
    number(d.dt, "diagnose.dt", low=0)
    number(d.tol, "diagnose.tol", low=0, strict=False)


def compare(cfg) -> None:
    c, path = cfg.compare, "compare"
    lambdas(c.lams, f"{path}.lams")
    for key, values, allowed in (
        ("tensors", c.tensors, [t.value for t in schema.Tensor]),
        ("gain_sets", c.gain_sets, GAIN_SOURCES),
    ):
        if not values or any(v not in allowed for v in values) or len(set(values)) != len(values):
            raise UserError(
                f"{path}.{key} must list distinct values of {', '.join(allowed)}; got {shown(list(values))}"
            )
    if c.refine != int(c.refine) or c.refine < 2:
        raise UserError(f"compare.refine must be a whole number >= 2; got {shown(c.refine)}")
    for k in ("position", "velocity", "relative"):
        number(getattr(c.tie, k), f"compare.tie.{k}", low=0, strict=False)
    window = array(c.fit_window, "compare.fit_window", (2,))
    if not 0 <= window[0] < window[1]:
        raise UserError(
            f"compare.fit_window must be [start, end] with 0 <= start < end; got {window.tolist()}"
        )
    number(c.transient_tol, "compare.transient_tol", low=0)
    number(c.practical, "compare.practical", low=0, high=1, strict=False)


MAX_ITERATIONS = 10_000  # of L-BFGS-B: its default budget is 15 000 evaluations


def tune(cfg) -> None:
    t = cfg.tune
    if whole(t.iterations, "tune.iterations") > MAX_ITERATIONS:
        raise UserError(
            f"tune.iterations must be <= {MAX_ITERATIONS} (each flies the law several times); "
            f"got {t.iterations}"
        )
    for key, positive in (("gains", True), ("lam", False)):  # gains are tuned in log space
        pair = list(getattr(t.bounds, key))
        numbers = len(pair) == 2 and all(
            isinstance(v, (int, float)) and not isinstance(v, bool) for v in pair
        )
        if not numbers or not ((pair[0] > 0) if positive else (pair[0] >= 0)) or not pair[0] < pair[1]:
            raise UserError(
                f"tune.bounds.{key} must be [low, high] with {'0 <' if positive else '0 <='} low < high; "
                f"got {pair}"
            )
    for k in ("peak", "position", "attitude", "clearance"):
        number(getattr(t.smooth, k), f"tune.smooth.{k}", low=0)
    number(t.penalty, "tune.penalty", low=0, strict=False)
    number(t.tracking_weight, "tune.tracking_weight", low=0, strict=False)
