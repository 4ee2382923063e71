"""From a composed config to validated library objects, and flights of a config; bad values
raise UserError naming the key. With rmp.setup.compose, the only code that reads a config."""

from __future__ import annotations

import functools
import importlib
import importlib.util
import inspect
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any, Iterable, Optional

import numpy as np
from omegaconf import DictConfig, OmegaConf

from rmp.control.controller import OMEGA_D, Controller, Saturation
from rmp.control.laws import GAIN_KEYS, LAW_NAMES, REGISTRY, Gains, Law, Switch
from rmp.errors import UserError, one_line
from rmp.geometry.arrays import jax_numpy
from rmp.geometry.metric import FORMS
from rmp.setup.compose import compose
from rmp.sim.engine import ENGINES, INITIAL_OPTIONS, Perturbation, SimOptions, initial_state, simulate
from rmp.sim.result import Result
from rmp.sim.step import Smoothing
from rmp.world.body import TORQUE_INPUTS, Body, State
from rmp.world.fields import CoordinateField, MazeField, SmoothField
from rmp.world.maze import Maze
from rmp.world.reference import IntegralCurve, integral_curve

FIELD_KINDS = ("maze",)
BLENDS = ("normalized", "sum")
REFERENCE_FIELDS = ("field", "alt_field")


def number(
    node: DictConfig,
    key: str,
    path: str,
    *,
    low: float | None = None,
    strict: bool = True,
    high: float | None = None,
) -> float:
    """node[key] as a finite float within the given bounds, else a UserError naming path.key."""
    value = node.get(key)
    name = f"{path}.{key}"
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
        raise UserError(f"{name} must be a finite number; got {value!r}")
    if low is not None and (value <= low if strict else value < low):
        raise UserError(f"{name} must be {'>' if strict else '>='} {low:g}; got {value!r}")
    if high is not None and value > high:
        raise UserError(f"{name} must be <= {high:g}; got {value!r}")
    return float(value)


def choice(node: DictConfig, key: str, path: str, allowed: Iterable[str]) -> str:
    """node[key] if it is one of ``allowed``, else a UserError listing them."""
    allowed = tuple(allowed)
    value = node.get(key)
    if value not in allowed:
        raise UserError(f"{path}.{key} must be one of {', '.join(allowed)}; got {value!r}")
    return value


def flag(node: DictConfig, key: str, path: str) -> bool:
    """node[key] if it is true or false, else a UserError."""
    value = node.get(key)
    if not isinstance(value, bool):
        raise UserError(f"{path}.{key} must be one of true, false; got {value!r}")
    return value


def array(node: DictConfig, key: str, path: str, shape: tuple[int, ...]) -> np.ndarray:
    """node[key] as a finite float array of ``shape`` (-1 for any length)."""
    value = node.get(key)
    try:
        a = np.asarray(OmegaConf.to_container(value) if OmegaConf.is_config(value) else value, dtype=float)
    except (TypeError, ValueError):
        a = None
    ok = a is not None and a.ndim == len(shape) and all(s in (-1, n) for s, n in zip(shape, a.shape))
    if not ok or not np.all(np.isfinite(a)):
        want = "x".join("n" if s == -1 else str(s) for s in shape)
        raise UserError(f"{path}.{key} must be a {want} array of finite numbers; got {_show(value)}")
    return a


def _show(value: Any) -> str:
    return repr(OmegaConf.to_container(value) if OmegaConf.is_config(value) else value)


def build_maze(cfg: DictConfig) -> Maze:
    """The maze from ``cfg.maze``."""
    node, path = cfg.maze, "maze"
    z_min = number(node, "z_min", path, low=None)
    z_max = number(node, "z_max", path, low=z_min)
    line = array(node, "centre_line", path, (-1, 2))
    boxes = array(node, "boxes", path, (len(line) - 1, 4))
    return Maze.from_centre_line(array(node, "walls", path, (-1, 4)), z_min, z_max, line, boxes)


