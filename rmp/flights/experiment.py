"""An experiment built once from a typed, checked config (rmp.config): the maze, the field X,
the reference, the controller, the gains and the options; and its flights. Building checks only
what needs the built world (a start inside the maze, a reference that reaches its end): the
values were checked when the config was composed."""

from __future__ import annotations

import threading
from dataclasses import dataclass, replace
from functools import cached_property
from typing import Optional, Sequence

import numpy as np

from rmp.config.checks import memory
from rmp.config.schema import RmpConfig
from rmp.config.values import canonical_json
from rmp.control.controller import Controller, Saturation
from rmp.control.laws import GAIN_KEYS, REGISTRY, Gains, Law, Switch
from rmp.errors import UserError
from rmp.flights.trajectories import build_trajectory
from rmp.flights.user import user_field
from rmp.geometry.metric import TENSORS
from rmp.sim.engine import ClosedLoop, Perturbation, SimOptions, initial_state, simulate
from rmp.sim.result import Result
from rmp.sim.step import MultirotorPlant, RotorpyPlant, Smoothing
from rmp.world.body import Body, State
from rmp.world.fields import MazeField, SmoothField
from rmp.world.maze import Maze, OpenSpace
from rmp.world.reference import IntegralCurve, integral_curve, reference_autodiff
from rmp.world.trajectory import Trajectory
from rmp.world.tube import REACH_SHARE, TubeField, check_reach, misalignment, reach

FIELD_KEYS = ("v0", "alpha", "s_bar", "l", "gamma", "sigma", "gate_width", "wave_amplitude", "wave_omega")
FIELD_KEYS += ("wave_phase", "saturation", "eps")


def build_maze(cfg: RmpConfig, world: bool = True) -> Maze | OpenSpace:
    """The maze of ``cfg.maze``; as the ``world`` flown in, open space (no walls) for a reference
    of another kind (the maze field still takes its shape from the maze)."""
    if world and cfg.trajectory.kind != "maze":
        return OpenSpace(cfg.sim.bound)
    m = cfg.maze
    return Maze.from_centre_line(
        np.asarray(m.walls, dtype=float),
        m.z_min,
        m.z_max,
        np.asarray(m.centre_line, dtype=float),
        np.asarray(m.boxes, dtype=float),
    )


def build_field(cfg: RmpConfig, name: str, maze: Maze, reference: Optional[Trajectory] = None) -> SmoothField:
    """The field ``cfg.<name>`` (``field`` is X; ``alt_field`` the inexact reference's): the
    maze field, the tube field around ``reference`` (checked against its reach), or a user's
    function named by ``_target_``."""
    node = getattr(cfg, name)
    if "_target_" in node:
        return user_field(node, name, cfg.sim.engine)
    if node["kind"] == "tube":
        keys = ("gain", "speed", "extend")
        radius = node["radius"]
        field = TubeField.around(
            reference,
            0.0 if radius is None else float(radius),
            **{k: float(node[k]) for k in keys},
            shift=tuple(node["shift"]),
        )
        measured = reach(field)
        if radius is None:  # half the reference's reach
            field = replace(field, radius=REACH_SHARE * measured.radius)
        check_reach(field, f"{name}.radius", measured)
        return field
    return MazeField(
        maze=maze,
        **{k: float(node[k]) for k in FIELD_KEYS},
        gates=tuple(map(tuple, np.asarray(node["gates"], dtype=float))),
        offsets=tuple(np.asarray(node["offsets"], dtype=float)),
        saturation_order=int(node["saturation_order"]),
        blend=str(node["blend"]),
    )


def build_reference(
    cfg: RmpConfig, field_name: str, maze: Maze, field: Optional[SmoothField] = None
) -> IntegralCurve | Trajectory:
    """The reference: ``cfg.trajectory``'s (any kind but the maze), or the integral curve of
    ``cfg.<field_name>`` (``field`` if already built) from reference.p0, checked against the maze."""
    if cfg.trajectory.kind != "maze":
        return build_trajectory(cfg)
    r = cfg.reference
    p0, p_end = np.asarray(r.p0, dtype=float), np.asarray(r.p_end, dtype=float)
    for key, point in (("p0", p0), ("p_end", p_end)):
        if not maze.inside(point) or maze.clearance(point) <= 0:
            raise UserError(f"reference.{key} = {point.tolist()} is not inside the maze")
    field = field if field is not None else build_field(cfg, field_name, maze)
    try:
        curve = integral_curve(
            field,
            p0,
            p_end,
            maze.corridors[-1].tangent.tolist() + [0.0],
            r.end_radius,
            r.t_max,
            r.rtol,
            r.atol,
        )
    except UserError as exc:
        raise UserError(f"{field_name}: {exc}") from None
    curve = replace(curve, autodiff=reference_autodiff(field, cfg.sim.engine))
    t = curve.grid(min(0.01, curve.t_f / 100))
    clearance = maze.clearance(curve.position(t))
    if clearance.min() <= 0:
        bad = t[np.argmax(clearance <= 0)]
        raise UserError(f"{field_name}: the reference leaves the maze at t = {bad:.3g} s")
    return curve


