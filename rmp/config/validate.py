"""Every check of a config's values, once, right after composition: bounds, shapes and the rules
between keys (q_on < q_off, f_min < f_max, the keys each law takes, ...), each a one-line
UserError naming the key and what is allowed. What needs the built world (a start inside the
maze, a reference that reaches its end) is checked where it is built (rmp.flights)."""

from __future__ import annotations

import re

import numpy as np

from rmp.config import schema
from rmp.config import validate_studies as studies
from rmp.config.checks import array, choice, memory, number, representable, shown, whole
from rmp.control.laws import REGISTRY
from rmp.errors import UserError
from rmp.world.trajectory import MAX_KNOTS

PLAIN_NAME = re.compile(r"[A-Za-z0-9][A-Za-z0-9_-]*")


def validate(cfg: schema.RmpConfig) -> schema.RmpConfig:
    """``cfg`` if every value is allowed, else the first UserError."""
    representable(cfg)
    name = cfg.experiment.name
    if not isinstance(name, str) or not PLAIN_NAME.fullmatch(name) or len(name) > 64:
        raise UserError(
            f"experiment.name becomes part of file names: it must be a plain name "
            f"(letters, digits, _ and -, at most 64 of them); got {name!r:.80}"
        )
    for check in (
        _maze,
        _fields,
        _reference,
        _trajectory,
        _initial,
        _controller,
        _gains,
        _body,
        _saturation,
        _sim,
        _plant,
    ):
        check(cfg)
    for check in (
        studies.sweep,
        studies.study_lambda,
        studies.robustness,
        studies.sensitivity,
        studies.geodesics,
        studies.stability,
        studies.tasks,
        studies.diagnose,
        studies.compare,
        studies.tune,
    ):
        check(cfg)
    return cfg


def _maze(cfg) -> None:
    m = cfg.maze
    z_min = number(m.z_min, "maze.z_min")
    number(m.z_max, "maze.z_max", low=z_min)
    line = array(m.centre_line, "maze.centre_line", (-1, 2))
    array(m.boxes, "maze.boxes", (len(line) - 1, 4), _per_corridor(len(line), "maze.boxes"))
    array(m.walls, "maze.walls", (-1, 4))


def _per_corridor(points: int, key: str) -> str:
    """Why the shape of ``key`` follows from the maze: one corridor per segment of maze.centre_line."""
    n = points - 1
    each = {"boxes": "(x_min, x_max, y_min, y_max)", "gates": "(s_min, s_max)", "offsets": "value"}
    kind = key.rpartition(".")[2]
    change = "maze.boxes" if kind == "boxes" else f"field.{kind} and alt_field.{kind} (both maze fields)"
    return (
        f"one {each[kind]} per corridor, and maze.centre_line's {points} points make {n} "
        f"corridor{'s' * (n != 1)}: give {change} {n} of them, or change maze.centre_line"
    )


FIELD_NUMBERS = {  # key: (low, strict, high) of the maze field (conf/field/maze.yaml)
    "v0": (0, True, 100.0),
    "alpha": (-1, False, 1),
    "s_bar": (None, True, None),
    "l": (0, True, None),
    "gamma": (0, False, 1e3),
    "sigma": (0, True, None),
    "gate_width": (0, True, None),
    "wave_amplitude": (0, False, None),
    "wave_omega": (None, True, None),
    "wave_phase": (None, True, None),
    "saturation": (0, True, None),
    "eps": (0, True, None),
}


def _fields(cfg) -> None:
    """Each field node: the maze field's keys, or a user's _target_ with numeric arguments."""
    corridors = len(cfg.maze.centre_line) - 1
    for path in ("field", "alt_field"):
        node = getattr(cfg, path)
        if not isinstance(node, dict):
            raise UserError(f"{path} must be a field: the maze field's keys, or a _target_ and its arguments")
        if "_target_" in node:
            _user_field(node, path)
            continue
        choice(node.get("kind"), f"{path}.kind", ("maze", "tube") if path == "field" else ("maze",))
        if node.get("kind") == "tube":
            _tube(cfg, node, path)
            continue
        for key, (low, strict, high) in FIELD_NUMBERS.items():
            number(node.get(key), f"{path}.{key}", low=low, strict=strict, high=high)
        order = number(node.get("saturation_order"), f"{path}.saturation_order", low=0)
        if order != int(order) or int(order) % 2:
            raise UserError(f"{path}.saturation_order must be a positive even integer; got {order:g}")
        for key, shape in (("gates", (corridors, 2)), ("offsets", (corridors,))):
            array(node.get(key), f"{path}.{key}", shape, _per_corridor(corridors + 1, key))
        choice(node.get("blend"), f"{path}.blend", [b.value for b in schema.Blend])


