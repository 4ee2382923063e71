"""The jax engine: a flight of rmp.sim.step's control step as one compiled ``jax.lax.scan``.

The step is the numpy engine's own function (rmp.sim.step); here it is traced once per (controller, plant
model, maze, options, batch shape) and compiled with XLA in float64. Gains, lambda, the form of T, inertia,
start, reference samples and noise draws are arguments, so a new gain grid reuses the
compiled flight. Batches are padded to a few shapes (1, 2, 4, ..., 64, then multiples of
64), repeating the last run, so a sweep's chunks share one compilation. Compiled flights
are kept in jax's persistent cache (rmp.runtime.cache_folder), and a flight of rmp's own
code is traced once, not once per process: its program is exported (jax.export) beside that
cache, keyed by its content, shapes, rmp's source and jax's version, and later processes
deserialise it instead of tracing (docs/engine.md).
"""

from __future__ import annotations

import dataclasses
import hashlib
import threading
from functools import lru_cache

import numpy as np

from rmp.control.controller import Memory
from rmp.control.laws import GAIN_KEYS, Gains
from rmp.errors import UserError
from rmp.geometry import so3
from rmp.geometry.arrays import jax_numpy, matvec, tmatvec
from rmp.geometry.metric import TENSORS
from rmp.runtime import cache_folder, content_key, keep, kept, read_kept, rmp_only, source_hash
from rmp.sim.result import Series
from rmp.sim.step import Ended, Flight, RotorpyPlant, rk_advance, start, step
from rmp.world.body import Body, State, Vehicle
from rmp.world.fields import MazeField
from rmp.world.reference import Reference
from rmp.world.trajectory import Polynomials
from rmp.world.tube import TubeField

PAD = 64