def world_field(cfg: RmpConfig, maze, trajectory: Trajectory) -> SmoothField:
    """X for a trajectory (``field``: its tube field, or a field the config names), refused
    with the measured misalignment when the preconditioner would use a field that does not
    fit the reference: the largest angle between p_r' and X(p_r) beyond
    ``controller.max_misalignment``."""
    field = build_field(
        cfg, "field", maze if isinstance(maze, Maze) else build_maze(cfg, world=False), trajectory
    )
    limit = cfg.controller.max_misalignment
    if REGISTRY[cfg.controller.name].preconditioned and limit is not None:
        angle, at = misalignment(field, trajectory)
        if angle > limit:
            raise UserError(
                f"field does not fit the reference: X(p_r) turns {angle:.0f}° from p_r' at t = {at:.3g} s "
                f"(controller.max_misalignment = {limit:g}°); use field=tube (X built from the reference), "
                "or raise controller.max_misalignment to precondition with it anyway"
            )
    return field


def build_controller(cfg: RmpConfig, field: Optional[SmoothField]) -> Controller:
    """The controller of ``cfg.controller`` with ``body``, ``saturation`` and ``sim.control_rate``;
    ``field`` is X, for the preconditioned laws."""
    c = cfg.controller
    spec = REGISTRY[c.name]
    if not spec.preconditioned:
        law = Law(str(c.name))
    else:
        switch = (
            Switch(**{k: float(getattr(c.switch, k)) for k in ("q_on", "q_off", "v_on", "v_off", "ramp")})
            if spec.switched
            else None
        )
        law = Law(str(c.name), str(c.form), c.lam, str(c.tensor), switch, c.rotation or 0.0)
    body = Body(np.asarray(cfg.body.inertia, dtype=float), str(cfg.body.torque_input))
    s = cfg.saturation
    sat = Saturation(s.f_min, s.f_max, s.tau_max)
    return Controller(
        law,
        field if spec.preconditioned else None,
        body,
        sat,
        1.0 / cfg.sim.control_rate,
        str(c.omega_d),
        heading=str(c.heading),
    )


def build_gains(cfg: RmpConfig) -> Gains:
    """The gain set ``cfg.gains``, as a batch of one."""
    return Gains.of(*(float(getattr(cfg.gains, k)) for k in GAIN_KEYS))


def build_sim(cfg: RmpConfig, t_f: float) -> SimOptions:
    """``cfg.sim`` as SimOptions; the control period must lie in (0, t_f], the plant steps of a
    flight within ``sim.max_plant_steps``."""
    s = cfg.sim
    rate, substeps = s.control_rate, s.substeps
    if 1.0 / rate > t_f:
        raise UserError(f"sim.control_rate must give a control period <= t_f = {t_f:.4g} s; got {rate:g} Hz")
    steps, limit = t_f * rate * substeps, s.max_plant_steps
    if np.isfinite(steps) and steps > limit:  # t_f is inf where the reference is not built yet
        raise UserError(
            f"sim.substeps = {substeps:g} at {rate:g} Hz makes {steps:.3g} plant steps per flight, at least "
            f"{steps * 4e-7 / 60:.3g} min at the jax engine's 0.4 µs per step (benchmarks/bench_engine.py); "
            f"sim.max_plant_steps is {limit:g}: raise it to go ahead"
        )
    p = cfg.plant
    plant = None
    if p.kind == "rotorpy":
        mocap = None if p.mocap is None else tuple(map(float, p.mocap))
        plant = RotorpyPlant(
            *vehicle_of(cfg),
            bool(p.aero),
            tuple(map(float, p.wind)),
            mocap,
            p.seed,
            p.wall,
            p.rtol,
            p.atol,
            None if p.peer is None else str(p.peer),
        )
    elif p.kind == "multirotor":
        plant = MultirotorPlant(*vehicle_of(cfg), bool(p.aero), tuple(map(float, p.wind)))
    return SimOptions(
        period=1.0 / rate,
        substeps=substeps,
        engine=str(s.engine),
        duration=s.duration,
        bound=s.bound,
        body_radius=s.body_radius,
        rtol=s.rtol,
        atol=s.atol,
        plant=plant,
        horizon_block=s.horizon_block,
    )


