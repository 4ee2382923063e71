"""The closed loop: a sampled-data controller on the rigid body, batched over gain sets.

``engine="batched"`` advances the whole batch in lockstep with the RKMK4 step;
``engine="scipy"`` integrates each run separately with solve_ivp (DOP853) between control
samples, the oracle. Both hold the controller's input constant over a control period.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Literal, Optional

import numpy as np
from scipy.integrate import solve_ivp

from rmp.control.controller import Command, Controller, attitude_error, control, initial_memory
from rmp.control.laws import Gains, tracking_errors
from rmp.geometry.so3 import exp
from rmp.sim.dynamics import flatten, rkmk4_step, unflatten, vector_field
from rmp.sim.result import Result, Series, Status
from rmp.world.body import Body, Input, State
from rmp.world.maze import Maze
from rmp.world.reference import IntegralCurve, Reference

ENGINES = ("batched", "scipy")
INITIAL_OPTIONS = {
    "attitude": ("identity", "desired"),
    "velocity": ("zero", "reference"),
    "rates": ("zero", "desired"),
}


@dataclass(frozen=True)
class SimOptions:
    """Control period T, plant steps per period, engine, horizon, and the stop tests."""

    period: float = 0.002
    substeps: int = 2
    engine: Literal["batched", "scipy"] = "batched"
    duration: Optional[float] = None  # None: up to the reference's t_f
    bound: float = 1e3  # |p|, |v| or |Omega| beyond this: diverged
    body_radius: float = 0.0  # collided when closer than this to a wall
    rtol: float = 1e-12  # the scipy oracle's tolerances
    atol: float = 1e-12
    record: bool = True  # keep the time series (else metrics only)
    settle_time: float = 0.0  # pos_max_settled: the largest error from here on


@dataclass(frozen=True)
class Noise:
    """Measurement noise: the controller sees p, p', Omega and R perturbed by independent
    Gaussians of standard deviations ``std`` = (position [m], velocity [m/s], rates [rad/s],
    attitude [rad], R Exp(delta)); one stream per run, from ``seeds`` (B,)."""

    std: tuple[float, float, float, float]
    seeds: np.ndarray

    def draws(self, samples: int) -> np.ndarray:
        """(B, samples, 12) scaled draws, run i's from default_rng(seeds[i]) alone."""
        scale = np.repeat(np.asarray(self.std, dtype=float), 3)
        return (
            np.stack([np.random.default_rng(int(s)).standard_normal((samples, 12)) for s in self.seeds])
            * scale
        )

    @staticmethod
    def measured(x: State, d: np.ndarray) -> State:
        """What the controller sees of x given draws d (B, 12)."""
        R = x.R @ exp(d[:, 9:12])
        return State(R, x.p + d[:, 0:3], np.einsum("bji,bj->bi", R, x.pdot + d[:, 3:6]), x.Omega + d[:, 6:9])


@dataclass(frozen=True)
class Perturbation:
    """Per-run departures from the nominal set-up that the controller does not know."""

    offset: np.ndarray  # (B, 3) added to the start q0 [m]
    inertia_scale: np.ndarray  # (B, 3) the plant's J = J_model * scale
    mass_ratio: np.ndarray  # (B,) m / m_model
    force: np.ndarray  # (B, 3) constant world-frame disturbance acceleration [m/s^2]
    noise: Optional[Noise] = None

    def plant(self, model: Body) -> Body:
        """The body that flies, for the controller's model ``model``."""
        return Body(model.inertia * self.inertia_scale, model.torque_input, self.mass_ratio, self.force)


def initial_state(
    ctrl: Controller,
    curve: IntegralCurve,
    gains: Gains,
    offset: np.ndarray,
    attitude: str = "identity",
    velocity: str = "zero",
    rates: str = "zero",
) -> State:
    """The start q0 = p_d(0) + offset, one copy per gain set.

    attitude: ``identity`` or ``desired`` (R_d of the law at t = 0); velocity: ``zero`` or
    ``reference`` (p'(0) = p_d'(0)); rates: ``zero`` or ``desired`` (Omega_d at t = 0).
    With zero offset and all three ``desired``/``reference`` the run starts on the reference.
    """
    B = len(gains)
    ref0 = _reference_samples(ctrl, curve, np.zeros(1))
    p0 = np.broadcast_to(ref0.p[0] + offset, (B, 3)).copy()
    pdot = np.broadcast_to(ref0.v[0] if velocity == "reference" else np.zeros(3), (B, 3))
    x = State(np.broadcast_to(np.eye(3), (B, 3, 3)).copy(), p0, pdot.copy(), np.zeros((B, 3)))
    if attitude == "identity" and rates == "zero":
        return x
    ref = ref0.at(0)
    cmd = control(ctrl, x, ref, gains, initial_memory(ctrl, x, ref, gains))[0]
    R = cmd.R_d if attitude == "desired" else x.R
    x = State(R, p0, np.einsum("bji,bj->bi", R, pdot), x.Omega)
    if rates == "desired":
        cmd = control(ctrl, x, ref, gains, initial_memory(ctrl, x, ref, gains))[0]
        x = State(R, p0, x.v, np.einsum("bji,bjk,bk->bi", R, cmd.R_d, cmd.Omega_d))
    return x