def build_field(cfg: DictConfig, name: str, maze: Maze) -> SmoothField:
    """The field ``cfg[name]`` (``field`` is X; ``alt_field`` the inexact reference's): the maze
    field, or a user's callable named by ``_target_``."""
    node, path = cfg[name], name
    if "_target_" in node.keys():
        return user_field(node, path, sim_engine(cfg))
    choice(node, "kind", path, FIELD_KINDS)
    k = len(maze.corridors)
    order = number(node, "saturation_order", path, low=0)
    if order != int(order) or int(order) % 2:
        raise UserError(f"{path}.saturation_order must be a positive even integer; got {order:g}")
    return MazeField(
        maze=maze,
        v0=number(node, "v0", path, low=0),
        alpha=number(node, "alpha", path, low=-1, high=1, strict=False),
        s_bar=number(node, "s_bar", path),
        l=number(node, "l", path, low=0),
        gamma=number(node, "gamma", path, low=0, strict=False),
        sigma=number(node, "sigma", path, low=0),
        gate_width=number(node, "gate_width", path, low=0),
        gates=tuple(map(tuple, array(node, "gates", path, (k, 2)))),
        offsets=tuple(array(node, "offsets", path, (k,))),
        wave_amplitude=number(node, "wave_amplitude", path, low=0, strict=False),
        wave_omega=number(node, "wave_omega", path),
        wave_phase=number(node, "wave_phase", path),
        saturation=number(node, "saturation", path, low=0),
        saturation_order=int(order),
        blend=choice(node, "blend", path, BLENDS),
        eps=number(node, "eps", path, low=0),
    )


def user_field(node: DictConfig, path: str, engine: str = "numpy") -> SmoothField:
    """The user's field ``node._target_``: a plain Python function fn(x, y, z) -> 3 components or
    a SmoothField subclass, defined in a module of the working directory (or rmp's own
    examples), loaded by rmp and called with the coordinates and the node's other keys, which
    must be numbers (the trust model, docs/reliability.md). Judged before anything runs: the
    module by where its file is, the object by what it is and where it is defined, its
    signature by binding the arguments it will get. Checked once as the engine will use it:
    on jax arrays under autodiff (jax), else on real, complex and jet arguments."""
    target = node.get("_target_", None) if not OmegaConf.is_missing(node, "_target_") else None
    if not isinstance(target, str) or not target:
        raise UserError(f"{path}._target_ must name a function, e.g. mypackage.fields.swirl; got {target!r}")
    kwargs = {}
    for key in node.keys():
        value = node.get(key)
        if key == "_partial_" and value is True or key == "_target_":
            continue
        if key.startswith("_"):
            raise UserError(f"{path}.{key}: a field takes only _target_ and numeric keyword arguments")
        plain = OmegaConf.to_container(value) if OmegaConf.is_config(value) else value
        if not _numeric(plain):
            raise UserError(f"{path}.{key} must be a number or a list of numbers; got {plain!r}")
        kwargs[key] = plain
    before = set(sys.modules)
    module, made = _imported(target, path)
    if isinstance(made, type) and issubclass(made, SmoothField) and made.__module__ == module.__name__:
        _bind(made, (), kwargs, target, path)
        try:
            made = made(**kwargs)
        except Exception as exc:  # noqa: BLE001 - the user's code: report what failed, in one line
            raise UserError(
                f"{path}._target_ = {target} cannot be built: {type(exc).__name__}: {one_line(exc)[:200]}"
            ) from None
    elif (
        inspect.isfunction(made) and made.__qualname__ == made.__name__ and made.__module__ == module.__name__
    ):
        _bind(made, (0.0, 0.0, 0.0), kwargs, target, path)
        made = CoordinateField(functools.partial(made, **kwargs))
    else:
        kind = (
            "a class"
            if isinstance(made, type)
            else "a method"
            if inspect.isfunction(made) and made.__qualname__ != made.__name__
            else f"defined in {made.__module__}, not in {module.__name__}"
            if inspect.isfunction(made)
            else type(made).__name__
        )
        raise UserError(
            f"{path}._target_ = {target} is {kind}; it must name a plain Python function "
            "fn(x, y, z) or a subclass of rmp.world.fields.SmoothField, defined in that module"
        )
    probe = np.array([[0.1, 0.2, 0.3]])
    try:
        made(probe)
        if engine == "jax":
            probe = jax_numpy().asarray(probe)
        values = made(probe)
        made.with_jacobian(probe)
        made.flow_derivatives(probe[0], order=2)
    except Exception as exc:  # noqa: BLE001 - the user's code: report what failed, in one line
        advice = (
            "jax cannot trace it: write it with the array namespace of its input, xp = "
            "rmp.geometry.arrays.namespace(x), or fly it with sim.engine=numpy"
            if engine == "jax"
            else "under sim.engine=numpy use arithmetic and numpy's exp, sin, cos, tanh, sqrt "
            "(complex steps and jets), or fly it with sim.engine=jax (any jax.numpy function)"
        )
        raise UserError(
            f"{path}._target_ = {target} cannot be differentiated: {advice}; {type(exc).__name__}: "
            f"{one_line(exc)[:200]}"
        ) from None
    if values.shape != (1, 3):
        raise UserError(
            f"{path}._target_ = {target} must return three components; got shape {values.shape[1:]}"
        )
    USER_FILES[target] = _user_files(module, set(sys.modules) - before)
    return made