def vehicle_of(cfg: RmpConfig) -> tuple[str, tuple]:
    """(``vehicle.name``, its ``vehicle.params`` as sorted (key, value) pairs): what
    rmp.sim.multirotor.vehicle_params takes."""
    return str(cfg.vehicle.name), tuple(sorted((k, float(v)) for k, v in cfg.vehicle.params.items()))


def check_memory(cfg: RmpConfig, key: str, value: float, floats: float) -> None:
    """Refuse work that would hold more than ``sim.max_memory_gb`` of float64 values, naming
    the key (and its ``value``) that makes it large and the estimate."""
    memory(cfg.sim.max_memory_gb, key, value, floats)


def _world(cfg: RmpConfig, reference: bool = True):
    """(the world flown in, X, the reference) of ``cfg``: a trajectory's always, the maze's
    integral curve only when ``reference`` (else None)."""
    maze = build_maze(cfg)
    if cfg.trajectory.kind != "maze":
        curve = build_trajectory(cfg)
        return maze, world_field(cfg, maze, curve), curve
    field = build_field(cfg, "field", maze)
    name = str(cfg.experiment.reference_field)
    curve = build_reference(cfg, name, maze, field if name == "field" else None) if reference else None
    return maze, field, curve


def check(cfg: RmpConfig, reference: bool = True, t_f: Optional[float] = None) -> Optional[IntegralCurve]:
    """Raise the UserError a flight of ``cfg`` would raise, without flying it: the maze, X, the
    controller, the reference (only when asked, else with its known ``t_f``) and the
    simulation options are built; the reference (None when not asked)."""
    _, field, curve = _world(cfg, reference)
    build_controller(cfg, field)
    build_sim(cfg, curve.t_f if curve is not None else np.inf if t_f is None else t_f)
    return curve