def _tube(cfg, node: dict, path: str) -> None:
    """A tube field's keys; it is built around a trajectory (not the maze's integral curve)."""
    if cfg.trajectory.kind == "maze":
        raise UserError(
            f"{path}=tube builds X around a trajectory (trajectory=circle, lissajous, minsnap, waypoints or "
            "csv); on the maze the reference is X's own integral curve: use field=maze"
        )
    if node.get("radius") is not None:
        number(node.get("radius"), f"{path}.radius", low=0)
    number(node.get("gain"), f"{path}.gain", low=0, strict=False)
    number(node.get("speed"), f"{path}.speed", low=0)
    number(node.get("extend"), f"{path}.extend", low=0, strict=False, high=60)
    array(node.get("shift"), f"{path}.shift", (3,))


TRAJECTORY_KEYS = {  # each kind's keys (conf/trajectory/KIND.yaml); the others stay null
    "maze": (),
    "circle": ("center", "radius", "freq", "yaw", "duration", "knot_dt"),
    "lissajous": (
        "A",
        "B",
        "a",
        "b",
        "delta",
        "x_offset",
        "y_offset",
        "height",
        "yaw",
        "duration",
        "knot_dt",
    ),
    "minsnap": ("points", "v_avg", "velocity", "yaw", "knot_dt"),
    "waypoints": ("times", "points", "velocity"),
    "csv": ("path",),
}
MAX_POINTS = MAX_KNOTS  # waypoints and knots: a reference is a handful to thousands of them


def _trajectory(cfg) -> None:
    t, path = cfg.trajectory, "trajectory"
    kind = choice(str(t.kind), f"{path}.kind", TRAJECTORY_KEYS)
    keys = TRAJECTORY_KEYS[kind]
    for name in schema.TrajectoryConfig.__dataclass_fields__:
        if name != "kind" and name not in keys and getattr(t, name) is not None:
            allowed = ", ".join(keys) or "none"
            raise UserError(f"{path}.{name} is not a key of trajectory={kind} (its keys: {allowed})")
    if kind == "maze":
        return
    if cfg.experiment.reference_field == "alt_field":
        raise UserError(
            f"experiment={cfg.experiment.name} flies the maze's other curve; with trajectory={kind} the "
            "reference is the trajectory (experiment=exact): a reference that is not an integral curve of "
            "X is field.shift or field.speed != 1 (docs/trajectories.md)"
        )
    for name in ("center", "radius", "freq"):
        if name in keys:
            array(getattr(t, name), f"{path}.{name}", (3,))
    if kind == "circle" and (min(t.radius) < 0 or min(t.freq) < 0):
        raise UserError(f"{path}.radius and {path}.freq must be >= 0; got {list(t.radius)}, {list(t.freq)}")
    for name in ("A", "B", "a", "b", "delta", "x_offset", "y_offset", "height"):
        if name in keys:
            number(getattr(t, name), f"{path}.{name}")
    if "duration" in keys:
        number(t.duration, f"{path}.duration", low=0, high=3600)
    if "knot_dt" in keys:
        number(t.knot_dt, f"{path}.knot_dt", low=0, high=1)
        span = t.duration if t.duration is not None else 0.0  # minsnap's: rmp.world.trajectory checks it
        if span / t.knot_dt > MAX_POINTS:
            raise UserError(
                f"{path}.knot_dt = {t.knot_dt:g} s makes {span / t.knot_dt:.3g} knots; at most "
                f"{MAX_POINTS}: raise it"
            )
    if "points" in keys:
        points = array(t.points, f"{path}.points", (-1, 3))
        if not 2 <= len(points) <= MAX_POINTS:
            raise UserError(f"{path}.points must hold 2 to {MAX_POINTS} points; got {len(points)}")
    if kind == "minsnap":
        number(t.v_avg, f"{path}.v_avg", low=0)
    if "velocity" in keys and t.velocity is not None:
        array(t.velocity, f"{path}.velocity", (2, 3))
    if kind == "waypoints":
        times = array(t.times, f"{path}.times", (len(t.points),))
        if not np.all(np.diff(times) > 0):
            bad = int(np.argmax(np.diff(times) <= 0)) + 1
            raise UserError(
                f"{path}.times must increase; times[{bad}] = {times[bad]:g} follows {times[bad - 1]:g}"
            )
        if len(times) < 4:
            raise UserError(
                f"{path}.points must hold at least 4 waypoints for the spline of degree 7; got {len(times)}"
            )
    if kind == "csv" and (not isinstance(t.path, str) or not t.path.strip() or t.path == "???"):
        raise UserError(
            f"{path}.path must name a CSV file of t, x, y, z (trajectory.path=my_path.csv); "
            f"got {shown(t.path)}"
        )