def padded(B: int) -> int:
    """The batch shape B runs are flown in: the next power of two up to 64, then of 64."""
    return 1 << (B - 1).bit_length() if B <= PAD else -(-B // PAD) * PAD


class _Static:
    """The parts of a flight that shape its program (hashed by content, for jit's cache);
    ``portable``: it runs rmp's code only, so its key holds in other processes too."""

    def __init__(self, flight: Flight) -> None:
        modules: set = set()
        self.flight = flight
        self.key = content_key(flight, modules)
        self.portable = rmp_only(modules)

    def __hash__(self) -> int:
        return hash(self.key)

    def __eq__(self, other) -> bool:
        return isinstance(other, _Static) and other.key == self.key


def _split(flight: Flight, size: int, differentiated: bool = False):
    """(the flight with its per-run arrays, its horizon N and its field's real parameters
    removed, those as arrays, the per-run ones padded to ``size`` runs); the scan's length and
    a multirotor's parameters stay in the flight. ``differentiated``: for jax's derivatives, of
    the ideal body only."""
    if isinstance(flight.opts.plant, RotorpyPlant) or (differentiated and flight.opts.plant is not None):
        raise UserError(
            "jax differentiates the ideal body's flight (rmp tune, study stability): use plant=ideal"
        )
    ctrl, plant = flight.ctrl, flight.plant
    vehicle = isinstance(plant, Vehicle)
    arrays = {
        "gains": Gains(*(_pad(getattr(flight.gains, k), size) for k in GAIN_KEYS)),
        "lam": _pad(np.asarray(ctrl.law.lam, dtype=float), size),
        "printed": _printed(ctrl.law.tensor, size),
        "inertia": _pad(np.asarray(ctrl.body.inertia, dtype=float), size, 2),
        "plant": None
        if vehicle
        else (
            _pad(np.asarray(plant.inertia, dtype=float), size, 2),
            _pad(plant.mass_ratio, size),
            _pad(plant.force, size, 2),
        ),
        "N": np.asarray(flight.N),
        "field": _parameters(ctrl.field),
    }
    field = ctrl.field
    if arrays["field"]:
        field = dataclasses.replace(field, **dict.fromkeys(arrays["field"]))
    static = dataclasses.replace(
        flight,
        gains=None,
        N=None,
        horizon=flight.last,
        ctrl=dataclasses.replace(
            ctrl,
            field=field,
            law=dataclasses.replace(ctrl.law, lam=None, tensor=None),
            body=dataclasses.replace(ctrl.body, inertia=None),
        ),
        plant=plant if vehicle else Body(None, plant.torque_input),
    )
    return static, arrays


def _printed(tensor, size: int) -> np.ndarray:
    """Per run whether T is the printed form (an argument: both forms fly in one program)."""
    if isinstance(tensor, str):
        if tensor not in TENSORS:
            raise ValueError(f"the tensor's form must be one of {', '.join(TENSORS)}; got {tensor!r}")
        return np.full(size, tensor == "as_printed")
    return _pad(np.asarray(tensor, dtype=bool), size)


def _parameters(field) -> dict:
    """The real parameters of the maze field (its float fields: v0, alpha, gamma, sigma, gate
    width, ...) and every array and number of a tube field (its path's polynomials, radius,
    gain, speed, search samples): arguments, so that one program serves a field family (a
    tube field: every reference with as many segments). A user's field keeps its numbers,
    which its code may branch on."""
    if not isinstance(field, (MazeField, TubeField)):
        return {}
    values = {f.name: getattr(field, f.name) for f in dataclasses.fields(field)}
    arrays = {name: np.asarray(v) for name, v in values.items() if type(v) in (float, np.ndarray)}
    return arrays | ({"path": field.path} if isinstance(field, TubeField) else {})


def _along(a, length: int, axis: int = 0):
    """``a`` extended along ``axis`` to ``length`` by repeating its last entry (a padded scan's
    samples past the horizon, where every run is frozen)."""
    if a is None or np.shape(a)[axis] == length:
        return a
    return np.take(np.asarray(a), np.minimum(np.arange(length), np.shape(a)[axis] - 1), axis=axis)


def _pad(a, size: int, ndim: int = 1):
    """a, per run when it has ``ndim`` axes or more (batch first), extended to ``size`` runs by
    repeating the last run; shared arrays as they are."""
    return a if a is None or np.ndim(a) < ndim else _along(a, size)


@lru_cache(maxsize=None)
def _flight_function():
    """The flight as a Python function of jax arrays (what _compiled jits and rmp tune
    differentiates)."""
    import jax

    jnp = jax_numpy()
    for cls in (State, Memory, Gains, Polynomials):
        names = [f.name for f in dataclasses.fields(cls)]
        jax.tree_util.register_dataclass(cls, data_fields=names, meta_fields=[])
    for cls in (Ended, Series):  # the exported flight's results, by name
        jax.export.register_namedtuple_serialization(cls, serialized_name=f"rmp.{cls.__name__}")

    def flight(static: _Static, arrays: dict, x0: tuple, refs: tuple, draws):
        f = static.flight
        field = dataclasses.replace(f.ctrl.field, **arrays["field"]) if arrays["field"] else f.ctrl.field
        ctrl = dataclasses.replace(
            f.ctrl,
            field=field,
            law=dataclasses.replace(f.ctrl.law, lam=arrays["lam"], tensor=arrays["printed"]),
            body=dataclasses.replace(f.ctrl.body, inertia=arrays["inertia"]),
        )
        plant = f.plant  # a multirotor
        if arrays["plant"] is not None:
            inertia, mass_ratio, force = arrays["plant"]
            plant = Body(inertia, f.plant.torque_input, mass_ratio, force)
        f = dataclasses.replace(f, ctrl=ctrl, plant=plant, gains=arrays["gains"], N=arrays["N"])
        x0 = State(*x0)
        ref0 = Reference(*(None if a is None else a[0] for a in refs))
        carry = start(f, x0, ref0, None if draws is None else draws[0])
        advance = rk_advance(f)

        def body(carry, xs):
            k, ref, draw = xs
            return step(f, carry, k, Reference(*ref), draw, advance)

        carry, samples = jax.lax.scan(body, carry, (jnp.arange(f.horizon + 1), refs, draws))
        return carry, (samples if f.opts.record else None)

    return flight


@lru_cache(maxsize=None)
def _compiled():
    import jax

    return jax.jit(_flight_function(), static_argnums=0)


class _Program:
    """jit of an exported flight and its executable, compiled once in a process: by the first
    thread to call it, while the others wait (two threads never compile one program twice)."""

    def __init__(self, call, specs: list) -> None:
        self.call, self.specs, self.lock, self.executable = call, specs, threading.Lock(), None

    def __call__(self, *leaves):
        with self.lock:
            if self.executable is None:
                self.executable = self.call.lower(*self.specs).compile()
        return self.executable(*leaves)


_PROGRAMS: dict = {}
_EXPORTING = threading.Lock()
EXPORTED = "exported"  # the folder, beside jax's cache, of the exported flights


def program(static: _Static, args: tuple):
    """The compiled flight of ``static`` for arguments shaped like ``args``: for a portable
    flight the exported program, deserialised when a process before this one exported it
    (else traced, exported and kept), compiled once per process (XLA's compile then hits the
    persistent cache); for any other, jit of the traced flight."""
    import jax

    if not static.portable or cache_folder() is None:
        return lambda *a: _compiled()(static, *a)
    _flight_function()  # registers the pytrees of the arguments
    leaves, tree = jax.tree_util.tree_flatten(args)
    shapes = [(np.shape(a), np.asarray(a).dtype.str) for a in leaves]
    key = hashlib.sha256(repr((static.key, str(tree), shapes, jax.__version__, source_hash())).encode())
    key = key.hexdigest()
    with _EXPORTING:  # worker threads wait for the one tracing; each program compiles on its own
        if key not in _PROGRAMS:
            specs = [jax.ShapeDtypeStruct(np.shape(a), np.asarray(a).dtype) for a in leaves]
            _PROGRAMS[key] = _Program(_exported(static, tree, specs, kept(EXPORTED, f"{key}.jax")), specs)
    return lambda *a: _PROGRAMS[key](*jax.tree_util.tree_leaves(a))


def _exported(static: _Static, tree, specs: list, path):
    """jit of the exported flight at ``path``, exported there first when missing or unreadable."""
    import jax
    from jax import export

    try:
        return jax.jit(export.deserialize(bytearray(read_kept(path))).call)
    except Exception:  # noqa: BLE001 - missing, damaged or of another jax: traced again, not trusted
        pass

    def flat(*values):
        carry, samples = _flight_function()(static, *jax.tree_util.tree_unflatten(tree, values))
        return carry.ended(), samples

    exported = export.export(jax.jit(flat))(*specs)
    try:
        keep(path, exported.serialize())
    except ImportError:
        pass  # no serialiser: this process keeps its own copy
    return jax.jit(exported.call)


def interruptible(fn, *args):
    """``fn(*args)`` computed to the end by XLA in a helper thread while this (the main) thread
    waits in short slices, so that Ctrl-C or SIGTERM end the command within a fraction of a
    second instead of after the flight; the abandoned computation ends with the process."""
    import threading

    import jax

    if threading.current_thread() is not threading.main_thread():
        return jax.block_until_ready(fn(*args))
    box: dict = {}

    def compute():
        try:
            box["value"] = jax.block_until_ready(fn(*args))
        except BaseException as exc:  # noqa: BLE001 - handed to the waiting thread, which raises it
            box["error"] = exc

    worker = threading.Thread(target=compute, name="rmp-flight", daemon=True)
    worker.start()
    while worker.is_alive():
        worker.join(0.05)
    if "error" in box:
        raise box["error"]
    return box["value"]


def _reference_arrays(refs: Reference, flight: Flight) -> tuple:
    """The reference samples as arrays over the flight's scan (the last repeated past N)."""
    return tuple(_along(getattr(refs, f.name), flight.last + 1) for f in dataclasses.fields(refs))


def differentiable_flight(flight: Flight, x0: State, refs: Reference):
    """(gains (4,), lam ()) -> the running metrics and status of this one-run flight, as jax
    arrays, for jax.grad (rmp tune). The start x0 is held fixed: it must not depend on the gains."""
    jnp = jax_numpy()
    static, arrays = _split(flight, 1, differentiated=True)
    x = tuple(jnp.asarray(a) for a in (x0.R, x0.p, x0.v, x0.Omega))
    ref, key, fn = _reference_arrays(refs, flight), _Static(static), _flight_function()

    def metrics_of(gains, lam):
        theta = arrays | {"gains": Gains(*(gains[i][None] for i in range(len(GAIN_KEYS)))), "lam": lam[None]}
        carry, _ = fn(key, theta, x, ref, None)
        return carry.metrics | {"status": carry.status}

    return metrics_of


@lru_cache(maxsize=None)
def _start_jacobian_function():
    """jit of (static, arrays, x0, refs) -> ((status, stop, the samples R, f, tau of the flight
    at delta = 0), the derivatives of the samples p, p', R, Omega by the start's tangent delta
    (12,)): one jax.jacfwd through the scan, the flight itself its auxiliary output."""
    import jax

    jnp = jax_numpy()
    fn = _flight_function()

    def flown(static, arrays, x0, refs):
        R0, p0, v0, w0 = x0
        pdot0 = matvec(R0, v0)

        def samples(delta):
            R = R0 @ so3.exp(delta[6:9])
            x = (R, p0 + delta[:3], tmatvec(R, pdot0 + delta[3:6]), w0 + delta[9:])
            carry, out = fn(static, arrays, x, refs, None)
            return (out.p, out.pdot, out.R, out.Omega), (carry.status, carry.stop, out.R, out.f, out.tau)

        jacobian, nominal = jax.jacfwd(samples, has_aux=True)(jnp.zeros(12))
        return nominal, jacobian

    return jax.jit(flown, static_argnums=0)


@dataclasses.dataclass(frozen=True)
class Variational:
    """A flight's sensitivity to its start: J[k, b] (N + 1, B, 12, 12) = d(state at control
    sample k) / d(start), in the error coordinates (dp, dp' in the world frame; dtheta with
    R Exp(dtheta) and dOmega in the body frame); each run's status and stop sample (rmp.sim.result),
    and its applied thrust f (N + 1, B) and torque tau (N + 1, B, 3)."""

    J: np.ndarray
    status: np.ndarray
    stop: np.ndarray
    f: np.ndarray
    tau: np.ndarray


def start_jacobian(flight: Flight, x0: State, refs: Reference) -> Variational:
    """The flight's :class:`Variational` by jax.jacfwd through the compiled flight (the same
    start tangent for every run: the runs are independent)."""
    B = len(flight.gains)
    record = dataclasses.replace(flight, opts=dataclasses.replace(flight.opts, record=True))
    static, arrays = _split(record, B, differentiated=True)
    x = tuple(np.asarray(a) for a in (x0.R, x0.p, x0.v, x0.Omega))
    (status, stop, R, f, tau), (dp, dpdot, dR, dw) = interruptible(
        lambda *a: _start_jacobian_function()(_Static(static), *a), arrays, x, _reference_arrays(refs, flight)
    )
    n = flight.N + 1  # a padded scan's samples past the horizon dropped
    dp, dpdot, dR, dw, R, f, tau = (np.asarray(a)[:n] for a in (dp, dpdot, dR, dw, R, f, tau))
    dR = np.einsum("kbji,kbjlm->kbmil", R, dR)  # R^T dR, tangent m before (i, l)
    dtheta = np.swapaxes(so3.vee(dR), 2, 3)
    J = np.concatenate([dp, dpdot, dtheta, dw], axis=2)
    return Variational(J, np.asarray(status), np.asarray(stop), np.asarray(f), np.asarray(tau))


def jax_flight(flight: Flight, x0: State, refs: Reference, draws):
    """(how the runs ended, their series) of the flight, as rmp.sim.engine's numpy loop returns them."""
    B = len(flight.gains)
    size = padded(B)
    static, arrays = _split(flight, size)
    x = tuple(_pad(a, size) for a in (x0.R, x0.p, x0.v, x0.Omega, x0.rotors))
    ref = _reference_arrays(refs, flight)
    d = None if draws is None else _along(np.moveaxis(_pad(draws, size), 1, 0), flight.last + 1)
    key = _Static(static)
    ended, samples = interruptible(program(key, (arrays, x, ref, d)), arrays, x, ref, d)
    ended = Ended(
        np.asarray(ended.status)[:B],
        np.asarray(ended.stop)[:B],
        {k: np.asarray(v)[:B] for k, v in ended.metrics.items()},
    )
    series = (
        None
        if samples is None
        else [None if a is None else np.moveaxis(np.asarray(a), 0, 1)[:B, : flight.N + 1] for a in samples]
    )
    return ended, series