def _numeric(value) -> bool:
    if isinstance(value, list):
        return all(_numeric(v) for v in value)
    return isinstance(value, (int, float, bool))


def _bind(made, args: tuple, kwargs: dict, target: str, path: str) -> None:
    """Refuse a field whose signature does not take the arguments it will be called with."""
    try:
        inspect.signature(made).bind(*args, **kwargs)
    except (TypeError, ValueError) as exc:
        want = "fn(x, y, z, ...)" if args else "the class"
        raise UserError(
            f"{path}._target_ = {target}: {want} does not take the config's arguments "
            f"({', '.join(kwargs) or 'none'}): {one_line(exc)}"
        ) from None


EXAMPLES = "rmp.examples"  # rmp's own example fields, installed with it
USER_FILES: dict[str, tuple[Path, ...]] = {}  # target -> the user's source files it loaded


def _imported(target: str, path: str):
    """(module, object) that ``target`` (module.attribute) names: rmp's examples, or a module of
    the working directory, judged by where its file is before it is loaded (never an installed
    or standard-library module, never a ``__main__``), then loaded by rmp from that file."""
    module, _, name = target.rpartition(".")
    if not module or not name or not all(part.isidentifier() for part in target.split(".")):
        raise UserError(f"{path}._target_ = {target}: must be module.function, e.g. mine.swirl")
    if "__main__" in module.split("."):
        raise UserError(f"{path}._target_ = {target}: a __main__ module is a program, not a field")
    if module.split(".")[0] == "rmp" and not (module == EXAMPLES or module.startswith(EXAMPLES + ".")):
        raise UserError(f"{path}._target_ = {target}: of rmp's own modules only {EXAMPLES} holds fields")
    if module == EXAMPLES or module.startswith(EXAMPLES + "."):
        try:
            loaded = importlib.import_module(module)
        except ImportError as exc:
            raise UserError(f"{path}._target_ = {target}: cannot import it ({one_line(exc)[:200]})") from None
    else:
        loaded = _working_directory_module(module, target, path)
    if not hasattr(loaded, name):
        raise UserError(f"{path}._target_ = {target}: {module} has no {name!r}")
    return loaded, getattr(loaded, name)


