"""rmp's laws on rotorpy's multirotor (docs/vehicle.md): the controller, the reference and the
maze as rotorpy objects, and a flight through ``rotorpy.simulate`` as rmp's flights end.

The law is the paper's, for its model body (unit mass, inertia J, gravity removed by feedback,
Section IV-B). On a vehicle of mass m and inertia J_v the commands are mapped so that the
vehicle's accelerations are the model's: the thrust m f, with f = (nu + g e3) . R e3, and the
moment J_v alpha + Omega x J_v Omega, alpha the model's angular acceleration under its input.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, replace
from functools import lru_cache
from types import MappingProxyType
from typing import Mapping, Optional

import numpy as np

from rmp.control.controller import Command, Controller, Saturation, attitude_error, control, initial_memory
from rmp.control.laws import Gains, tracking_errors
from rmp.errors import UserError, one_line
from rmp.sim.dynamics import rotor_command
from rmp.sim.result import Series
from rmp.sim.step import Ended, Flight, RotorpyPlant, accumulate, metrics_start
from rmp.world.body import E3, Body, Input, State, Vehicle
from rmp.world.maze import Maze
from rmp.world.reference import Reference

GRAVITY = 9.81  # rotorpy's g [m/s^2]
VEHICLES = ("hummingbird", "crazyflie")
OPEN = 1.0  # [m] of the World's bounds beyond the corridors in x and y (maze_world)
HEADING = -np.pi / 2  # the yaw of rmp's R_d at hover: b1 = e1 x e3 / |e1 x e3| = -e2


ROTORPY_MODULES = (
    "simulate",
    "vehicles.crazyflie_params",
    "vehicles.hummingbird_params",
    "world",
    "controllers.quadrotor_control",
)
VEHICLE_KEYS = tuple(  # what rmp reads of a vehicle's quad_params
    "mass Ixx Iyy Izz Ixy Ixz Iyz num_rotors rotor_pos rotor_directions k_eta k_m tau_m rotor_speed_min "
    "rotor_speed_max".split()
)


def rotorpy():
    """The rotorpy package, or the one-line error that says how to install it: also for an
    incomplete installation (a module rmp uses missing, or raising as it imports)."""
    import importlib

    try:
        package = importlib.import_module("rotorpy")
        for name in ROTORPY_MODULES:
            importlib.import_module(f"rotorpy.{name}")
    except Exception as exc:  # noqa: BLE001 - not there, or broken: either way the same remedy
        absent = isinstance(exc, ModuleNotFoundError) and exc.name == "rotorpy"
        found = (
            ""
            if absent
            else f" (the installed one is incomplete: {type(exc).__name__}: {one_line(exc)[:160]})"
        )
        raise UserError(f"plant=rotorpy needs rotorpy{found}: pip install 'rmp[rotorpy]'") from None
    return package


def _installed_params(name: str) -> Mapping:
    """rotorpy's quad_params of vehicle ``name``, refused with the install hint when they lack a
    key rmp reads."""
    import importlib

    base = getattr(importlib.import_module(f"rotorpy.vehicles.{name}_params"), "quad_params", None)
    missing = [k for k in VEHICLE_KEYS if not isinstance(base, Mapping) or k not in base]
    if missing:
        raise UserError(
            f"plant=rotorpy needs rotorpy (the installed one's {name} parameters lack "
            f"{', '.join(missing[:5])}): pip install 'rmp[rotorpy]'"
        )
    return base


PHYSICAL = {  # key: (low, high) of a vehicle's parameters, SI units (docs/vehicle.md says why)
    "mass": (1e-3, 1e3),
    **dict.fromkeys(("Ixx", "Iyy", "Izz"), (1e-9, 1e3)),
    "rotor_radius": (0.0, 10.0),
    **dict.fromkeys(("c_Dx", "c_Dy", "c_Dz", "k_d", "k_z", "k_h", "k_flap"), (0.0, 10.0)),
    **dict.fromkeys(("k_eta", "k_m"), (0.0, 1.0)),
    "tau_m": (1e-4, 10.0),
    **dict.fromkeys(("rotor_speed_min", "rotor_speed_max", "motor_noise_std"), (0.0, 1e5)),
    **dict.fromkeys(("k_w", "k_v", "kp_att", "kd_att"), (0.0, 1e6)),
}
POSITIVE = ("rotor_radius", "k_eta", "k_m", "rotor_speed_max")  # of those, the ones that must be > 0


@lru_cache(maxsize=64)
def vehicle_params(name: str, params: tuple = ()) -> Mapping:
    """rotorpy's parameter set ``name`` (one of VEHICLES) with the (key, value) pairs ``params``
    over its numbers, each within PHYSICAL; the inertia must be diagonal (rmp's body model).
    Built and checked once per process and configuration (read-only: every flight of it shares
    the one mapping)."""
    rotorpy()
    base = _installed_params(name)
    out = dict(base)
    numbers = sorted(k for k, v in base.items() if isinstance(v, (int, float)) and k != "num_rotors")
    for key, value in params:
        if key not in numbers:
            raise UserError(
                f"vehicle.params.{key} is not a parameter of {name}; allowed: {', '.join(numbers)}"
            )
        out[key] = float(value)
    if any(out[k] != 0 for k in ("Ixy", "Ixz", "Iyz")):
        raise UserError(
            "vehicle.params: Ixy, Ixz and Iyz must be 0 (rmp's body model has a diagonal inertia)"
        )
    for key, (low, high) in PHYSICAL.items():
        value = out.get(key, high)
        if not low <= value <= high or key in POSITIVE and not value > 0:
            kind = "in (0" if key in POSITIVE else f"in [{low:g}"
            raise UserError(
                f"vehicle.params.{key} must be {kind}, {high:g}] (docs/vehicle.md: physical ranges); "
                f"got {value:g}"
            )
    if not out["rotor_speed_min"] < out["rotor_speed_max"]:
        raise UserError(
            f"vehicle.params.rotor_speed_min must lie in [0, rotor_speed_max = {out['rotor_speed_max']:g}); "
            f"got {out['rotor_speed_min']:g}"
        )
    return MappingProxyType(out)


def inertia(params: Mapping) -> np.ndarray:
    """diag(J_v) (3,) of a vehicle."""
    return np.array([params["Ixx"], params["Iyy"], params["Izz"]], dtype=float)


def thrust_limits(vehicle: Vehicle, model: Saturation) -> Saturation:
    """The vehicle's thrust per unit mass between its rotors' speed limits, n k_eta w^2 / m; the
    model's torque limit."""
    n, k, m = len(vehicle.rotor_pos), vehicle.k_eta, vehicle.mass
    return Saturation(n * k * vehicle.speed_min**2 / m, n * k * vehicle.speed_max**2 / m, model.tau_max)


def on_vehicle(ctrl: Controller, vehicle: Vehicle) -> Controller:
    """The controller as it runs on the vehicle: its gravity fed back, its rotors' thrust limits."""
    return replace(ctrl, gravity=vehicle.gravity, saturation=thrust_limits(vehicle, ctrl.saturation))


def check_multirotor(engine: str, params: Mapping) -> None:
    """What plant=multirotor cannot fly, in one line: the scipy engine, rotorpy's motor noise."""
    if engine == "scipy":
        raise UserError("plant=multirotor flies on sim.engine=jax or numpy; its oracle is plant=rotorpy")
    if params.get("motor_noise_std", 0.0) != 0:
        raise UserError(
            "vehicle.params.motor_noise_std must be 0 with plant=multirotor (rmp's vehicle has no "
            f"motor noise; plant=rotorpy has); got {params['motor_noise_std']:g}"
        )


def vehicle_model(params: Mapping, aero: bool = True, wind=(0.0, 0.0, 0.0)) -> Vehicle:
    """rotorpy's parameter dict ``params`` as rmp's Vehicle, its aerodynamics on or off, in a
    constant ``wind`` [m/s] (world frame)."""
    if params["num_rotors"] != 4:
        raise UserError(f"vehicle: rmp allocates thrust and moment to 4 rotors; got {params['num_rotors']}")
    return Vehicle(
        float(params["mass"]),
        inertia(params),
        np.array([params["rotor_pos"][k] for k in params["rotor_pos"]], dtype=float),
        np.asarray(params["rotor_directions"], dtype=float),
        *(float(params[k]) for k in ("k_eta", "k_m", "tau_m", "rotor_speed_min", "rotor_speed_max")),
        bool(aero),
        np.array([params.get(k, 0.0) for k in ("c_Dx", "c_Dy", "c_Dz")], dtype=float),
        *(float(params.get(k, 0.0)) for k in ("k_d", "k_z", "k_h", "k_flap")),
        np.asarray(wind, dtype=float),
        GRAVITY,
    )


def quaternion(R: np.ndarray) -> np.ndarray:
    """rotorpy's [i, j, k, w] of rotation matrices R (..., 3, 3)."""
    from scipy.spatial.transform import Rotation

    return Rotation.from_matrix(R).as_quat()


def rotation(q: np.ndarray) -> np.ndarray:
    """Rotation matrices of rotorpy's quaternions [i, j, k, w]."""
    from scipy.spatial.transform import Rotation

    return Rotation.from_quat(q).as_matrix()


def state_of(state: dict) -> State:
    """rotorpy's state dict (x, v world, q, w body) as rmp's State, a batch of one."""
    R = rotation(np.asarray(state["q"], dtype=float))[None]
    v = np.asarray(state["v"], dtype=float)[None]
    return State(
        R,
        np.asarray(state["x"], dtype=float)[None],
        np.einsum("bji,bj->bi", R, v),
        np.asarray(state["w"], dtype=float)[None],
    )


def reference_of(flat: dict) -> Reference:
    """rotorpy's flat outputs (x ... x_ddddot, yaw, yaw_dot, yaw_ddot) as one reference sample."""
    keys = ("x", "x_dot", "x_ddot", "x_dddot", "x_ddddot")
    yaw = np.array([float(np.asarray(flat.get(k, 0.0))) for k in ("yaw", "yaw_dot", "yaw_ddot")])
    return Reference(np.zeros(()), *(np.asarray(flat[k], dtype=float) for k in keys), yaw=yaw)


class RmpController:
    """An rmp law as a rotorpy controller: ``update(t, state, flat_output)`` returns the command
    dict of ``Multirotor(..., control_abstraction='cmd_ctbm')`` (cmd_thrust [N], cmd_moment
    [N m]; the rotor thrusts they allocate and the speeds within the rotors' limits, cmd_q,
    cmd_w and cmd_acc for rotorpy's plots). ``ctrl`` and ``gains`` are rmp's, for its model
    body; ``params`` the vehicle's (rotorpy's quad_params). ``commands``: every sample's rmp
    Command, its input the vehicle's."""

    def __init__(self, ctrl: Controller, gains: Gains, params: Mapping):
        self.vehicle = vehicle_model(params)
        self.ctrl = on_vehicle(ctrl, self.vehicle)
        self.gains, self.memory, self.commands = gains.take([0]), None, []

    def update(self, t, state: dict, flat_output: dict) -> dict:
        x, ref = state_of(state), reference_of(flat_output)
        if self.ctrl.law.needs_field_at_reference:
            X, DX = self.ctrl.field.with_jacobian(ref.p[None])
            ref = replace(ref, X_d=X[0], DX_d=DX[0])
        with np.errstate(all="ignore"):
            if self.memory is None:
                self.memory = initial_memory(self.ctrl, x, ref, self.gains)
            cmd, self.memory = control(self.ctrl, x, ref, self.gains, self.memory)
            ok = bool(cmd.finite[0])
            u = self.vehicle.command(self.ctrl.body, x.Omega, cmd.input)
            u = u if ok else Input(np.zeros(1), np.zeros((1, 3)))
        self.commands.append(replace(cmd, input=u))
        return {
            "cmd_thrust": float(u.f[0]),
            "cmd_moment": u.tau[0],
            "cmd_motor_thrusts": self.vehicle.to_rotors @ np.concatenate([u.f, u.tau[0]]),
            "cmd_motor_speeds": rotor_command(self.vehicle, u)[0],
            "cmd_q": quaternion(cmd.R_d[0]) if ok else np.array([0.0, 0.0, 0.0, 1.0]),
            "cmd_w": cmd.Omega_d[0] if ok else np.zeros(3),
            "cmd_acc": cmd.nu[0] + GRAVITY * np.array([0.0, 0.0, 1.0]) if ok else np.zeros(3),
        }


class PeerController:
    """rotorpy's SE3Control (Lee et al.) recorded as rmp Commands, for the peer baseline: its own
    gains, or with ``gains`` matched to rmp's for its model ``body`` of inertia J: kp_pos = k_q,
    kd_pos = k_v, kp_att = k_R / J, kd_att = k_Omega / J, whatever body.torque_input (rmp's
    attitude loop gives the model the angular acceleration -J^-1 (k_R e_R + k_Omega e_Omega),
    which the vehicle reproduces) (docs/vehicle.md)."""

    def __init__(self, params: Mapping, gains: Optional[Gains] = None, body: Optional[Body] = None):
        rotorpy()
        from rotorpy.controllers.quadrotor_control import SE3Control

        self.se3, self.commands = SE3Control(params), []
        if gains is not None:
            J = np.asarray(body.inertia, dtype=float)
            self.se3.kp_pos, self.se3.kd_pos = np.full(3, gains.kq[0]), np.full(3, gains.kv[0])
            self.se3.kp_att, self.se3.kd_att = gains.kR[0] / J, gains.kOmega[0] / J

    def update(self, t, state: dict, flat_output: dict) -> dict:
        with np.errstate(all="ignore"):
            out = self.se3.update(t, state, flat_output)
        x, ref = state_of(state), reference_of(flat_output)
        e_q, e_v = tracking_errors(x, ref)
        f, M = np.array([out["cmd_thrust"]], dtype=float), np.asarray(out["cmd_moment"], dtype=float)[None]
        finite = np.isfinite(f).all() and np.isfinite(M).all() and np.isfinite(out["cmd_q"]).all()
        R_d = rotation(out["cmd_q"])[None] if finite else x.R
        nu = np.asarray(out["cmd_acc"], dtype=float)[None] - GRAVITY * E3
        zero = np.zeros((1, 3))
        e_R = attitude_error(x.R, R_d)
        cmd = Command(
            Input(f, M),
            nu,
            e_q,
            e_v,
            R_d,
            np.asarray(out["cmd_w"])[None],
            zero,
            e_R,
            zero,
            None,
            np.array([finite]),
        )
        self.commands.append(cmd)
        return out


class ReferenceTrajectory:
    """An rmp reference as a rotorpy trajectory: ``update(t)`` gives the flat outputs of the
    samples ``refs`` at t = k ``period``, held (derivatives 0) after the last; the yaw is the
    reference's, or ``heading`` where it has none: by default HEADING, the one of the paper's
    desired attitude at hover (rotorpy's SE3Control reads it; rmp's laws with
    controller.heading=yaw read the yaw, and 0 where the reference has none)."""

    def __init__(self, refs: Reference, period: float, heading: float = HEADING):
        self.refs, self.period, self.heading = refs, float(period), float(heading)

    def update(self, t: float) -> dict:
        n = len(self.refs.t)
        k = int(round(min(t, (n - 1) * self.period) / self.period))
        if t < (n - 1) * self.period and abs(k * self.period - t) > 1e-9 * max(1.0, t):
            raise ValueError(f"the reference is sampled every {self.period:g} s; t = {t!r} is not on it")
        held = t > (n - 0.5) * self.period  # rotorpy's time is a running sum: t_N may land an ulp past N T
        values = [self.refs.p[k]] + [
            np.zeros(3) if held else a[k] for a in (self.refs.v, self.refs.a, self.refs.jerk, self.refs.snap)
        ]
        keys = ("x", "x_dot", "x_ddot", "x_dddot", "x_ddddot")
        if self.refs.yaw is None:
            return dict(zip(keys, values)) | {"yaw": self.heading, "yaw_dot": 0.0}
        yaw = self.refs.yaw[k] * (1.0, 0.0 if held else 1.0, 0.0 if held else 1.0)
        return dict(zip(keys, values)) | dict(zip(("yaw", "yaw_dot", "yaw_ddot"), map(float, yaw)))


def maze_world(maze: Maze, wall: float = 0.005):
    """The maze as a rotorpy World: every wall an axis-aligned block of half-thickness ``wall``
    from floor to ceiling; the bounds are the floor and the ceiling, and OPEN metres beyond the
    corridors in x and y (rotorpy counts a point outside its bounds as a collision, and the
    maze's entrance and exit are open: rmp's own test calls leaving through them left_maze)."""
    rotorpy()
    from rotorpy.world import World

    if not maze.corridors:  # open space: only its bounds
        return World({"bounds": {"extents": [-maze.bound, maze.bound] * 3}, "blocks": []})
    boxes = np.array([c.box for c in maze.corridors])
    bounds = [
        boxes[:, 0].min() - OPEN,
        boxes[:, 1].max() + OPEN,
        boxes[:, 2].min() - OPEN,
        boxes[:, 3].max() + OPEN,
        maze.z_min,
        maze.z_max,
    ]
    blocks = []
    for i, (x0, y0, x1, y1) in enumerate(maze.walls):
        if x0 != x1 and y0 != y1:
            raise UserError(f"maze.walls[{i}] is not axis-aligned: rotorpy's blocks are axis-aligned boxes")
        extents = [min(x0, x1) - wall, max(x0, x1) + wall, min(y0, y1) - wall, max(y0, y1) + wall]
        blocks.append(
            {"extents": [float(e) for e in extents] + [maze.z_min, maze.z_max], "color": [0.5, 0.5, 0.5]}
        )
    return World({"bounds": {"extents": [float(b) for b in bounds]}, "blocks": blocks})


class Exit(enum.Enum):
    """Why rmp stopped a rotorpy flight (rotorpy's own statuses are its ExitStatus)."""

    DIVERGED = "rmp: a non-finite command, or |p|, |v| or |Omega| beyond sim.bound"
    COLLIDED = "rmp: crossed or touched a wall of the maze"
    LEFT_MAZE = "rmp: left the maze"
    LEFT_FIELD = "rmp: left the tube around the reference, where the field X is defined"


def _maze_exit(flight: Flight, controller: RmpController):
    """rotorpy's ``terminate``: rmp's own stop tests (rmp.sim.step) on each new state."""
    last = {}

    def terminate(_t, state: dict):
        p = np.asarray(state["x"], dtype=float)[None]
        before = last.get("p", p)
        last["p"] = p
        big = max(np.abs(p).max(), np.abs(state["v"]).max(), np.abs(state["w"]).max())
        if not controller.commands[-1].finite[0] or not np.isfinite(big) or big >= flight.opts.bound:
            return Exit.DIVERGED
        step = np.linalg.norm(p - before)
        if (flight.maze.wall_distance(p)[0] <= flight.opts.body_radius) or (
            step > 0 and flight.maze.crosses_wall(before, p)[0]
        ):
            return Exit.COLLIDED
        if not flight.maze.inside(p)[0]:
            return Exit.LEFT_MAZE
        # the run's own lambda: the tube binds where X is used (lambda > 0)
        ctrl = getattr(controller, "ctrl", flight.ctrl)
        used = getattr(ctrl.field, "bounded", False) and bool(np.all(np.asarray(ctrl.law.lam) > 0))
        return Exit.LEFT_FIELD if used and not ctrl.field.inside(p)[0] else None

    return terminate


def _code(status) -> int:
    """rmp's status code (rmp.sim.step.CODES) of a rotorpy or rmp exit."""
    name = getattr(status, "name", "")
    return {"TIMEOUT": 0, "COLLISION": 2, "COLLIDED": 2, "LEFT_MAZE": 3, "LEFT_FIELD": 4}.get(name, 1)


def rotorpy_start(x0: State, i: int, params: Mapping) -> dict:
    """Run i's start x0 as rotorpy's state dict, the rotors at hover speed."""
    R = x0.R[i]
    return {
        "x": np.array(x0.p[i]),
        "v": R @ x0.v[i],
        "q": quaternion(R),
        "w": np.array(x0.Omega[i]),
        "wind": np.zeros(3),
        "rotor_speeds": np.full(params["num_rotors"], vehicle_model(params).hover_speed),
    }


class Unread:
    """A rotorpy sensor whose readings nothing uses (the IMU; the motion capture when the
    controller sees the true state): it reads nothing (reading them takes 1.11-1.45x as long,
    benchmarks/bench_rotorpy.py)."""

    with_artifacts = False

    def measurement(self, *_args, **_kwargs) -> dict:
        return {}


@dataclass(frozen=True)
class VehicleRun:
    """One run flown by rotorpy.simulate: rmp's status code and, when it stopped, which check
    stopped it; the last sample counted; the metrics' accumulator; the samples, one
    rmp.sim.result.Series per control step."""

    code: int
    why: str
    stop: int
    metrics: dict
    samples: list


def _mocap_params(plant: RotorpyPlant) -> dict:
    """rotorpy's MotionCapture parameters: the plant's noise densities, no artifacts."""
    keys = ("pos_noise_density", "vel_noise_density", "att_noise_density", "rate_noise_density")
    found = {k: d * np.ones(3) for k, d in zip(keys, plant.mocap or (0.0,) * 4)}
    artifacts = ("vel_artifact_max", "vel_artifact_prob", "rate_artifact_max", "rate_artifact_prob")
    return found | dict.fromkeys(artifacts, 0.0)


def _one(flight: Flight, refs: Reference, x0: State, i: int, plant: RotorpyPlant) -> VehicleRun:
    """Run i through rotorpy.simulate."""
    rotorpy()
    from rotorpy.estimators.nullestimator import NullEstimator
    from rotorpy.sensors.external_mocap import MotionCapture
    from rotorpy.simulate import simulate
    from rotorpy.vehicles.multirotor import Multirotor
    from rotorpy.wind.default_winds import ConstantWind

    params = vehicle_params(plant.vehicle, plant.params)
    law = flight.ctrl.law.take(i)
    if plant.peer is None:
        controller = RmpController(replace(flight.ctrl, law=law), flight.gains.take([i]), params)
    else:
        matched = flight.gains.take([i]) if plant.peer == "matched" else None
        controller = PeerController(params, matched, flight.ctrl.body)
    start = rotorpy_start(x0, i, params)
    vehicle = Multirotor(
        params,
        start,
        control_abstraction="cmd_ctbm",
        aero=plant.aero,
        integrator_kwargs={"method": "RK45", "rtol": plant.rtol, "atol": plant.atol},
    )
    rate = 1.0 / flight.ctrl.period
    np.random.seed(plant.seed)  # rotorpy draws from numpy's global stream: every run sees the same noise
    out = simulate(
        maze_world(flight.maze, plant.wall),
        start,
        vehicle,
        controller,
        ReferenceTrajectory(refs, flight.ctrl.period, HEADING if flight.ctrl.heading == "paper" else 0.0),
        ConstantWind(*plant.wind),
        Unread(),  # rmp reads no IMU
        MotionCapture(rate, _mocap_params(plant)) if plant.mocap is not None else Unread(),
        NullEstimator(),
        (flight.N - 0.5) * flight.ctrl.period,
        flight.ctrl.period,
        max(flight.opts.body_radius, 1e-12),  # rotorpy collides at distance < margin: 0 would see no block
        plant.mocap is not None,
        terminate=_maze_exit(flight, controller),
    )
    state, exit_status = out[1], out[8]
    K = len(out[0]) - 1  # the last state: the one that stopped the run, or N
    code = _code(exit_status)
    last = K if code == 0 else max(K - 1, 0)
    counted = code == 0 or K > 0  # stopped at the start itself: sample 0 recorded, not counted
    R, p = rotation(state["q"]), state["x"]
    v = np.einsum("kji,kj->ki", R, state["v"])  # body-frame velocities, as rmp's State holds them
    clearance = flight.maze.wall_distance(p)
    acc = metrics_start(np, 1, law.spec.switched, flight.opts.smooth is not None)
    acc["clearance"] = clearance[:1]
    samples = []
    for k in range(last + 1):
        x = State(*(a[k : k + 1] for a in (R, p, v, state["w"])))
        cmd = _true_errors(controller.commands[k], x, refs.at(k))
        acc = accumulate(flight, acc, k, np.full(1, counted), cmd, clearance[k : k + 1])
        u = cmd.input
        samples.append(Series(x.p, x.pdot, x.R, x.Omega, cmd.e_q, cmd.e_v, u.f, u.tau, cmd.on))
    why = "" if code == 0 else f" ({exit_status.value})"  # rotorpy's ExitStatus or rmp's Exit
    return VehicleRun(code, why, last, acc, samples)


def _true_errors(cmd: Command, x: State, ref: Reference) -> Command:
    """The command with the errors of the true state (the controller may see mocap's)."""
    e_q, e_v = tracking_errors(x, ref)
    return replace(cmd, e_q=e_q, e_v=e_v, e_R=attitude_error(x.R, cmd.R_d))


def flight(flight: Flight, x0: State, refs: Reference, plant: RotorpyPlant):
    """(how the runs ended, their series) as rmp.sim.engine's numpy flight returns them, each run
    flown by rotorpy in turn."""
    runs = [_one(flight, refs, x0, i, plant) for i in range(len(flight.gains))]
    ended = Ended(
        np.array([r.code for r in runs]),
        np.array([r.stop for r in runs]),
        {k: np.concatenate([np.atleast_1d(r.metrics[k]) for r in runs]) for k in runs[0].metrics},
        tuple(r.why for r in runs),
    )
    if not flight.opts.record:
        return ended, None
    series = []
    for j in range(len(Series._fields)):
        if runs[0].samples[0][j] is None:
            series.append(None)
            continue
        per_run = []
        for r in runs:
            a = np.concatenate([s[j] for s in r.samples], 0)
            pad = np.zeros((flight.N + 1 - len(a),) + a.shape[1:], a.dtype)
            per_run.append(np.concatenate([a, pad], 0))
        series.append(np.stack(per_run))
    return ended, series