@dataclass(frozen=True)
class Experiment:
    """One experiment of a config, built once: the maze, the field X (the metric's), the field
    the reference follows (X itself for the exact experiment), the reference, the controller
    (its law with X), the configured gains."""

    cfg: RmpConfig
    maze: Maze
    field: SmoothField
    curve: IntegralCurve
    controller: Controller
    gains: Gains

    @classmethod
    def build(cls, cfg: RmpConfig, shared: Optional["Experiment"] = None) -> "Experiment":
        """Build what ``cfg`` flies; ``shared``: an experiment of the same maze, fields and
        reference settings, whose maze, X and references are reused."""
        name = str(cfg.experiment.reference_field)
        if shared is not None:
            own = name == shared.cfg.experiment.reference_field or cfg.trajectory.kind != "maze"
            maze, field, curve = shared.maze, shared.field, shared.curve if own else shared.curves[name]
        else:
            maze, field, curve = _world(cfg)
        return cls(cfg, maze, field, curve, build_controller(cfg, field), build_gains(cfg))

    @classmethod
    def cached(cls, cfg: RmpConfig) -> "Experiment":
        """:meth:`build`, once per process for each of the last few configs (by content): a
        worker flies many chunks of one config, and the reference is the dearest part."""
        key = canonical_json(cfg)
        with _BUILDING:  # worker threads wait for the one building
            if key not in _BUILT:
                while len(_BUILT) >= 4:
                    _BUILT.pop(next(iter(_BUILT)))
                _BUILT[key] = cls.build(cfg)
            return _BUILT[key]

    @cached_property
    def curves(self) -> dict[str, IntegralCurve | Trajectory]:
        """Both references, ``field``'s and ``alt_field``'s (this experiment's among them); the
        one reference of a trajectory, as ``field``'s."""
        if isinstance(self.curve, Trajectory):
            return {"field": self.curve}
        own = str(self.cfg.experiment.reference_field)

        def curve(name: str) -> IntegralCurve:
            if name == own:
                return self.curve
            return build_reference(self.cfg, name, self.maze, self.field if name == "field" else None)

        return {name: curve(name) for name in ("field", "alt_field")}

    def flown_controller(self, ctrl: Optional[Controller] = None) -> Controller:
        """``ctrl`` (default the experiment's) as it flies its plant: on a multirotor with the
        vehicle's gravity and thrust limits (rmp.sim.multirotor.on_vehicle)."""
        ctrl = ctrl or self.controller
        if self.cfg.plant.kind == "ideal":
            return ctrl
        from rmp.sim.multirotor import on_vehicle, vehicle_model, vehicle_params

        return on_vehicle(ctrl, vehicle_model(vehicle_params(*vehicle_of(self.cfg))))

    def start(
        self, gains: Gains, extra: Optional[np.ndarray] = None, ctrl: Optional[Controller] = None
    ) -> State:
        """q0 = p0 + experiment.initial.offset (+ ``extra``, (B, 3), per run) with the attitude,
        velocity and rates options."""
        initial = self.cfg.experiment.initial
        ctrl = self.flown_controller(ctrl)  # R_d of a start under gravity (attitude=desired)
        offset = np.asarray(initial.offset, dtype=float) + (0.0 if extra is None else extra)
        options = {k: str(getattr(initial, k)) for k in ("attitude", "velocity", "rates")}
        # a tube field's start in numpy: its complex steps are exact, and jax's op-by-op
        # derivatives of its nearest-point search take seconds (rmp study tasks builds hundreds)
        engine = "numpy" if isinstance(ctrl.field, TubeField) else str(self.cfg.sim.engine)
        x0 = initial_state(ctrl, self.curve, gains, offset, **options, engine=engine)
        outside = ~self.maze.inside(x0.p) | (self.maze.clearance(x0.p) <= 0)
        if outside.any():
            raise UserError(
                f"experiment.initial.offset puts q0 = {x0.p[np.argmax(outside)].tolist()} outside the maze"
            )
        field = ctrl.field
        if getattr(field, "bounded", False) and not (inside := field.inside(x0.p)).all():
            raise UserError(
                f"experiment.initial.offset puts q0 = {x0.p[np.argmin(inside)].tolist()} outside the tube of "
                f"field.radius = {field.radius:g} m around the reference, where X is not defined: lower "
                "the offset or widen the tube"
            )
        return x0

    def setup(
        self,
        gains: Optional[np.ndarray] = None,
        settle_time: Optional[float] = None,
        record: Optional[bool] = None,
        lam: Optional[np.ndarray] = None,
        perturbation: Optional[Perturbation] = None,
        smooth: Optional[Smoothing] = None,
        tensor: Optional[Sequence[str]] = None,
    ) -> ClosedLoop:
        """The arguments of rmp.sim.engine.simulate (and prepare): the controller for a batch of
        gain sets (rows kR, kq, kv, kOmega; None: the configured gains) and, when given, one
        lambda, one form of T (``tensor``: exact or as_printed) and one perturbation (start,
        plant, noise) per run. Time series are kept when
        ``record`` (default: only for the configured gains, a batch of one); the settled errors
        are taken from ``settle_time`` on (default: the success test's,
        sweep.success.settle_time, so that pos_max_settled means the same in every table);
        ``smooth``: also accumulate rmp tune's soft extremes."""
        batch = self.gains if gains is None else Gains.of(*np.asarray(gains, dtype=float).T)
        if gains is not None and (np.asarray(gains) < 0).any():
            raise UserError("gains must be >= 0")
        ctrl = self.controller
        if lam is not None:
            lam = np.broadcast_to(np.asarray(lam, dtype=float), (len(batch),))
            if not ctrl.law.spec.preconditioned or (lam < 0).any():
                raise UserError("controller.lam must be >= 0, for the preconditioned or hybrid law")
            ctrl = replace(ctrl, law=replace(ctrl.law, lam=lam))
        if tensor is not None:
            if len(tensor) != len(batch) or set(tensor) - set(TENSORS):
                allowed = ", ".join(TENSORS)
                raise UserError(f"tensor: one of {allowed} per run ({len(batch)}); got {list(tensor)}")
            ctrl = replace(ctrl, law=replace(ctrl.law, tensor=np.asarray(tensor) == "as_printed"))
        settle = self.cfg.sweep.success.settle_time if settle_time is None else settle_time
        opts = replace(
            build_sim(self.cfg, self.curve.t_f),
            record=gains is None if record is None else record,
            settle_time=settle,
            smooth=smooth,
        )
        floats = len(batch) * (self.curve.t_f / opts.period + 1) * (28 if opts.record else 1)
        check_memory(self.cfg, "sim.control_rate", self.cfg.sim.control_rate, floats)
        x0 = self.start(batch, None if perturbation is None else perturbation.offset, ctrl)
        if perturbation is None:
            return ClosedLoop(ctrl, self.curve, self.maze, batch, x0, opts)
        return ClosedLoop(
            ctrl, self.curve, self.maze, batch, x0, opts, perturbation.plant(ctrl.body), perturbation.noise
        )

    def fly(self, gains: Optional[np.ndarray] = None, **options) -> Result:
        """The controller flown for a batch of gain sets (None: the configured ones): :meth:`setup`'s
        arguments."""
        return simulate(*self.setup(gains, **options))


_BUILT: dict[bytes, Experiment] = {}
_BUILDING = threading.Lock()


def fly(cfg: RmpConfig, gains: Optional[np.ndarray] = None, **options) -> Result:
    """``cfg``'s experiment built and flown: Experiment.build(cfg).fly(gains, **options)."""
    return Experiment.build(cfg).fly(gains, **options)


def fly_recorded(cfg: RmpConfig, gains: Optional[list] = None) -> Result:
    """:func:`fly`, recorded: the picklable entry point for workers."""
    return fly(cfg, None if gains is None else np.asarray(gains), record=True)