def _working_directory_module(module: str, target: str, path: str):
    """The module ``module`` loaded from its file in the working directory (a package's parents
    first), after checking that every file it comes from lies there."""
    import importlib.machinery

    root = Path.cwd().resolve()
    search, parent, loaded = [str(root)], None, None
    names = module.split(".")
    for i, part in enumerate(names):
        full = ".".join(names[: i + 1])
        spec = None if search is None else importlib.machinery.PathFinder.find_spec(full, search)
        origin = (
            Path(spec.origin).resolve() if spec is not None and spec.has_location and spec.origin else None
        )
        if origin is None or not origin.is_relative_to(root):
            raise UserError(
                f"{path}._target_ = {target}: {full} is not a module of the working directory {root}; "
                "a field is a module of yours in the folder rmp runs in, or rmp.examples "
                "(installed and standard-library modules are never loaded from a config)"
            )
        existing = sys.modules.get(full)
        if existing is not None:
            if Path(getattr(existing, "__file__", "") or "/").resolve() != origin:
                raise UserError(
                    f"{path}._target_ = {target}: a module named {full} is already loaded from elsewhere"
                )
            loaded = existing
        else:
            if str(root) not in sys.path:  # the user's module may import its neighbours
                sys.path.append(str(root))
            loaded = importlib.util.module_from_spec(spec)
            sys.modules[full] = loaded
            try:
                spec.loader.exec_module(loaded)
            except BaseException as exc:
                del sys.modules[full]
                if not isinstance(exc, Exception):
                    raise
                raise UserError(
                    f"{path}._target_ = {target}: importing {full} failed: {type(exc).__name__}: "
                    f"{one_line(exc)[:200]}"
                ) from None
            if parent is not None:
                setattr(parent, part, loaded)
        parent, search = loaded, spec.submodule_search_locations
    return loaded


def _user_files(module, new: set[str]) -> tuple[Path, ...]:
    """The source files of the user's code a field depends on: its module's, those of the
    modules of the working directory its namespace refers to (transitively), and those loaded
    while it was loaded and probed (a lazy import inside the function); rmp's own excluded."""
    import types

    root, own = Path.cwd().resolve(), Path(__file__).resolve().parent.parent

    def file_of(m) -> Path | None:
        f = getattr(m, "__file__", None)
        p = Path(f).resolve() if f else None
        return p if p is not None and p.is_relative_to(root) and not p.is_relative_to(own) else None

    found, stack, seen = set(), [module] + [sys.modules[n] for n in new if n in sys.modules], set()
    while stack:
        m = stack.pop()
        if id(m) in seen or file_of(m) is None:
            continue
        seen.add(id(m))
        found.add(file_of(m))
        for value in vars(m).values():
            if isinstance(value, types.ModuleType):
                stack.append(value)
            elif inspect.isfunction(value) or inspect.isclass(value):
                owner = sys.modules.get(getattr(value, "__module__", None) or "")
                if owner is not None:
                    stack.append(owner)
    return tuple(sorted(found))


def user_modules(cfg: DictConfig) -> list[Path]:
    """The source files of the user code the fields of ``cfg`` load (for checkpoint keys): each
    field's module and the user modules it depends on, transitively."""
    files = set()
    for name in ("field", "alt_field"):
        target = cfg[name].get("_target_") if "_target_" in cfg[name] else None
        if isinstance(target, str) and "." in target and not target.startswith(EXAMPLES + "."):
            if target not in USER_FILES:
                user_field(cfg[name], name, sim_engine(cfg))
            files |= set(USER_FILES[target])
    return sorted(files)


def build_reference(cfg: DictConfig, field_name: str, maze: Maze) -> IntegralCurve:
    """The integral curve of ``cfg[field_name]`` from reference.p0, checked against the maze."""
    node, path = cfg.reference, "reference"
    p0 = array(node, "p0", path, (3,))
    p_end = array(node, "p_end", path, (3,))
    for key, point in (("p0", p0), ("p_end", p_end)):
        if not maze.inside(point) or maze.clearance(point) <= 0:
            raise UserError(f"{path}.{key} = {point.tolist()} is not inside the maze")
    t_max = number(node, "t_max", path, low=0)
    rtol = number(node, "rtol", path, low=0, high=1e-10)
    atol = number(node, "atol", path, low=0)
    end_radius = number(node, "end_radius", path, low=0)
    field = build_field(cfg, field_name, maze)
    try:
        curve = integral_curve(
            field, p0, p_end, maze.corridors[-1].tangent.tolist() + [0.0], end_radius, t_max, rtol, atol
        )
    except UserError as exc:
        raise UserError(f"{field_name}: {exc}") from None
    curve = replace(curve, autodiff=autodiff(cfg))
    t = curve.grid(min(0.01, curve.t_f / 100))
    clearance = maze.clearance(curve.position(t))
    if clearance.min() <= 0:
        bad = t[np.argmax(clearance <= 0)]
        raise UserError(f"{field_name}: the reference leaves the maze at t = {bad:.3g} s")
    return curve


