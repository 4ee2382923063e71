"""rmp from Python, e.g. in a notebook: describe an experiment, fly it, get a DataFrame and a
figure (docs/api.md; the reference of every name: docs/reference.md).

    from rmp import api
    experiment = api.Experiment("inexact", duration=5.0)
    flights = experiment.fly(api.Controller("preconditioned", lam=2.0, gains={"kq": 5.0}))
    frame = flights.to_pandas()                            # one row per control sample and law
    fig = flights.plot()                                   # the paper's figure of these runs

The objects become the command line's overrides, so they are checked as the command line
checks them; ``api.fly("experiment=inexact", "gains.kq=5")`` is the shortcut in that grammar.
Bad input raises rmp.errors.UserError with the message the command line prints.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Mapping, NamedTuple, Optional, Sequence

import pandas as pd

from rmp.config.compose import compose
from rmp.config.saved import simulate_configs
from rmp.config.schema import RmpConfig
from rmp.config.values import plain
from rmp.errors import UserError
from rmp.infra.runs import simulate
from rmp.output import files, provenance
from rmp.output.plots import load_experiment, paper_figure
from rmp.output.style import finish
from rmp.output.tables import Stage, run_stem, write_outputs

__all__ = [
    "Controller",
    "Experiment",
    "Flights",
    "Vehicle",
    "config",
    "fly",
    "rotorpy_controller",
    "rotorpy_maze",
]


def _overrides(overrides: tuple) -> list[str]:
    """The overrides as the command line takes them: KEY=VALUE strings, nothing else."""
    bad = [o for o in overrides if not isinstance(o, str)]
    if bad:
        raise UserError(
            f"overrides are KEY=VALUE strings, e.g. api.fly('gains.kq=5'); got {bad[0]!r:.80} "
            f"({type(bad[0]).__name__})"
        )
    return list(overrides)


def _value(value) -> str:
    """A keyword argument's value in the override grammar: numbers and names as they are, lists
    as [a,b]."""
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(_value(v) for v in value) + "]"
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, (int, float, str)):
        return repr(float(value)) if isinstance(value, float) else str(value)
    raise UserError(
        f"a keyword override takes numbers, names or lists; got {value!r:.80} ({type(value).__name__})"
    )


def _path(value, name: str) -> Optional[Path]:
    if value is None or isinstance(value, (str, Path)):
        return None if value is None else Path(value)
    raise UserError(
        f"{name} must be a path (str or pathlib.Path); got {value!r:.80} ({type(value).__name__})"
    )


def config(*overrides: str) -> RmpConfig:
    """The resolved, typed and checked config of ``overrides``, as ``rmp config`` prints it.

    Parameters
    ----------
    *overrides : str
        KEY=VALUE overrides in Hydra's grammar, e.g. ``"controller=preconditioned"``.

    Returns
    -------
    RmpConfig
        The typed config (rmp.config.schema), every value checked.
    """
    return compose(_overrides(overrides))


def _keys(pairs: Mapping[str, object]) -> list[str]:
    return [f"{key}={_value(value)}" for key, value in pairs.items() if value is not None]


@dataclass(frozen=True)
class Controller:
    """A tracking law and its keys (conf/controller/, docs/closed-loop.md).

    Parameters
    ----------
    law : str
        ``euclidean`` (Lee et al.), ``preconditioned`` (Sections IV-A and V) or ``hybrid``
        (Euclidean, then preconditioned once the errors are small).
    lam : float, optional
        λ of μ = λX, for the preconditioned and hybrid laws (default: the config's, 1).
    form : str, optional
        The form of the preconditioning term: ``section5`` (the experiments), ``full`` or
        ``se3`` (docs/se3.md).
    tensor : str, optional
        ``exact`` (the corrected Lemma) or ``as_printed`` (docs/erratum.md).
    heading : str, optional
        ``paper`` (b1_d from e1 x b3) or ``yaw`` (the reference's yaw).
    gains : dict, optional
        Any of ``kR``, ``kq``, ``kv``, ``kOmega``; the others are the paper's for the experiment
        and law.
    """

    law: str = "preconditioned"
    lam: Optional[float] = None
    form: Optional[str] = None
    tensor: Optional[str] = None
    heading: Optional[str] = None
    gains: Optional[Mapping[str, float]] = None

    def overrides(self) -> list[str]:
        """The command line's overrides of this controller.

        Returns
        -------
        list of str
            ``controller=LAW``, then each key given.
        """
        keys = {"controller.lam": self.lam, "controller.form": self.form, "controller.tensor": self.tensor}
        keys |= {"controller.heading": self.heading}
        gains = {f"gains.{k}": v for k, v in dict(self.gains or {}).items()}
        return _keys({"controller": self.law} | keys | gains)


@dataclass(frozen=True)
class Vehicle:
    """What flies the controller (docs/vehicle.md).

    Parameters
    ----------
    name : str
        ``ideal`` (the paper's rigid body, Section IV-B), or rotorpy's ``hummingbird`` or
        ``crazyflie``.
    plant : str
        For a rotorpy vehicle: ``multirotor`` (its model in rmp's engines) or ``rotorpy``
        (rotorpy's own simulator).
    params : dict, optional
        The vehicle's parameters changed, e.g. ``{"mass": 0.6}`` (rotorpy's names).
    wind : sequence of float, optional
        A constant wind [m/s], world frame.
    """

    name: str = "ideal"
    plant: str = "multirotor"
    params: Optional[Mapping[str, float]] = None
    wind: Optional[Sequence[float]] = None

    def overrides(self) -> list[str]:
        """The command line's overrides of this vehicle.

        Returns
        -------
        list of str
            ``plant=ideal``, or the plant, the vehicle and each key given.
        """
        if self.name == "ideal":
            if self.params or self.wind is not None:
                raise UserError(
                    "Vehicle('ideal') is the paper's body: params and wind are for a multirotor "
                    "(Vehicle('hummingbird') or Vehicle('crazyflie'))"
                )
            return ["plant=ideal"]
        params = {f"+vehicle.params.{k}": v for k, v in dict(self.params or {}).items()}
        wind = {"plant.wind": None if self.wind is None else list(self.wind)}
        return _keys({"plant": self.plant, "vehicle": self.name} | params | wind)


@dataclass(frozen=True)
class Experiment:
    """What is flown: a reference, a world and a vehicle (docs/experiment.md).

    Parameters
    ----------
    name : str
        ``exact`` (an integral curve of the maze field X, Section V-A) or ``inexact`` (a curve
        that is not one, Section V-B).
    trajectory : str, optional
        Fly a trajectory instead of the maze's reference: ``circle``, ``lissajous``,
        ``minsnap``, ``waypoints`` or ``csv``, with X built from it (``field=tube``,
        docs/trajectories.md).
    vehicle : Vehicle
        What flies (default: the paper's body).
    duration : float, optional
        Fly only the first ``duration`` seconds [s].
    engine : str, optional
        ``jax`` (the default), ``numpy`` or ``scipy``.
    extra : tuple of str
        Any other key, as the command line takes it, e.g. ``("field.v0=0.6",)``.
    """

    name: str = "exact"
    trajectory: Optional[str] = None
    vehicle: Vehicle = field(default_factory=Vehicle)
    duration: Optional[float] = None
    engine: Optional[str] = None
    extra: tuple[str, ...] = ()

    def overrides(self, controller: Optional[Controller] = None) -> list[str]:
        """The command line's overrides of this experiment flown by ``controller``.

        Parameters
        ----------
        controller : Controller, optional
            The law; None: both of the paper's laws, each at its gains.

        Returns
        -------
        list of str
            The overrides, in the order the command line would apply them.
        """
        keys = {"experiment": self.name, "trajectory": self.trajectory}
        keys |= {"field": None if self.trajectory is None else "tube"}
        keys |= {"sim.duration": self.duration, "sim.engine": self.engine}
        laws = [] if controller is None else controller.overrides()
        return _keys(keys) + self.vehicle.overrides() + laws + _overrides(self.extra)

    def config(self, controller: Optional[Controller] = None) -> RmpConfig:
        """The typed, checked config of this experiment flown by ``controller``.

        Parameters
        ----------
        controller : Controller, optional
            The law (default: the preconditioned law, the config's default).

        Returns
        -------
        RmpConfig
            As :func:`config` returns it.
        """
        return config(*self.overrides(controller))

    def fly(self, controller: Optional[Controller] = None) -> Flights:
        """Fly ``controller``, as ``rmp simulate`` flies these overrides.

        Parameters
        ----------
        controller : Controller, optional
            The law; None: both of the paper's laws, each at its gains.

        Returns
        -------
        Flights
            The runs, with ``to_pandas()``, ``summary()``, ``plot()`` and ``save()``.
        """
        return fly(*self.overrides(controller))


@dataclass(frozen=True)
class Flights:
    """The runs of one :func:`fly`: their configs, and the outputs ``rmp simulate`` writes.

    Parameters
    ----------
    configs : tuple of RmpConfig
        One config per law flown.
    overrides : tuple of str
        The overrides composed (a gains file's included).
    stage : Stage
        The outputs, as ``rmp simulate`` writes them (rmp.output.tables).
    """

    configs: tuple[RmpConfig, ...]
    overrides: tuple[str, ...]
    stage: Stage

    @property
    def laws(self) -> list[str]:
        """The laws flown, in order."""
        return list(self.stage.frames)

    def to_pandas(self) -> pd.DataFrame:
        """Every control sample of every run, in full precision.

        Returns
        -------
        pandas.DataFrame
            Columns law, t, q_*, pos_err, vel_err, u_norm, f, v_*, omega_*, tau_*, r11..r33
            (docs/outputs.md gives the units).
        """
        parts = [frame.assign(law=law) for law, frame in self.stage.frames.items()]
        table = pd.concat(parts, ignore_index=True)
        return table[["law", *[c for c in table.columns if c != "law"]]]

    def summary(self) -> pd.DataFrame:
        """The table ``rmp simulate`` prints.

        Returns
        -------
        pandas.DataFrame
            One row per run: status, RMS / max / final position error, effort.
        """
        (table,) = self.stage.printed.values()  # titled with the experiment, plant and vehicle
        return table

    def plot(self, log_errors: bool = False, fig=None, ax=None):
        """The paper's figure (Fig. 2 / 3) of these runs; pyplot's current figure is left alone.

        Parameters
        ----------
        log_errors : bool
            The error panels on a log scale.
        fig : matplotlib.figure.Figure, optional
            Draw into this figure.
        ax : sequence of five matplotlib Axes, optional
            Draw into these: trajectory, position, velocity, torque, thrust.

        Returns
        -------
        matplotlib.figure.Figure
            The figure drawn.
        """
        from matplotlib.axes import Axes
        from matplotlib.figure import Figure

        if fig is not None and not isinstance(fig, Figure):
            raise UserError(f"fig must be a matplotlib Figure; got {fig!r:.80} ({type(fig).__name__})")
        try:  # a list, a tuple or pyplot's array of axes
            axes = list(ax) if ax is not None and not isinstance(ax, (str, Axes)) else ax
        except TypeError:
            axes = ax
        if ax is not None and not (
            isinstance(axes, list) and len(axes) == 5 and all(isinstance(a, Axes) for a in axes)
        ):
            raise UserError("ax must be five axes: trajectory, position, velocity, torque, thrust")
        configs = {cfg.controller.name: plain(cfg) for cfg in self.configs}
        data = load_experiment(files.DATA, run_stem(self.configs[0]), self.stage.outputs, configs)
        return finish(paper_figure(data, log_errors, fig=fig, axes=axes))

    def save(self, out: Path, force: bool = False) -> list[Path]:
        """Write what ``rmp simulate --out OUT`` writes (``rmp plot OUT`` draws it).

        Parameters
        ----------
        out : str or pathlib.Path
            The folder: not '', and empty or one these flights (or rmp simulate) wrote, as --out.
        force : bool
            Write among other files, as --force.

        Returns
        -------
        list of pathlib.Path
            The files written.
        """
        if out is None:
            raise UserError("Flights.save needs a folder, e.g. flights.save('outputs/run')")
        _path(out, "out")
        command = [files.API_COMMAND, *self.overrides]
        try:
            out = files.output_folder(str(out), "simulate", force)
            meta = provenance.output(self.stage.outputs, command, self.overrides)
            return write_outputs(out, self.stage.outputs | meta)
        finally:
            files.confine(None)  # the folder's rule is save's, not the rest of the process's


def fly(*overrides: str, gains: Optional[Path] = None, config: Optional[Path] = None, **keys) -> Flights:
    """Fly the closed loop of ``overrides``, as ``rmp simulate OVERRIDES [--gains G] [--config C]``.

    Parameters
    ----------
    *overrides : str
        KEY=VALUE overrides; with no ``controller=``, both of the paper's laws fly.
    gains : str or pathlib.Path, optional
        A gains file (``rmp sweep``'s best_*.yaml): its experiment, law, λ and gains.
    config : str or pathlib.Path, optional
        A saved config, or a folder of them, flown again.
    **keys
        More overrides: ``fly(experiment="inexact")``, ``fly(**{"gains.kq": 5})``.

    Returns
    -------
    Flights
        The runs.
    """
    overrides = overrides + tuple(f"{k}={_value(v)}" for k, v in keys.items())
    cfgs, used, notes = simulate_configs(
        _overrides(overrides), _path(gains, "gains"), _path(config, "config")
    )
    for note in notes:  # an override that wins over the gains file's context
        warnings.warn(note, stacklevel=2)
    return Flights(tuple(cfgs), tuple(used), simulate(cfgs))


def rotorpy_controller(quad_params: dict, *overrides: str, trajectory=None, duration: Optional[float] = None):
    """The law of ``overrides`` (its field X, gains and limits) as a rotorpy controller.

    Parameters
    ----------
    quad_params : dict
        rotorpy's parameters of the vehicle; fly it with
        ``Multirotor(quad_params, control_abstraction="cmd_ctbm")`` (docs/vehicle.md).
    *overrides : str
        KEY=VALUE overrides of the law, its gains and limits.
    trajectory : rotorpy trajectory, optional
        The trajectory it will track (its ``update(t)``): X is then its tube field (the
        ``field.*`` keys of conf/field/tube.yaml) and the law takes its yaw
        (controller.heading=yaw), unless ``overrides`` say otherwise (docs/trajectories.md).
    duration : float, optional
        How long ``trajectory`` is flown [s] (a min-snap's own end by default).

    Returns
    -------
    rmp.sim.multirotor.RmpController
        rotorpy's controller interface: ``update(t, state, flat_output)``.
    """
    from rmp.flights.experiment import build_controller, build_field, build_gains, build_maze, world_field
    from rmp.sim.multirotor import RmpController

    if trajectory is None:
        cfg = compose(_overrides(overrides))
        ctrl = build_controller(cfg, build_field(cfg, "field", build_maze(cfg)))
        return RmpController(ctrl, build_gains(cfg), quad_params)
    from rmp.world.trajectory import from_flat_outputs

    # trajectory=circle stands for the object handed over: the adapter never builds a reference
    cfg = compose(["trajectory=circle", "field=tube", "controller.heading=yaw", *_overrides(overrides)])
    end = duration if duration is not None else getattr(trajectory, "t_keyframes", [None])[-1]
    if end is None:
        raise UserError(
            f"rotorpy_controller: a {type(trajectory).__name__} has no end; "
            "say how long it is flown (duration=...)"
        )
    reference = from_flat_outputs(
        trajectory.update, float(end), cfg.trajectory.knot_dt, type(trajectory).__name__
    )
    maze = build_maze(cfg)
    return RmpController(
        build_controller(cfg, world_field(cfg, maze, reference)), build_gains(cfg), quad_params
    )


class RotorpyMaze(NamedTuple):
    """An experiment as rotorpy takes it: the reference, the maze, the start."""

    trajectory: Any
    world: Any
    start: dict


def rotorpy_maze(*overrides: str) -> RotorpyMaze:
    """The experiment of ``overrides`` as rotorpy takes it.

    Parameters
    ----------
    *overrides : str
        KEY=VALUE overrides of the experiment.

    Returns
    -------
    RotorpyMaze
        (trajectory, world, start): the reference on the control grid, the maze as a
        World (walls as blocks of plant.wall), and the start q0 with the rotors at the
        vehicle's hover speed.
    """
    from rmp.flights.experiment import Experiment, vehicle_of
    from rmp.sim.engine import SimOptions, control_grid
    from rmp.sim.multirotor import ReferenceTrajectory, maze_world, rotorpy_start, vehicle_params

    cfg = compose(_overrides(overrides) + ["sim.engine=numpy"])
    experiment = Experiment.build(cfg)
    opts = SimOptions(period=1.0 / cfg.sim.control_rate)  # the whole reference, whatever sim.duration
    refs = experiment.curve.sample(control_grid(experiment.curve.t_f, opts))
    start = rotorpy_start(experiment.start(experiment.gains), 0, vehicle_params(*vehicle_of(cfg)))
    world = maze_world(experiment.maze, cfg.plant.wall)
    return RotorpyMaze(ReferenceTrajectory(refs, opts.period), world, start)
