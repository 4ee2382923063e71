"""The closed loop: a sampled-data controller on the rigid body, batched over gain sets.

One control sample is one function (:func:`step`: command, metrics, plant, checks), written
against the array namespace of its inputs. ``engine="jax"`` runs it as one compiled
``jax.lax.scan`` over the samples (rmp.sim.compiled); ``engine="numpy"`` runs the same lines
in a Python loop, the readable reference; both advance the batch in lockstep with RKMK4.
``engine="scipy"`` integrates each run separately with solve_ivp (DOP853) between control
samples, the oracle. All hold the controller's input constant over a control period.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, replace
from typing import NamedTuple, Optional

import numpy as np

from rmp.control.controller import Controller, control, desired_attitude, heading_of, initial_memory
from rmp.control.laws import Gains
from rmp.errors import UserError
from rmp.geometry.arrays import jax_numpy, matvec, tmatvec
from rmp.runtime import content_key
from rmp.sim.dynamics import flatten, unflatten, vector_field
from rmp.sim.result import Result, Series, Status
from rmp.sim.step import (
    CODES,
    Flight,
    MultirotorPlant,
    Noise,
    RotorpyPlant,
    SimOptions,
    metrics,
    rk_advance,
    start,
    step,
)
from rmp.world.body import E3, Body, Input, State
from rmp.world.maze import Maze
from rmp.world.reference import IntegralCurve, Reference, reference_autodiff

ENGINES = ("jax", "numpy", "scipy")
INITIAL_OPTIONS = {
    "attitude": ("identity", "heading", "desired"),
    "velocity": ("zero", "reference"),
    "rates": ("zero", "desired"),
}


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
    engine: str = "numpy",
) -> State:
    """The start q0 = p_d(0) + offset, one copy per gain set (numpy arrays; computed with jax
    arrays, so with automatic derivatives, when ``engine`` is jax).

    attitude: ``identity``, ``heading`` (level, at the heading of R_d at hover: eq.
    desired-orientation at nu = e3) or ``desired`` (R_d of the law at t = 0); velocity: ``zero`` or
    ``reference`` (p'(0) = p_d'(0)); rates: ``zero`` or ``desired`` (Omega_d at t = 0).
    With zero offset and all three ``desired``/``reference`` the run starts on the reference.
    """
    B = len(gains)
    start = curve.position(np.zeros(1))  # p_d(0) and p_d'(0): no higher derivatives needed
    p0 = np.broadcast_to(start[0] + offset, (B, 3)).copy()
    pdot = np.broadcast_to(curve.velocity(np.zeros(1))[0] if velocity == "reference" else np.zeros(3), (B, 3))
    yaw = None
    if attitude == "heading" and ctrl.heading == "yaw":  # level, at the reference's yaw at t = 0
        yaw = heading_of(ctrl, _reference_samples(ctrl, curve, np.zeros(1), "numpy"))
    R0 = np.eye(3) if attitude == "identity" else desired_attitude(E3[None], np.eye(3)[None], yaw=yaw)[0][0]
    x = State(np.broadcast_to(R0, (B, 3, 3)).copy(), p0, tmatvec(R0[None], pdot), np.zeros((B, 3)))
    if attitude != "desired" and rates == "zero":
        return x
    ref0 = _reference_samples(ctrl, curve, np.zeros(1), engine)
    xp = jax_numpy() if engine == "jax" else np
    x, gains, ref = _as(xp, x), _as(xp, gains), _as(xp, ref0.at(0))
    ctrl = _as(xp, ctrl)
    cmd = control(ctrl, x, ref, gains, initial_memory(ctrl, x, ref, gains))[0]
    R = cmd.R_d if attitude == "desired" else x.R
    x = State(R, x.p, tmatvec(R, x.pdot), x.Omega)
    if rates == "desired":
        cmd = control(ctrl, x, ref, gains, initial_memory(ctrl, x, ref, gains))[0]
        x = State(R, x.p, x.v, tmatvec(R, matvec(cmd.R_d, cmd.Omega_d)))
    return State(*(np.asarray(a) for a in (x.R, x.p, x.v, x.Omega)))


def _as(xp, obj):
    """A dataclass of arrays (State, Gains, Reference; a Controller's lambda and inertia) in ``xp``."""
    if xp is np:
        return obj
    if isinstance(obj, Controller):
        law = replace(obj.law, lam=xp.asarray(obj.law.lam, dtype=float))
        return replace(obj, law=law, body=replace(obj.body, inertia=xp.asarray(obj.body.inertia)))
    return type(obj)(
        *(None if a is None else xp.asarray(a) for a in (getattr(obj, f) for f in obj.__dataclass_fields__))
    )


def control_grid(t_f: float, opts: SimOptions) -> np.ndarray:
    """t_k = k T, k = 0..N, N T <= min(t_f, duration)."""
    horizon = t_f if opts.duration is None else min(t_f, opts.duration)
    return np.arange(int(np.floor(horizon / opts.period + 1e-9)) + 1) * opts.period


_SAMPLED: dict = {}  # the last few grids' samples, by content: a sweep's chunks share theirs
_SAMPLING = threading.Lock()  # worker threads wait for the one sampling


def _reference_samples(ctrl: Controller, curve: IntegralCurve, t: np.ndarray, engine: str) -> Reference:
    """The reference on the grid t, with X and DX at p_d where the law needs them; derivatives
    by jets, or by automatic differentiation under the jax engine for a field that does not
    take jets (rmp.world.reference.reference_autodiff). Kept for the next call on the same
    curve, grid and field."""
    field = ctrl.field if ctrl.law.needs_field_at_reference else None
    key = content_key((curve, t, field, engine))
    with _SAMPLING:
        if key not in _SAMPLED:
            refs = curve.samples(t, engine)
            if field is not None:
                refs = refs.with_field(field, autodiff=reference_autodiff(field, engine))
            while len(_SAMPLED) >= 4:
                _SAMPLED.pop(next(iter(_SAMPLED)))
            _SAMPLED[key] = (curve, field, refs)  # alive while kept: a local function's key is its id
        return _SAMPLED[key][2]


def _oracle_advance(flight: Flight, t: np.ndarray):
    """The plant over one control period, each flying run by solve_ivp (DOP853): the oracle."""
    from scipy.integrate import solve_ivp

    def advance(x: State, u: Input, k, active) -> State:
        y = flatten(x)
        out = y.copy()
        for i in np.flatnonzero(active & (k < flight.N)):
            ui, body = Input(u.f[i : i + 1], u.tau[i : i + 1]), flight.plant.take(i)
            sol = solve_ivp(
                lambda _t, yi: vector_field(body, yi, ui),
                (t[k], t[k] + flight.ctrl.period),
                y[i],
                method="DOP853",
                rtol=flight.opts.rtol,
                atol=flight.opts.atol,
            )
            out[i] = sol.y[:, -1]
        return unflatten(out)

    return advance


def _numpy_flight(flight: Flight, x0: State, refs: Reference, draws, t: np.ndarray):
    """(how the runs ended, their series) of the flight as a Python loop over the control samples."""
    advance = rk_advance(flight) if flight.opts.engine == "numpy" else _oracle_advance(flight, t)
    samples = []
    with np.errstate(all="ignore"):  # an overflowing run is marked diverged, not warned about
        carry = start(flight, x0, refs.at(0), None if draws is None else draws[:, 0])
        for k in range(flight.N + 1):
            draw = None if draws is None else draws[:, k]
            carry, sample = step(flight, carry, k, refs.at(k), draw, advance)
            if flight.opts.record:
                samples.append(sample)
            if not carry.active.any():
                break
    series = None
    if flight.opts.record:
        series = [None if s[0] is None else np.stack(s, 1) for s in zip(*samples)]  # field by field
        pad = flight.N + 1 - len(samples)  # after the last run stopped: zeros
        series = [
            None if a is None else np.concatenate([a, np.zeros((a.shape[0], pad) + a.shape[2:], a.dtype)], 1)
            for a in series
        ]
    return carry.ended(), series


class ClosedLoop(NamedTuple):
    """What :func:`simulate` flies (its arguments, by name): the controller, the reference, the
    maze, a batch of gain sets and their starts, the options, and when given the body that
    flies (default the controller's model) and the measurement noise."""

    ctrl: Controller
    curve: IntegralCurve
    maze: Maze
    gains: Gains
    x0: State
    opts: SimOptions
    plant: Optional[Body] = None
    noise: Optional[Noise] = None


class Prepared(NamedTuple):
    """:func:`prepare`'s flight, reference samples, noise draws (or None) and control grid."""

    flight: Flight
    refs: Reference
    draws: Optional[np.ndarray]
    t: np.ndarray


def prepare(
    ctrl: Controller,
    curve: IntegralCurve,
    maze: Maze,
    gains: Gains,
    x0: State,
    opts: SimOptions,
    plant: Optional[Body] = None,
    noise: Optional[Noise] = None,
) -> Prepared:
    """The flight, the reference samples, the noise draws and the control grid of
    :func:`simulate`'s arguments, which every engine (and rmp tune) flies; for
    ``opts.plant`` a MultirotorPlant, the vehicle flies the controller as rmp.sim.multirotor.on_vehicle
    runs it."""
    t = control_grid(curve.t_f, opts)
    N = len(t) - 1
    refs = _reference_samples(ctrl, curve, t, opts.engine)
    if isinstance(opts.plant, MultirotorPlant):
        from rmp.sim.multirotor import check_multirotor, on_vehicle, vehicle_model, vehicle_params

        params = vehicle_params(opts.plant.vehicle, opts.plant.params)
        check_multirotor(opts.engine, params)
        plant = vehicle_model(params, opts.plant.aero, opts.plant.wind)
        ctrl = on_vehicle(ctrl, plant)
    settle = int(np.ceil(opts.settle_time / ctrl.period - 1e-9))
    block = opts.horizon_block if opts.engine == "jax" else 0
    horizon = -(-(N + 1) // block) * block - 1 if block else None
    flight = Flight(ctrl, plant or ctrl.body, maze, opts, gains, N, settle, noise is not None, horizon)
    draws = None if noise is None else noise.draws(N + 1)
    return Prepared(flight, refs, draws, t)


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
    if opts.plant is not None and (plant is not None or noise is not None):
        raise UserError(
            "plant=rotorpy has its own wind and mocap noise (plant.wind, plant.mocap), not rmp perturbations"
            if isinstance(opts.plant, RotorpyPlant)
            else "plant=multirotor has its own wind (plant.wind), not rmp perturbations"
        )
    flight, refs, draws, t = prepare(ctrl, curve, maze, gains, x0, opts, plant, noise)
    if isinstance(opts.plant, RotorpyPlant):
        from rmp.sim.multirotor import flight as rotorpy_flight

        ended, series = rotorpy_flight(flight, x0, refs, opts.plant)
    elif opts.engine == "jax":
        from rmp.sim.compiled import jax_flight

        ended, series = jax_flight(flight, x0, refs, draws)
    else:
        ended, series = _numpy_flight(flight, x0, refs, draws, t)
    status = tuple(CODES[c] for c in np.asarray(ended.status))
    stop = np.asarray(ended.stop)
    cut = opts.duration is not None and opts.duration < curve.t_f
    done = (
        f"reached sim.duration = {opts.duration:g} s (the reference goes on to t_f = {curve.t_f:.3f} s)"
        if cut
        else "reached the end of the reference"
    )
    why = ended.why or ("",) * len(status)  # rotorpy's flights say which check stopped them
    if getattr(ctrl.field, "bounded", False):
        where = f" (the tube of radius {ctrl.field.radius:g} m around the reference, where X is defined)"
        why = tuple(w or (where if s == Status.LEFT_FIELD else "") for s, w in zip(status, why))
    message = tuple(
        done if s == Status.OK else f"{s} between t = {t[i]:.3f} s and {t[i] + ctrl.period:.3f} s{w}"
        for s, i, w in zip(status, stop, why)
    )
    if series is not None:
        series = Series(*(None if a is None else np.asarray(a) for a in series))
    return Result(t, gains, status, message, stop, metrics(ended.metrics), series)