def sim_engine(cfg: DictConfig) -> str:
    """``sim.engine``, validated."""
    return choice(cfg.sim, "engine", "sim", ENGINES)


def autodiff(cfg: DictConfig) -> bool:
    """Whether derivatives of fields come from automatic differentiation: under the jax engine."""
    return sim_engine(cfg) == "jax"


def reference_options(cfg: DictConfig) -> dict[str, float]:
    """The sampling options of ``reference`` (csv_dt, quiver_step, quiver_z), validated."""
    node, path = cfg.reference, "reference"
    return {
        "csv_dt": number(node, "csv_dt", path, low=0),
        "quiver_step": number(node, "quiver_step", path, low=0),
        "quiver_z": number(node, "quiver_z", path),
    }


def build_controller(cfg: DictConfig, maze: Maze) -> Controller:
    """The controller of ``cfg.controller`` with ``body``, ``saturation`` and ``sim.control_rate``."""
    node, path = cfg.controller, "controller"
    name = choice(node, "name", path, LAW_NAMES)
    spec = REGISTRY[name]
    omega_d = choice(node, "omega_d", path, OMEGA_D)
    if omega_d == "autodiff" and not autodiff(cfg):
        raise UserError(
            "controller.omega_d = autodiff needs sim.engine=jax (jax.jvp); the numpy and scipy "
            "engines use finite_difference"
        )
    unused = [k for k in ("law", "lam", "tensor") if not spec.preconditioned and node.get(k) is not None]
    unused += ["switch"] if not spec.switched and node.get("switch") is not None else []
    if unused:
        users = [
            n for n, s in REGISTRY.items() if (s.switched if unused[0] == "switch" else s.preconditioned)
        ]
        raise UserError(
            f"{path}.{unused[0]} is for the {' and '.join(users)} law{'s' * (len(users) > 1)}; the "
            f"{name} law has none"
        )
    if not spec.preconditioned:
        law = Law(name)
    else:
        if omega_d == "analytic":
            raise UserError(
                f"controller.omega_d must be finite_difference or autodiff for the {name} law "
                "(the analytic chain is derived for the Euclidean law only)"
            )
        law = Law(
            name,
            choice(node, "law", path, spec.forms),
            number(node, "lam", path, low=0, strict=False),
            choice(node, "tensor", path, FORMS),
            build_switch(cfg) if spec.switched else None,
        )
    body_node = cfg.body
    inertia = array(body_node, "inertia", "body", (3,))
    if (inertia <= 0).any():
        raise UserError(f"body.inertia must be positive; got {inertia.tolist()}")
    body = Body(inertia, choice(body_node, "torque_input", "body", TORQUE_INPUTS))
    s = cfg.saturation
    f_max = number(s, "f_max", "saturation", low=0)
    sat = Saturation(
        number(s, "f_min", "saturation", high=f_max), f_max, number(s, "tau_max", "saturation", low=0)
    )
    rate = number(cfg.sim, "control_rate", "sim", low=0)
    field = build_field(cfg, "field", maze) if spec.preconditioned else None
    return Controller(law, field, body, sat, 1.0 / rate, omega_d)


def build_switch(cfg: DictConfig) -> Switch:
    """The hybrid law's thresholds ``controller.switch``: 0 <= q_on < q_off, 0 <= v_on < v_off; ramp >= 0."""
    node, path = cfg.controller.get("switch"), "controller.switch"
    if not isinstance(node, DictConfig):
        raise UserError(f"{path} must map q_on, q_off, v_on, v_off, ramp to numbers")
    values = {
        k: number(node, k, path, low=0, strict=False) for k in ("q_on", "q_off", "v_on", "v_off", "ramp")
    }
    for x in ("q", "v"):
        if not values[f"{x}_on"] < values[f"{x}_off"]:
            raise UserError(
                f"{path}.{x}_on must be < {path}.{x}_off (the hysteresis band); "
                f"got {values[f'{x}_on']:g} and {values[f'{x}_off']:g}"
            )
    return Switch(**values)


