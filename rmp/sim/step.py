"""One control sample of the closed loop, written once for every engine: the controller's
command, the running metrics, the plant over a period and the stop tests, on the array
namespace of the state (numpy in rmp.sim.engine's loop, jax in rmp.sim.compiled's scan)."""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any, Literal, NamedTuple, Optional

import numpy as np

from rmp.control.controller import Command, Controller, attitude_error, control, initial_memory
from rmp.control.laws import Gains, tracking_errors
from rmp.geometry.arrays import dot, is_jax, matmul, namespace, tmatvec
from rmp.geometry.so3 import exp
from rmp.sim.dynamics import rkmk4_step
from rmp.sim.result import Series, Status
from rmp.world.body import Body, Input, State, Vehicle
from rmp.world.maze import Maze
from rmp.world.reference import Reference


@dataclass(frozen=True)
class Smoothing:
    """Temperatures of the smooth extremes a flight also accumulates for ``rmp tune``
    (docs/tune.md): soft-max_tau(x_k) = tau log sum_k exp(x_k / tau), which lies between max x_k
    and max x_k + tau log n; the soft minimum likewise."""

    peak: float  # of ||u||^2 and ||tau||^2 [their units]
    position: float  # of the settled position error [m]
    attitude: float  # of the settled attitude error ||e_R|| [1]
    clearance: float  # of the soft minimum distance to the walls [m]


SMOOTH = ("u2_soft", "tau2_soft", "pos_settled_soft", "att_settled_soft", "clearance_soft")


@dataclass(frozen=True)
class RotorpyPlant:
    """rotorpy's multirotor as the plant (docs/vehicle.md): ``vehicle``, rotorpy's parameter set
    (VEHICLES) with ``params`` ((key, value) pairs) over it; its aerodynamics on or off; a constant
    ``wind`` [m/s]; motion-capture noise densities (position, velocity, attitude, rates), or None
    for none, drawn from ``seed``; the maze's walls as blocks of this ``wall`` half-thickness [m];
    rotorpy's RK45 tolerances; ``peer``: rotorpy's SE3Control flies instead of the law, with its own
    gains or with the law's matched (the peer baseline)."""

    vehicle: str = "hummingbird"
    params: tuple = ()
    aero: bool = True
    wind: tuple = (0.0, 0.0, 0.0)
    mocap: Optional[tuple] = None
    seed: int = 0
    wall: float = 0.005
    rtol: float = 1e-3
    atol: float = 1e-6
    peer: Optional[Literal["own", "matched"]] = None  # fly rotorpy's SE3Control instead of the law


@dataclass(frozen=True)
class MultirotorPlant:
    """rotorpy's multirotor model flown by rmp's own engines (docs/vehicle.md): ``vehicle`` and
    ``params`` as for RotorpyPlant, its aerodynamics on or off, a constant ``wind`` [m/s]."""

    vehicle: str = "hummingbird"
    params: tuple = ()
    aero: bool = True
    wind: tuple = (0.0, 0.0, 0.0)


@dataclass(frozen=True)
class SimOptions:
    """Control period T, plant steps per period, engine, horizon, and the stop tests."""

    period: float = 0.002
    substeps: int = 2
    engine: Literal["jax", "numpy", "scipy"] = "numpy"
    duration: Optional[float] = None  # None: up to the reference's t_f
    bound: float = 1e3  # |p|, |v| or |Omega| beyond this: diverged
    body_radius: float = 0.0  # collided when closer than this to a wall
    rtol: float = 1e-12  # the scipy oracle's tolerances
    atol: float = 1e-12
    record: bool = True  # keep the time series (else metrics only)
    settle_time: float = 0.0  # pos_max_settled: the largest error from here on
    smooth: Optional[Smoothing] = None  # also accumulate the SMOOTH extremes (rmp tune)
    plant: Optional[RotorpyPlant | MultirotorPlant] = None  # None: rmp's body; else a multirotor
    horizon_block: int = 0  # jax: the scan's samples a multiple of this (references of any length share it)