def _user_field(node: dict, path: str) -> None:
    target = node.get("_target_")
    if not isinstance(target, str) or not target or target == "???":
        raise UserError(
            f"{path}._target_ must name a function, e.g. mypackage.fields.swirl; got {shown(target)}"
        )
    for key, value in node.items():
        if key in ("_target_",) or key == "_partial_" and value is True:
            continue
        if key.startswith("_"):
            raise UserError(f"{path}.{key}: a field takes only _target_ and numeric keyword arguments")
        if not _numeric(value):
            raise UserError(f"{path}.{key} must be a number or a list of numbers; got {shown(value)}")


def _numeric(value) -> bool:
    if isinstance(value, list):
        return all(_numeric(v) for v in value)
    return isinstance(value, (int, float, bool))


QUIVER_FLOATS = 12  # float64 values a point of the quiver grid holds at once (point, X, masks, table)


def _reference(cfg) -> None:
    r = cfg.reference
    array(r.p0, "reference.p0", (3,))
    array(r.p_end, "reference.p_end", (3,))
    number(r.t_max, "reference.t_max", low=0)
    number(r.rtol, "reference.rtol", low=0, high=1e-10)
    number(r.atol, "reference.atol", low=0)
    number(r.end_radius, "reference.end_radius", low=0)
    number(r.csv_dt, "reference.csv_dt", low=0)
    step = number(r.quiver_step, "reference.quiver_step", low=0)
    m, maze = cfg.maze, cfg.trajectory.kind == "maze"
    low, high = (m.z_min, m.z_max) if maze else (-cfg.sim.bound, cfg.sim.bound)
    number(r.quiver_z, "reference.quiver_z", low=low, strict=False, high=high)
    if maze and len(m.walls):  # the grid spans the walls (a trajectory's: its extent, known once integrated)
        ends = np.asarray(m.walls, dtype=float).reshape(-1, 2)
        points = np.prod(np.floor((ends.max(axis=0) - ends.min(axis=0)) / step) + 1)
        memory(cfg.sim.max_memory_gb, "reference.quiver_step", step, points * QUIVER_FLOATS)


def _initial(cfg) -> None:
    array(cfg.experiment.initial.offset, "experiment.initial.offset", (3,))


def _controller(cfg) -> None:
    c, path = cfg.controller, "controller"
    spec = REGISTRY[c.name]
    if c.omega_d == "autodiff" and cfg.sim.engine != "jax":
        raise UserError(
            "controller.omega_d = autodiff needs sim.engine=jax (jax.jvp); the numpy and scipy "
            "engines use finite_difference"
        )
    unused = [
        k
        for k in ("form", "lam", "tensor", "rotation")
        if not spec.preconditioned and getattr(c, k) is not None
    ]
    unused += ["switch"] if not spec.switched and c.switch is not None else []
    if unused:
        users = [
            n for n, s in REGISTRY.items() if (s.switched if unused[0] == "switch" else s.preconditioned)
        ]
        raise UserError(
            f"{path}.{unused[0]} is for the {' and '.join(users)} law{'s' * (len(users) > 1)}; the "
            f"{c.name} law has none: choose one with controller={users[0]}"
        )
    if c.max_misalignment is not None:
        number(c.max_misalignment, "controller.max_misalignment", low=0, strict=False, high=180)
    if not spec.preconditioned:
        return
    if c.omega_d == "analytic":
        raise UserError(
            f"controller.omega_d must be finite_difference, autodiff or none for the {c.name} law "
            "(the analytic chain is derived for the Euclidean law only)"
        )
    choice(c.form, "controller.form", spec.forms)
    number(c.lam, "controller.lam", low=0, strict=False)
    if c.rotation is not None:
        if c.form != "se3":
            raise UserError(
                f"controller.rotation is for controller.form=se3 (docs/se3.md); the form is {c.form}"
            )
        number(c.rotation, "controller.rotation", low=0, strict=False)
    choice(c.tensor, "controller.tensor", [t.value for t in schema.Tensor])
    if spec.switched:
        _switch(c.switch)