def build_gains(cfg: DictConfig) -> Gains:
    """The gain set ``cfg.gains`` (each >= 0), as a batch of one."""
    return Gains.of(*(number(cfg.gains, k, "gains", low=0, strict=False) for k in GAIN_KEYS))


def build_sim(cfg: DictConfig, t_f: float) -> SimOptions:
    """``cfg.sim`` as SimOptions; the control period must lie in (0, t_f]."""
    node, path = cfg.sim, "sim"
    rate = number(node, "control_rate", path, low=0)
    if 1.0 / rate > t_f:
        raise UserError(f"sim.control_rate must give a control period <= t_f = {t_f:.4g} s; got {rate:g} Hz")
    substeps = number(node, "substeps", path, low=0)
    if substeps != int(substeps):
        raise UserError(f"sim.substeps must be a positive integer; got {substeps:g}")
    steps, limit = t_f * rate * substeps, number(node, "max_plant_steps", path, low=0)
    if np.isfinite(steps) and steps > limit:  # t_f is inf where the reference is not built yet
        raise UserError(
            f"sim.substeps = {substeps:g} at {rate:g} Hz makes {steps:.3g} plant steps per flight, at least "
            f"{steps * 4e-7 / 60:.3g} min at the jax engine's 0.4 µs per step (benchmarks/bench_engine.py); "
            f"sim.max_plant_steps is {limit:g}: raise it to go ahead"
        )
    duration = node.get("duration")
    return SimOptions(
        period=1.0 / rate,
        substeps=int(substeps),
        engine=sim_engine(cfg),
        duration=None if duration is None else number(node, "duration", path, low=0),
        bound=number(node, "bound", path, low=0),
        body_radius=number(node, "body_radius", path, low=0, strict=False),
        rtol=number(node, "rtol", path, low=0),
        atol=number(node, "atol", path, low=0),
    )


def build_initial_state(
    cfg: DictConfig,
    ctrl: Controller,
    curve: IntegralCurve,
    gains: Gains,
    maze: Maze,
    extra: Optional[np.ndarray] = None,
) -> State:
    """q0 = p0 + experiment.initial.offset (+ ``extra``, (B, 3), per run) with the attitude,
    velocity and rates options."""
    node, path = cfg.experiment.initial, "experiment.initial"
    offset = array(node, "offset", path, (3,)) + (0.0 if extra is None else extra)
    options = {key: choice(node, key, path, allowed) for key, allowed in INITIAL_OPTIONS.items()}
    x0 = initial_state(ctrl, curve, gains, offset, **options, engine=sim_engine(cfg))
    outside = ~maze.inside(x0.p) | (maze.clearance(x0.p) <= 0)
    if outside.any():
        raise UserError(f"{path}.offset puts q0 = {x0.p[np.argmax(outside)].tolist()} outside the maze")
    return x0


def check_memory(cfg: DictConfig, key: str, floats: float) -> None:
    """Refuse work that would hold more than ``sim.max_memory_gb`` of float64 values, naming
    the key that makes it large and the estimate."""
    need, limit = floats * 8 / 1e9, number(cfg.sim, "max_memory_gb", "sim", low=0)
    if need > limit:
        value = OmegaConf.select(cfg, key)
        raise UserError(
            f"{key} = {value:g} would need about {need:.3g} GB of arrays; sim.max_memory_gb is "
            f"{limit:g}: raise it (sim.max_memory_gb={need * 1.5:.3g}) to go ahead"
        )


def reference_name(cfg: DictConfig) -> str:
    """Which field's integral curve the experiment tracks (field or alt_field)."""
    return choice(cfg.experiment, "reference_field", "experiment", REFERENCE_FIELDS)