def control_grid(t_f: float, opts: SimOptions) -> np.ndarray:
    """t_k = k T, k = 0..N, N T <= min(t_f, duration)."""
    horizon = t_f if opts.duration is None else min(t_f, opts.duration)
    return np.arange(int(np.floor(horizon / opts.period + 1e-9)) + 1) * opts.period


def _reference_samples(ctrl: Controller, curve: IntegralCurve, t: np.ndarray) -> Reference:
    """The reference on the grid t, with X and DX at p_d where the law needs them."""
    refs = curve.sample(t)
    return refs.with_field(ctrl.field) if ctrl.law.needs_field_at_reference else refs


class _Recorder:
    """Collects samples and running metrics; freezes a run at its stop."""

    def __init__(self, B: int, N: int, period: float, record: bool, settle_index: int) -> None:
        self.period, self.record, self.settle_index = period, record, settle_index

        def shape(*s):
            return np.zeros((B, N + 1) + s)

        self.series = (
            Series(
                shape(3), shape(3), shape(3, 3), shape(3), shape(3), shape(3), np.zeros((B, N + 1)), shape(3)
            )
            if record
            else None
        )
        self.u2_l2, self.u2_peak = np.zeros(B), np.zeros(B)
        self.tau2_l2, self.tau2_peak = np.zeros(B), np.zeros(B)
        self.pos_settled, self.att_settled = np.zeros(B), np.zeros(B)
        self.pos_sq, self.vel_sq = np.zeros(B), np.zeros(B)
        self.pos_max, self.vel_max = np.zeros(B), np.zeros(B)
        self.pos_final, self.vel_final = np.zeros(B), np.zeros(B)
        self.count = np.zeros(B)
        self.clearance = np.full(B, np.inf)
        self.on, self.switches, self.on_count = None, np.zeros(B), np.zeros(B)

    def add(
        self, k: int, active: np.ndarray, x: State, cmd: Command, clearance: np.ndarray, last: bool
    ) -> None:
        a = active
        pos = np.linalg.norm(cmd.e_q, axis=-1)
        vel = np.linalg.norm(cmd.e_v, axis=-1)
        tau2 = np.sum(cmd.input.tau**2, -1)
        u2 = cmd.input.f**2 + tau2
        if not last:
            self.u2_l2 += np.where(a, u2 * self.period, 0.0)
            self.tau2_l2 += np.where(a, tau2 * self.period, 0.0)
        self.u2_peak = np.where(a, np.maximum(self.u2_peak, u2), self.u2_peak)
        self.tau2_peak = np.where(a, np.maximum(self.tau2_peak, tau2), self.tau2_peak)
        if k >= self.settle_index:
            self.pos_settled = np.where(a, np.maximum(self.pos_settled, pos), self.pos_settled)
            att = np.linalg.norm(cmd.e_R, axis=-1)
            self.att_settled = np.where(a, np.maximum(self.att_settled, att), self.att_settled)
        self.pos_sq += np.where(a, pos**2, 0.0)
        self.vel_sq += np.where(a, vel**2, 0.0)
        self.pos_max = np.where(a, np.maximum(self.pos_max, pos), self.pos_max)
        self.vel_max = np.where(a, np.maximum(self.vel_max, vel), self.vel_max)
        self.pos_final = np.where(a, pos, self.pos_final)
        self.vel_final = np.where(a, vel, self.vel_final)
        self.count += a
        self.clearance = np.where(a, np.minimum(self.clearance, clearance), self.clearance)
        if cmd.on is not None:
            if self.on is not None:
                self.switches += a & (cmd.on != self.on)
            self.on = cmd.on
            self.on_count += a & cmd.on
        if self.record:
            s = self.series
            for name, value in (
                ("p", x.p),
                ("pdot", x.pdot),
                ("R", x.R),
                ("Omega", x.Omega),
                ("e_q", cmd.e_q),
                ("e_v", cmd.e_v),
                ("f", cmd.input.f),
                ("tau", cmd.input.tau),
            ):
                getattr(s, name)[:, k] = value
            if cmd.on is not None:
                if s.on is None:
                    self.series = s = replace(s, on=np.zeros(s.f.shape, dtype=bool))
                s.on[:, k] = cmd.on

    def metrics(self) -> dict[str, np.ndarray]:
        n = np.maximum(self.count, 1)
        return {
            "u2_l2": self.u2_l2,
            "u2_peak": self.u2_peak,
            "tau2_l2": self.tau2_l2,
            "tau2_peak": self.tau2_peak,
            "pos_rms": np.sqrt(self.pos_sq / n),
            "pos_max": self.pos_max,
            "pos_final": self.pos_final,
            "pos_max_settled": self.pos_settled,
            "att_max_settled": self.att_settled,
            "vel_rms": np.sqrt(self.vel_sq / n),
            "vel_max": self.vel_max,
            "vel_final": self.vel_final,
            "min_clearance": self.clearance,
        } | ({} if self.on is None else {"switches": self.switches, "precond_fraction": self.on_count / n})