def _switch(node) -> None:
    path = "controller.switch"
    if node is None:
        raise UserError(f"{path} must map q_on, q_off, v_on, v_off, ramp to numbers")
    values = {
        k: number(getattr(node, k), f"{path}.{k}", low=0, strict=False)
        for k in ("q_on", "q_off", "v_on", "v_off", "ramp")
    }
    for x in ("q", "v"):
        if not values[f"{x}_on"] < values[f"{x}_off"]:
            raise UserError(
                f"{path}.{x}_on must be < {path}.{x}_off (the hysteresis band); "
                f"got {values[f'{x}_on']:g} and {values[f'{x}_off']:g}"
            )


def _gains(cfg) -> None:
    for k in ("kR", "kq", "kv", "kOmega"):
        number(getattr(cfg.gains, k), f"gains.{k}", low=0, strict=False)


def _body(cfg) -> None:
    inertia = array(cfg.body.inertia, "body.inertia", (3,))
    if (inertia <= 0).any():
        raise UserError(f"body.inertia must be positive; got {inertia.tolist()}")


def _saturation(cfg) -> None:
    s = cfg.saturation
    f_max = number(s.f_max, "saturation.f_max", low=0)
    number(s.f_min, "saturation.f_min", high=f_max)
    number(s.tau_max, "saturation.tau_max", low=0)


def _sim(cfg) -> None:
    s, path = cfg.sim, "sim"
    number(s.control_rate, f"{path}.control_rate", low=0)
    whole(s.substeps, f"{path}.substeps")
    if s.duration is not None:
        number(s.duration, f"{path}.duration", low=0)
    number(s.bound, f"{path}.bound", low=0)
    number(s.body_radius, f"{path}.body_radius", low=0, strict=False)
    number(s.rtol, f"{path}.rtol", low=0)
    number(s.atol, f"{path}.atol", low=0)
    number(s.max_memory_gb, f"{path}.max_memory_gb", low=0)
    number(s.max_plant_steps, f"{path}.max_plant_steps", low=0)
    whole(s.horizon_block, f"{path}.horizon_block", strict=False)


def _plant(cfg) -> None:
    p = cfg.plant
    array(p.wind, "plant.wind", (3,))
    if p.mocap is not None and (array(p.mocap, "plant.mocap", (4,)) < 0).any():
        raise UserError(f"plant.mocap must be null or 4 noise densities >= 0; got {list(p.mocap)}")
    if whole(p.seed, "plant.seed", strict=False) >= 2**32:
        raise UserError(f"plant.seed must be < 2^32 (numpy's seed); got {p.seed}")
    for key in ("wall", "rtol", "atol"):
        number(getattr(p, key), f"plant.{key}", low=0)
    for key, value in cfg.vehicle.params.items():
        number(value, f"vehicle.params.{key}")
    if p.peer is not None and (p.kind != schema.PlantKind.rotorpy or cfg.controller.name != "euclidean"):
        raise UserError(
            "plant.peer (rotorpy's SE3Control, Lee et al.'s law) needs plant=rotorpy controller=euclidean"
        )
    if p.kind == schema.PlantKind.ideal:
        return
    if p.kind == schema.PlantKind.multirotor:
        if p.mocap is not None:
            raise UserError(
                "plant.mocap (rotorpy's MotionCapture) needs plant=rotorpy; plant=multirotor has none"
            )
    elif cfg.controller.omega_d == schema.OmegaD.autodiff:
        raise UserError(
            "controller.omega_d=autodiff needs jax arrays; plant=rotorpy flies numpy: "
            "use finite_difference or analytic"
        )
    from rmp.sim.multirotor import check_multirotor, vehicle_params

    params = vehicle_params(str(cfg.vehicle.name), tuple(cfg.vehicle.params.items()))
    if p.kind == schema.PlantKind.multirotor:
        check_multirotor(str(cfg.sim.engine), params)