def closed_loop(cfg: DictConfig, curve: Optional[IntegralCurve] = None) -> Result:
    """One controller of ``cfg`` on its experiment's reference (``curve`` if already built),
    with ``cfg.gains``."""
    return closed_loop_batch(cfg, None, curve=curve)


def closed_loop_from_container(container: dict, gains: Optional[list] = None) -> Result:
    """closed_loop_batch of a plain-dict config, recorded: the picklable entry point for workers."""
    return closed_loop_batch(OmegaConf.create(container), gains, record=True)


def closed_loop_batch(cfg: DictConfig, gains: Optional[np.ndarray], **options) -> Result:
    """``cfg``'s controller flown for a batch of gain sets: :func:`batch_setup`'s arguments."""
    return simulate(*batch_setup(cfg, gains, **options))


def batch_setup(
    cfg: DictConfig,
    gains: Optional[np.ndarray],
    settle_time: Optional[float] = None,
    record: Optional[bool] = None,
    lam: Optional[np.ndarray] = None,
    perturbation: Optional[Perturbation] = None,
    curve: Optional[IntegralCurve] = None,
    smooth: Optional[Smoothing] = None,
) -> tuple:
    """The arguments of rmp.sim.engine.simulate (and prepare): ``cfg``'s controller for a batch
    of gain sets (rows kR, kq, kv, kOmega; None: cfg.gains) and, when given, one lambda and one
    perturbation (start, plant, noise) per run. Time series are kept when ``record`` (default:
    only for cfg.gains, a batch of one); the settled errors are taken from ``settle_time`` on
    (default: the success test's, sweep.success.settle_time, so that pos_max_settled means the
    same in every table); ``smooth``: also accumulate rmp tune's soft extremes."""
    maze = build_maze(cfg)
    curve = curve or build_reference(cfg, reference_name(cfg), maze)
    ctrl = build_controller(cfg, maze)
    batch = build_gains(cfg) if gains is None else Gains.of(*np.asarray(gains, dtype=float).T)
    if gains is not None and (np.asarray(gains) < 0).any():
        raise UserError("gains must be >= 0")
    if lam is not None:
        lam = np.broadcast_to(np.asarray(lam, dtype=float), (len(batch),))
        if not ctrl.law.spec.preconditioned or (lam < 0).any():
            raise UserError("controller.lam must be >= 0, for the preconditioned or hybrid law")
        ctrl = replace(ctrl, law=replace(ctrl.law, lam=lam))
    if settle_time is None:  # one meaning of the settled error everywhere: the success test's
        settle_time = number(cfg.sweep.success, "settle_time", "sweep.success", low=0, strict=False)
    opts = replace(
        build_sim(cfg, curve.t_f),
        record=gains is None if record is None else record,
        settle_time=settle_time,
        smooth=smooth,
    )
    check_memory(
        cfg, "sim.control_rate", len(batch) * (curve.t_f / opts.period + 1) * (28 if opts.record else 1)
    )
    x0 = build_initial_state(
        cfg, ctrl, curve, batch, maze, None if perturbation is None else perturbation.offset
    )
    if perturbation is None:
        return ctrl, curve, maze, batch, x0, opts
    return ctrl, curve, maze, batch, x0, opts, perturbation.plant(ctrl.body), perturbation.noise


def with_controller(cfg: DictConfig, controller: str, gains: Optional[DictConfig] = None) -> DictConfig:
    """``cfg`` flying ``controller`` (itself if it already does and no ``gains`` are given),
    with ``gains``, else that law's configured gains for the experiment; the rest as in ``cfg``."""
    if cfg.controller.name == controller and gains is None:
        return cfg
    law = compose([f"experiment={cfg.experiment.name}", f"controller={controller}"])
    container = OmegaConf.to_container(cfg, resolve=True)
    container |= {
        "controller": OmegaConf.to_container(law.controller, resolve=True),
        "gains": OmegaConf.to_container(law.gains if gains is None else gains, resolve=True),
    }
    return OmegaConf.create(container)