def _check(x: State, before: np.ndarray, clearance: np.ndarray, maze: Maze, opts: SimOptions):
    """(status code per run or '', wall distance) after a move from positions ``before``,
    whose wall distance was ``clearance``: finite and bounded, no wall crossed or touched,
    still inside. A move shorter than the distance to the walls cannot cross one."""
    big = np.maximum.reduce([np.abs(x.p).max(-1), np.abs(x.v).max(-1), np.abs(x.Omega).max(-1)])
    finite = np.isfinite(big) & (big < opts.bound) & np.isfinite(x.R).all(axis=(-1, -2))
    p = np.where(finite[:, None], x.p, before)
    distance = maze.wall_distance(p)
    inside = maze.inside(p)
    hit = inside & (distance <= opts.body_radius)
    near = np.linalg.norm(p - before, axis=-1) >= clearance
    if near.any():
        hit |= near & maze.crosses_wall(before, p)
    code = np.where(
        ~finite, Status.DIVERGED, np.where(hit, Status.COLLIDED, np.where(~inside, Status.LEFT_MAZE, ""))
    )
    return code, distance


def _advance(
    plant: Body, period: float, x: State, u: Input, t0: float, opts: SimOptions, active: np.ndarray
) -> State:
    h = period / opts.substeps
    if opts.engine == "batched":
        for _ in range(opts.substeps):
            x = rkmk4_step(plant, x, u, h)
        return x
    y = flatten(x)
    out = y.copy()
    for i in np.flatnonzero(active):
        ui, body = Input(u.f[i : i + 1], u.tau[i : i + 1]), plant.take(i)
        sol = solve_ivp(
            lambda _t, yi: vector_field(body, yi, ui),
            (t0, t0 + period),
            y[i],
            method="DOP853",
            rtol=opts.rtol,
            atol=opts.atol,
        )
        out[i] = sol.y[:, -1]
    return unflatten(out)


def simulate(
    ctrl: Controller,
    curve: IntegralCurve,
    maze: Maze,
    gains: Gains,
    x0: State,
    opts: SimOptions,
    plant: Optional[Body] = None,
    noise: Optional[Noise] = None,
) -> Result:
    """Run the closed loop from x0 (B runs, one per gain set) along the reference ``curve``.

    ``plant``: the body that flies (default the controller's model, ``ctrl.body``);
    ``noise``: what the controller measures. Errors and metrics are the true ones.
    A run that diverges, leaves the maze or hits a wall stops there and is marked; the
    others go on. Runs never interact, so a batch equals its runs done one by one.
    """
    t = control_grid(curve.t_f, opts)
    N, B = len(t) - 1, len(gains)
    refs = _reference_samples(ctrl, curve, t)
    rec = _Recorder(B, N, ctrl.period, opts.record, int(np.ceil(opts.settle_time / ctrl.period - 1e-9)))
    status = np.full(B, Status.OK, dtype=object)
    stop = np.full(B, N)
    active = np.ones(B, dtype=bool)
    x = x0
    plant = plant or ctrl.body
    draws = None if noise is None else noise.draws(N + 1)
    seen = (lambda k, x: x) if noise is None else (lambda k, x: Noise.measured(x, draws[:, k]))
    memory = initial_memory(ctrl, seen(0, x), refs.at(0), gains)
    clearance = _check(x, x.p, np.full(B, np.inf), maze, opts)[1]
    with np.errstate(all="ignore"):
        for k in range(N + 1):
            ref = refs.at(k)
            cmd, memory = control(ctrl, seen(k, x), ref, gains, memory)
            broken = active & ~cmd.finite  # a non-finite command: diverged, before it acts
            if broken.any():
                status[broken], stop[broken] = Status.DIVERGED, max(k - 1, 0)
                active &= ~broken
                safe = cmd.finite
                cmd = replace(
                    cmd,
                    input=Input(
                        np.where(safe, cmd.input.f, 0.0), np.where(safe[:, None], cmd.input.tau, 0.0)
                    ),
                )
            if noise is not None:
                e_q, e_v = tracking_errors(x, ref)
                cmd = replace(cmd, e_q=e_q, e_v=e_v, e_R=attitude_error(x.R, cmd.R_d))
            rec.add(k, active, x, cmd, clearance, last=k == N)
            if k == N:
                break
            x_next = _advance(plant, ctrl.period, x, cmd.input, t[k], opts, active)
            code, clearance = _check(x_next, x.p, clearance, maze, opts)
            newly = active & (code != "")
            status[newly] = code[newly]
            stop[newly] = k
            active &= ~newly
            x = x_next.where(active, x)
            if not active.any():
                break
    message = tuple(
        "reached the end of the reference"
        if s == Status.OK
        else f"{s} between t = {t[i]:.3f} s and {t[i] + ctrl.period:.3f} s"
        for s, i in zip(status, stop)
    )
    return Result(t, gains, tuple(Status(s) for s in status), message, stop, rec.metrics(), rec.series)
