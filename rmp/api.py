"""rmp from Python, e.g. in a notebook: compose a config, fly it, get a DataFrame and a figure.

    from rmp import api
    flights = api.fly("experiment=inexact", "gains.kq=5")   # both laws, as rmp simulate flies them
    frame = flights.to_pandas()                            # one row per control sample and law
    fig = flights.plot()                                   # the paper's figure of these runs

Overrides are the command line's (Hydra's grammar); bad input raises rmp.errors.UserError
with the message the command line prints.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import pandas as pd

from rmp.config.compose import compose, simulate_configs
from rmp.config.schema import RmpConfig
from rmp.errors import UserError
from rmp.output import files, provenance
from rmp.output.plots import load_experiment, paper_figure
from rmp.output.tables import Stage, run_stem, write_outputs
from rmp.studies.runs import simulate

__all__ = ["Flights", "config", "fly", "rotorpy_controller", "rotorpy_maze"]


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
    """The resolved, typed and checked config of ``overrides``, as ``rmp config`` prints it."""
    return compose(_overrides(overrides))


@dataclass(frozen=True)
class Flights:
    """The runs of one :func:`fly`: their configs, and the outputs ``rmp simulate`` writes."""

    configs: tuple[RmpConfig, ...]
    overrides: tuple[str, ...]
    stage: Stage

    @property
    def laws(self) -> list[str]:
        return list(self.stage.frames)

    def to_pandas(self) -> pd.DataFrame:
        """Every control sample of every run: law, t, q_*, pos_err, vel_err, u_norm, f, v_*,
        omega_*, tau_*, r11..r33 (docs/outputs.md gives the units), in full precision."""
        parts = [frame.assign(law=law) for law, frame in self.stage.frames.items()]
        table = pd.concat(parts, ignore_index=True)
        return table[["law", *[c for c in table.columns if c != "law"]]]

    def summary(self) -> pd.DataFrame:
        """One row per run: status, RMS / max / final position error, effort."""
        return self.stage.printed["runs"]

    def plot(self, log_errors: bool = False, fig=None, ax=None):
        """The paper's figure (Fig. 2 / 3) of these runs, as a matplotlib Figure of its own (pyplot's
        current figure is left alone); drawn into ``fig`` or into ``ax``, five axes (trajectory,
        position, velocity, torque, thrust), when given, as python-control's plots take them."""
        if ax is not None and len(list(ax)) != 5:
            raise UserError("ax must be five axes: trajectory, position, velocity, torque, thrust")
        data = load_experiment(files.DATA, run_stem(self.configs[0]), self.stage.outputs)
        return paper_figure(data, log_errors, fig=fig, axes=None if ax is None else list(ax))

    def save(self, out: Path) -> list[Path]:
        """Write what ``rmp simulate --out OUT`` writes (``rmp plot OUT`` draws it)."""
        if out is None:
            raise UserError("Flights.save needs a folder, e.g. flights.save('outputs/run')")
        out = files.ensure_folder(_path(out, "out"))
        command = ["rmp.api.fly", *self.overrides]
        return write_outputs(
            out, self.stage.outputs | provenance.output(self.stage.outputs, command, self.overrides)
        )


def fly(*overrides: str, gains: Optional[Path] = None, config: Optional[Path] = None, **keys) -> Flights:
    """Fly the closed loop of ``overrides``, as ``rmp simulate OVERRIDES [--gains G] [--config C]``:
    with no ``controller=`` override, both of the paper's laws. Keyword arguments are overrides
    too: fly(experiment="inexact", controller="preconditioned"), fly(**{"gains.kq": 5})."""
    overrides = overrides + tuple(f"{k}={_value(v)}" for k, v in keys.items())
    cfgs, used, notes = simulate_configs(
        _overrides(overrides), _path(gains, "gains"), _path(config, "config")
    )
    for note in notes:  # an override that wins over the gains file's context
        warnings.warn(note, stacklevel=2)
    return Flights(tuple(cfgs), tuple(used), simulate(cfgs))


def rotorpy_controller(quad_params: dict, *overrides: str, trajectory=None, duration: Optional[float] = None):
    """The law of ``overrides`` (its field X, gains and limits) as a rotorpy controller for the
    vehicle ``quad_params`` (rotorpy's parameter dict): fly it with
    ``Multirotor(quad_params, control_abstraction="cmd_ctbm")`` (docs/vehicle.md).
    ``trajectory``: the rotorpy trajectory object it will track (its ``update(t)``, for
    ``duration`` seconds, or a min-snap's own end): X is then its tube field (the ``field.*``
    keys of conf/field/tube.yaml) and the law takes the trajectory's yaw (controller.heading=yaw),
    unless ``overrides`` say otherwise (docs/trajectories.md)."""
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
        trajectory.update, float(end), float(cfg.trajectory.knot_dt), type(trajectory).__name__
    )
    maze = build_maze(cfg)
    return RmpController(
        build_controller(cfg, world_field(cfg, maze, reference)), build_gains(cfg), quad_params
    )


def rotorpy_maze(*overrides: str):
    """(trajectory, world, initial state) of the experiment of ``overrides`` for rotorpy: its
    reference on the control grid, the maze as a World (walls as blocks of plant.wall), and its
    start q0 with the rotors at ``vehicle``'s hover speed."""
    from rmp.flights.experiment import Experiment, vehicle_of
    from rmp.sim.engine import SimOptions, control_grid
    from rmp.sim.multirotor import ReferenceTrajectory, maze_world, rotorpy_start, vehicle_params

    cfg = compose(_overrides(overrides) + ["sim.engine=numpy"])
    experiment = Experiment.build(cfg)
    opts = SimOptions(period=1.0 / cfg.sim.control_rate)  # the whole reference, whatever sim.duration
    refs = experiment.curve.sample(control_grid(experiment.curve.t_f, opts))
    start = rotorpy_start(experiment.start(experiment.gains), 0, vehicle_params(*vehicle_of(cfg)))
    return ReferenceTrajectory(refs, opts.period), maze_world(experiment.maze, cfg.plant.wall), start