@dataclass(frozen=True)
class Noise:
    """Measurement noise: the controller sees p, p', Omega and R perturbed by independent
    Gaussians of standard deviations ``std`` = (position [m], velocity [m/s], rates [rad/s],
    attitude [rad], R Exp(delta)); one stream per run, from ``seeds`` (B,); each draw held
    for ``hold`` control periods (a flight at hold times the rate sees the same signal)."""

    std: tuple[float, float, float, float]
    seeds: np.ndarray
    hold: int = 1

    def draws(self, samples: int) -> np.ndarray:
        """(B, samples, 12) scaled draws, run i's from default_rng(seeds[i]) alone."""
        scale = np.repeat(np.asarray(self.std, dtype=float), 3)
        fresh = -(-samples // self.hold)
        d = np.stack([np.random.default_rng(int(s)).standard_normal((fresh, 12)) for s in self.seeds])
        return np.repeat(d, self.hold, axis=1)[:, :samples] * scale

    @staticmethod
    def measured(x: State, d: np.ndarray) -> State:
        """What the controller sees of x given draws d (B, 12)."""
        R = matmul(x.R, exp(d[:, 9:12]))
        return State(R, x.p + d[:, 0:3], tmatvec(R, x.pdot + d[:, 3:6]), x.Omega + d[:, 6:9])


CODES = (Status.OK, Status.DIVERGED, Status.COLLIDED, Status.LEFT_MAZE, Status.LEFT_FIELD)  # status as int
_DIVERGED, _COLLIDED, _LEFT, _LEFT_FIELD = 1, 2, 3, 4


@dataclass(frozen=True)
class Flight:
    """What every control sample of one flight shares: the controller, the plant (the body, or a
    multirotor flown with the controller's commands mapped to it), the maze, the options and the
    gains; ``N`` control periods, the settling sample, whether noise is drawn; ``horizon``: the
    last sample a (padded) scan computes, past N, where every run is frozen (None: N)."""

    ctrl: Controller
    plant: Body | Vehicle
    maze: Maze
    opts: SimOptions
    gains: Gains
    N: int
    settle_index: int
    noisy: bool
    horizon: Optional[int] = None

    @property
    def last(self) -> int:
        """The last sample computed: the scan's horizon, else N."""
        return self.N if self.horizon is None else self.horizon


class Ended(NamedTuple):
    """How each run of a batch ended: its status code, the sample it stopped at, its running
    metrics (by name, as :func:`metrics` reads them) and, from rotorpy, the check that stopped it."""

    status: Any
    stop: Any
    metrics: dict
    why: Optional[tuple[str, ...]] = None


class Carry(NamedTuple):
    """A batch's flight from one control sample to the next (a jax pytree, scan's carry)."""

    x: State
    memory: Any
    active: Any
    status: Any
    stop: Any
    clearance: Any
    metrics: dict

    def ended(self) -> Ended:
        return Ended(self.status, self.stop, self.metrics)


def metrics_start(xp, B: int, hybrid: bool, smooth: bool = False) -> dict:
    """The running metrics before sample 0 (sums and peaks 0, clearance infinite until
    :func:`start` gives it the start's; soft maxima -inf, the soft minimum +inf)."""
    zeros = xp.zeros(B)
    names = ("u2_l2", "u2_peak", "tau2_l2", "tau2_peak", "pos2_l2", "pos_settled", "att_settled")
    names += ("pos_sq", "vel_sq", "pos_max", "vel_max", "pos_final", "vel_final", "count")
    acc = {n: zeros for n in names} | {"clearance": xp.full(B, xp.inf)}
    if smooth:
        acc |= {n: xp.full(B, xp.inf if n == "clearance_soft" else -xp.inf) for n in SMOOTH}
    if hybrid:
        acc |= {"switches": zeros, "on_count": zeros, "last_on": xp.zeros(B, dtype=bool)}
    return acc


def _norm(xp, e):
    """|e| with a finite derivative at e = 0 (where sqrt's is infinite, and jax's where would
    turn it into NaN): the same value everywhere."""
    s = dot(e, e)
    return xp.where(s > 0, xp.sqrt(xp.where(s > 0, s, 1.0)), 0.0)


def accumulate(flight: Flight, acc: dict, k, a, cmd: Command, clearance) -> dict:
    """The running metrics after sample k of the runs ``a`` (B,) that are still flying."""
    xp = namespace(a, cmd.e_q)
    pos, vel, att = (_norm(xp, e) for e in (cmd.e_q, cmd.e_v, cmd.e_R))
    tau2 = dot(cmd.input.tau, cmd.input.tau)
    u2 = cmd.input.f**2 + tau2
    inner = a & (k < flight.N)  # the L2 sums are over the N periods
    settled = a & (k >= flight.settle_index)

    def peak(name, value, where=a):
        return xp.where(where, xp.maximum(acc[name], value), acc[name])

    out = dict(acc)
    out |= {
        "u2_l2": acc["u2_l2"] + xp.where(inner, u2 * flight.ctrl.period, 0.0),
        "tau2_l2": acc["tau2_l2"] + xp.where(inner, tau2 * flight.ctrl.period, 0.0),
        "pos2_l2": acc["pos2_l2"] + xp.where(inner, pos**2 * flight.ctrl.period, 0.0),
        "u2_peak": peak("u2_peak", u2),
        "tau2_peak": peak("tau2_peak", tau2),
        "pos_settled": peak("pos_settled", pos, settled),
        "att_settled": peak("att_settled", att, settled),
        "pos_sq": acc["pos_sq"] + xp.where(a, pos**2, 0.0),
        "vel_sq": acc["vel_sq"] + xp.where(a, vel**2, 0.0),
        "pos_max": peak("pos_max", pos),
        "vel_max": peak("vel_max", vel),
        "pos_final": xp.where(a, pos, acc["pos_final"]),
        "vel_final": xp.where(a, vel, acc["vel_final"]),
        "count": acc["count"] + xp.where(a, 1.0, 0.0),
        "clearance": xp.where(a, xp.minimum(acc["clearance"], clearance), acc["clearance"]),
    }
    sm = flight.opts.smooth
    if sm is not None:

        def soft(name, value, tau, where=a, sign=1.0):  # sign -1: the soft minimum
            return xp.where(
                where, sign * tau * xp.logaddexp(sign * acc[name] / tau, sign * value / tau), acc[name]
            )

        out |= {
            "u2_soft": soft("u2_soft", u2, sm.peak),
            "tau2_soft": soft("tau2_soft", tau2, sm.peak),
            "pos_settled_soft": soft("pos_settled_soft", pos, sm.position, settled),
            "att_settled_soft": soft("att_settled_soft", att, sm.attitude, settled),
            "clearance_soft": soft("clearance_soft", clearance, sm.clearance, sign=-1.0),
        }
    if cmd.on is not None:
        out |= {
            "switches": acc["switches"] + xp.where(a & (k > 0) & (cmd.on != acc["last_on"]), 1.0, 0.0),
            "on_count": acc["on_count"] + xp.where(a & cmd.on, 1.0, 0.0),
            "last_on": cmd.on,
        }
    return out


def metrics(acc: dict) -> dict[str, np.ndarray]:
    """The measures of the runs; NaN (nothing measured) for a run stopped before its first
    sample, but its start's clearance."""
    acc = {k: np.asarray(v) for k, v in acc.items()}
    n = np.maximum(acc["count"], 1)
    none = acc["count"] == 0
    out = {
        "u2_l2": acc["u2_l2"],
        "u2_peak": acc["u2_peak"],
        "tau2_l2": acc["tau2_l2"],
        "tau2_peak": acc["tau2_peak"],
        "pos2_l2": acc["pos2_l2"],
        "pos_rms": np.sqrt(acc["pos_sq"] / n),
        "pos_max": acc["pos_max"],
        "pos_final": acc["pos_final"],
        "pos_max_settled": acc["pos_settled"],
        "att_max_settled": acc["att_settled"],
        "vel_rms": np.sqrt(acc["vel_sq"] / n),
        "vel_max": acc["vel_max"],
        "vel_final": acc["vel_final"],
        "min_clearance": acc["clearance"],
    } | {name: acc[name] for name in SMOOTH if name in acc}
    out |= {"switches": acc["switches"], "precond_fraction": acc["on_count"] / n} if "switches" in acc else {}
    return {k: v if k == "min_clearance" else np.where(none, np.nan, v) for k, v in out.items()}


def _check(x: State, before, clearance, maze: Maze, opts: SimOptions, ctrl=None):
    """(status code per run, 0 while flying, and wall distance) after a move from positions
    ``before``, whose wall distance was ``clearance``: finite and bounded, no wall crossed or
    touched, still inside, and, where ``ctrl``'s law uses its field (lambda > 0), inside the
    field's domain if it has one (a tube). A move shorter than the distance to the walls cannot
    cross one."""
    xp = namespace(x.p, before)
    big = xp.maximum(xp.abs(x.p).max(-1), xp.maximum(xp.abs(x.v).max(-1), xp.abs(x.Omega).max(-1)))
    finite = xp.isfinite(big) & (big < opts.bound) & xp.isfinite(x.R).all(axis=(-1, -2))
    p = xp.where(finite[:, None], x.p, before)
    distance = maze.wall_distance(p)
    inside = maze.inside(p)
    step = p - before
    near = xp.sqrt(dot(step, step)) >= clearance
    hit = (inside & (distance <= opts.body_radius)) | (near & maze.crosses_wall(before, p))
    code = xp.where(~finite, _DIVERGED, xp.where(hit, _COLLIDED, xp.where(~inside, _LEFT, 0)))
    if ctrl is not None and getattr(ctrl.field, "bounded", False):
        used = xp.asarray(ctrl.law.lam) > 0
        code = xp.where((code == 0) & used & ~ctrl.field.inside(p), _LEFT_FIELD, code)
    return code, distance


def step(flight: Flight, carry: Carry, k, ref: Reference, draw, advance) -> tuple[Carry, Series]:
    """One control sample k: command, record, advance the plant over a period, check the move.
    A run that stops keeps its state; the same lines run under numpy (a loop) and jax (scan)."""
    x, flying, status, stop = carry.x, carry.active, carry.status, carry.stop
    xp = namespace(x.p, flying)
    active = flying & (k <= flight.N)  # past its horizon (a padded scan) a run is frozen
    seen = x if draw is None else Noise.measured(x, draw)
    cmd, memory = control(flight.ctrl, seen, ref, flight.gains, carry.memory)
    broken = active & ~cmd.finite  # a non-finite command: diverged, before it acts
    status = xp.where(broken, _DIVERGED, status)
    stop = xp.where(broken, xp.maximum(k - 1, 0), stop)
    active = active & ~broken
    u = Input(xp.where(cmd.finite, cmd.input.f, 0.0), xp.where(cmd.finite[:, None], cmd.input.tau, 0.0))
    if isinstance(flight.plant, Vehicle):  # the vehicle's thrust and moment, recorded as its input
        u = flight.plant.command(flight.ctrl.body, seen.Omega, u)
    cmd = replace(cmd, input=u)
    if flight.noisy:
        e_q, e_v = tracking_errors(x, ref)
        cmd = replace(cmd, e_q=e_q, e_v=e_v, e_R=attitude_error(x.R, cmd.R_d))
    acc = accumulate(flight, carry.metrics, k, active, cmd, carry.clearance)
    sample = Series(x.p, x.pdot, x.R, x.Omega, cmd.e_q, cmd.e_v, u.f, u.tau, cmd.on)
    x_next = advance(x, u, k, active)
    code, clearance = _check(x_next, x.p, carry.clearance, flight.maze, flight.opts, flight.ctrl)
    newly = active & (code != 0) & (k < flight.N)
    status = xp.where(newly, code, status)
    stop = xp.where(newly, k, stop)
    active = active & ~newly
    x = x_next.where(active, x)
    return Carry(x, memory, flying & ~broken & ~newly, status, stop, clearance, acc), sample


def start(flight: Flight, x0: State, ref0: Reference, draw0) -> Carry:
    """The carry before sample 0; a multirotor's rotors start at hover speed unless x0 has them."""
    xp = namespace(x0.p)
    B = len(x0.p)
    if isinstance(flight.plant, Vehicle) and x0.rotors is None:
        x0 = replace(x0, rotors=xp.full((B, len(flight.plant.rotor_pos)), flight.plant.hover_speed))
    seen = x0 if draw0 is None else Noise.measured(x0, draw0)
    clearance = _check(x0, x0.p, xp.full(B, xp.inf), flight.maze, flight.opts)[1]
    metrics = metrics_start(xp, B, flight.ctrl.law.spec.switched, flight.opts.smooth is not None)
    return Carry(
        x0,
        initial_memory(flight.ctrl, seen, ref0, flight.gains),
        xp.ones(B, dtype=bool),
        xp.zeros(B, dtype=int),
        xp.full(B, flight.N),
        clearance,
        metrics | {"clearance": clearance},  # a run stopped at once has its start's
    )


def rk_advance(flight: Flight):
    """The plant over one control period by ``opts.substeps`` RKMK4 steps: a Python loop on
    numpy arrays, one ``jax.lax.fori_loop`` on jax ones (one plant step to compile); a
    multirotor's rotor speeds then clipped to its limits."""
    h, n = flight.ctrl.period / flight.opts.substeps, flight.opts.substeps
    vehicle = flight.plant if isinstance(flight.plant, Vehicle) else None

    def advance(x: State, u: Input, _k, _active) -> State:
        def one(_, y: State) -> State:
            return rkmk4_step(flight.plant, y, u, h)

        if is_jax(x.p):
            import jax

            x = jax.lax.fori_loop(0, n, one, x)
        else:
            for i in range(n):
                x = one(i, x)
        if vehicle is None:
            return x
        clipped = namespace(x.rotors).clip(x.rotors, vehicle.speed_min, vehicle.speed_max)
        return replace(x, rotors=clipped)  # as rotorpy's Multirotor.step clips them

    return advance
