"""The config schema: one structured config (dataclasses, registered in Hydra's ConfigStore) per
group, so that composition rejects unknown keys (typos and ``+key`` additions alike) and values
of the wrong type, naming the key; the fixed choices are enums. Composition turns the result
into these dataclasses (``OmegaConf.to_object``) and rmp.config.validate checks the values and
the rules between them, once: every layer above receives this typed config.

A field node (``field``, ``alt_field``) is the maze field (``MazeFieldConfig``'s keys, checked
by validate), the tube field of a reference (``TubeFieldConfig``'s) or a user's ``_target_``
with keyword arguments of the user's choosing, so it is a plain mapping here.
"""

from __future__ import annotations

from dataclasses import dataclass
from dataclasses import field as dc_field
from enum import StrEnum
from typing import Any, Dict, List, Optional

from omegaconf import MISSING

SCHEMA_NAME = "rmp_schema"


class LawName(StrEnum):  # the members' names are their values: the YAML rmp writes shows the value
    euclidean = "euclidean"
    preconditioned = "preconditioned"
    hybrid = "hybrid"


class Form(StrEnum):
    section5 = "section5"
    full = "full"
    se3 = "se3"


class Tensor(StrEnum):
    exact = "exact"
    as_printed = "as_printed"


class OmegaD(StrEnum):
    finite_difference = "finite_difference"
    analytic = "analytic"
    autodiff = "autodiff"
    none = "none"


class Engine(StrEnum):
    jax = "jax"
    numpy = "numpy"
    scipy = "scipy"


class PlantKind(StrEnum):
    ideal = "ideal"
    rotorpy = "rotorpy"
    multirotor = "multirotor"


class Peer(StrEnum):
    own = "own"
    matched = "matched"


class VehicleName(StrEnum):
    hummingbird = "hummingbird"
    crazyflie = "crazyflie"


class TorqueInput(StrEnum):
    moment = "moment"
    acceleration = "acceleration"


class ReferenceField(StrEnum):
    field = "field"
    alt_field = "alt_field"


class TrajectoryKind(StrEnum):
    maze = "maze"
    circle = "circle"
    lissajous = "lissajous"
    minsnap = "minsnap"
    waypoints = "waypoints"
    csv = "csv"


class Heading(StrEnum):
    paper = "paper"
    yaw = "yaw"


class YawMode(StrEnum):
    zero = "zero"
    sinusoid = "sinusoid"
    forward = "forward"


class Attitude(StrEnum):
    identity = "identity"
    heading = "heading"
    desired = "desired"


class Velocity(StrEnum):
    zero = "zero"
    reference = "reference"


class Rates(StrEnum):
    zero = "zero"
    desired = "desired"


class Effort(StrEnum):
    thrust_and_torque = "thrust_and_torque"
    torque = "torque"


class Protocol(StrEnum):
    paired = "paired"
    own_gains = "own_gains"


class BandMode(StrEnum):
    paired = "paired"
    sum = "sum"
    fixed = "fixed"


class Design(StrEnum):
    lhs = "lhs"
    sobol = "sobol"


class DiagnoseGains(StrEnum):
    same = "same"
    own = "own"


class Objective(StrEnum):
    paper = "paper"
    tracking = "tracking"


class Blend(StrEnum):
    normalized = "normalized"
    sum = "sum"


@dataclass
class MazeConfig:
    z_min: float = MISSING
    z_max: float = MISSING
    walls: List[List[float]] = MISSING
    centre_line: List[List[float]] = MISSING
    boxes: List[List[float]] = MISSING


@dataclass
class MazeFieldConfig:
    """The maze field's keys (Section V-A), for validate; a field node itself is a mapping."""

    kind: str = "maze"
    v0: float = MISSING
    alpha: float = MISSING
    s_bar: float = MISSING
    l: float = MISSING
    gamma: float = MISSING
    sigma: float = MISSING
    gate_width: float = MISSING
    gates: List[List[float]] = MISSING
    offsets: List[float] = MISSING
    wave_amplitude: float = MISSING
    wave_omega: float = MISSING
    wave_phase: float = MISSING
    saturation: float = MISSING
    saturation_order: int = MISSING
    blend: Blend = MISSING
    eps: float = MISSING


@dataclass
class TubeFieldConfig:
    """The keys of a field built from the reference (docs/trajectories.md), for validate."""

    kind: str = "tube"
    radius: Optional[float] = MISSING
    gain: float = MISSING
    speed: float = MISSING
    shift: List[float] = MISSING
    extend: float = MISSING


@dataclass
class TrajectoryConfig:
    """Where the reference comes from (docs/trajectories.md): the maze's integral curves, one of
    rotorpy's trajectory classes, waypoints or a CSV; each kind's keys, the others null."""

    kind: TrajectoryKind = MISSING
    duration: Optional[float] = None
    knot_dt: Optional[float] = None
    yaw: Optional[YawMode] = None
    center: Optional[List[float]] = None
    radius: Optional[List[float]] = None
    freq: Optional[List[float]] = None
    A: Optional[float] = None
    B: Optional[float] = None
    a: Optional[float] = None
    b: Optional[float] = None
    delta: Optional[float] = None
    x_offset: Optional[float] = None
    y_offset: Optional[float] = None
    height: Optional[float] = None
    points: Optional[List[Any]] = None  # (n, 3), checked by validate (ints as floats)
    times: Optional[List[float]] = None
    v_avg: Optional[float] = None
    velocity: Optional[List[Any]] = None  # (2, 3)
    path: Optional[str] = None


@dataclass
class ReferenceConfig:
    p0: List[float] = MISSING
    p_end: List[float] = MISSING
    end_radius: float = MISSING
    t_max: float = MISSING
    rtol: float = MISSING
    atol: float = MISSING
    csv_dt: float = MISSING
    quiver_step: float = MISSING
    quiver_z: float = MISSING


@dataclass
class InitialConfig:
    offset: List[float] = MISSING
    attitude: Attitude = MISSING
    velocity: Velocity = MISSING
    rates: Rates = MISSING


@dataclass
class ExperimentConfig:
    name: str = MISSING
    reference_field: ReferenceField = MISSING
    initial: InitialConfig = dc_field(default_factory=InitialConfig)


@dataclass
class SwitchConfig:
    q_on: float = MISSING
    q_off: float = MISSING
    v_on: float = MISSING
    v_off: float = MISSING
    ramp: float = MISSING


@dataclass
class ControllerConfig:
    """Every law's keys; those a law does not use stay null (rmp.control.laws.REGISTRY)."""

    name: LawName = MISSING
    omega_d: OmegaD = OmegaD.finite_difference
    form: Optional[Form] = None  # of the preconditioning term; the law is ``name``
    lam: Optional[float] = None
    tensor: Optional[Tensor] = None
    switch: Optional[SwitchConfig] = None
    rotation: Optional[float] = None
    heading: Heading = Heading.paper
    max_misalignment: Optional[float] = 45.0


@dataclass
class GainsConfig:
    kR: float = MISSING
    kq: float = MISSING
    kv: float = MISSING
    kOmega: float = MISSING


@dataclass
class SaturationConfig:
    f_min: float = MISSING
    f_max: float = MISSING
    tau_max: float = MISSING


@dataclass
class BodyConfig:
    inertia: List[float] = MISSING
    torque_input: TorqueInput = MISSING


@dataclass
class PlantConfig:
    kind: PlantKind = MISSING
    aero: bool = True
    wind: List[float] = dc_field(default_factory=lambda: [0.0, 0.0, 0.0])
    mocap: Optional[List[float]] = None
    seed: int = 0
    wall: float = 0.005
    rtol: float = 1.0e-3
    atol: float = 1.0e-6
    peer: Optional[Peer] = None


@dataclass
class VehicleConfig:
    name: VehicleName = MISSING
    params: Dict[str, float] = dc_field(default_factory=dict)


@dataclass
class SimConfig:
    control_rate: float = MISSING
    substeps: int = MISSING
    engine: Engine = MISSING
    duration: Optional[float] = None
    bound: float = MISSING
    body_radius: float = MISSING
    rtol: float = MISSING
    atol: float = MISSING
    max_memory_gb: float = 4.0
    max_plant_steps: float = 1.0e8
    horizon_block: int = 0


@dataclass
class SuccessConfig:
    final_tol: float = MISSING
    settle_time: float = MISSING
    settle_tol: float = MISSING
    settle_att_tol: float = MISSING
    body_radius: float = MISSING


@dataclass
class SweepConfig:
    grid: Dict[str, Any] = dc_field(default_factory=dict)  # axes in Hydra's sweep syntax, parsed by the sweep
    chunk_size: int = MISSING
    max_runs: int = 1_000_000
    effort: Effort = MISSING
    success: SuccessConfig = dc_field(default_factory=SuccessConfig)


@dataclass
class LambdaStudyConfig:
    curve: Any = MISSING  # Hydra's sweep syntax, parsed by the study
    joint: Any = MISSING
    chunk_size: int = MISSING


@dataclass
class NoiseConfig:
    position: float = MISSING
    velocity: float = MISSING
    rates: float = MISSING
    attitude: float = MISSING


@dataclass
class RobustnessConfig:
    samples: int = MISSING
    seed: int = MISSING
    protocol: Protocol = MISSING
    lams: List[float] = MISSING
    controllers: List[LawName] = MISSING
    omega_d: List[OmegaD] = dc_field(default_factory=lambda: [OmegaD.finite_difference])
    offset_radius: float = MISSING
    mass: float = MISSING
    inertia: float = MISSING
    force: float = MISSING
    noise: NoiseConfig = dc_field(default_factory=NoiseConfig)
    chunk_size: int = MISSING


@dataclass
class SensitivityConfig:
    samples: int = MISSING
    seed: int = MISSING
    method: Design = MISSING
    lams: List[float] = MISSING
    engine: Engine = MISSING
    horizon_block: int = MISSING
    share: float = MISSING
    ranges: Dict[str, Any] = dc_field(default_factory=dict)  # KEY: [low, high], nested by section


@dataclass
class GeodesicsConfig:
    lams: List[float] = MISSING
    starts: int = MISSING
    seed: int = MISSING
    margin: float = MISSING
    angles: List[float] = MISSING
    length: float = MISSING
    spacing: float = MISSING
    rtol: float = MISSING
    atol: float = MISSING


@dataclass
class StabilityConfig:
    lams: List[float] = MISSING
    window: float = MISSING


@dataclass
class TasksConfig:
    count: int = MISSING
    seed: int = MISSING
    families: List[str] = MISSING
    lams: List[float] = MISSING
    duration: float = MISSING
    inexact_share: float = MISSING
    shift: float = MISSING
    speed_error: float = MISSING
    offset: float = MISSING
    holdout: float = MISSING
    measure: str = MISSING
    chunk_size: int = MISSING
    horizon_block: int = MISSING


@dataclass
class StudyConfig:
    lam: LambdaStudyConfig = dc_field(default_factory=LambdaStudyConfig)
    robustness: RobustnessConfig = dc_field(default_factory=RobustnessConfig)
    sensitivity: SensitivityConfig = dc_field(default_factory=SensitivityConfig)
    geodesics: GeodesicsConfig = dc_field(default_factory=GeodesicsConfig)
    stability: StabilityConfig = dc_field(default_factory=StabilityConfig)
    tasks: TasksConfig = dc_field(default_factory=TasksConfig)


@dataclass
class DiagnoseConfig:
    dt: float = MISSING
    gains: DiagnoseGains = MISSING
    tol: float = MISSING
    simulate: bool = MISSING


@dataclass
class TieConfig:
    position: float = MISSING
    velocity: float = MISSING
    relative: float = MISSING


@dataclass
class CompareConfig:
    lams: List[float] = MISSING
    tensors: List[Tensor] = MISSING
    gain_sets: List[str] = MISSING
    band: BandMode = MISSING
    refine: int = MISSING
    tie: TieConfig = dc_field(default_factory=TieConfig)
    practical: float = MISSING
    transient_tol: float = MISSING
    fit_window: List[float] = MISSING


@dataclass
class TuneBoundsConfig:
    gains: List[float] = MISSING
    lam: List[float] = MISSING


@dataclass
class SmoothConfig:
    peak: float = MISSING
    position: float = MISSING
    attitude: float = MISSING
    clearance: float = MISSING


@dataclass
class TuneConfig:
    lam: bool = MISSING
    iterations: int = MISSING
    bounds: TuneBoundsConfig = dc_field(default_factory=TuneBoundsConfig)
    smooth: SmoothConfig = dc_field(default_factory=SmoothConfig)
    penalty: float = MISSING
    objective: Objective = MISSING
    tracking_weight: float = MISSING


@dataclass
class RmpConfig:
    """The whole composed config (conf/config.yaml)."""

    maze: MazeConfig = dc_field(default_factory=MazeConfig)
    field: Any = MISSING
    alt_field: Any = MISSING
    reference: ReferenceConfig = dc_field(default_factory=ReferenceConfig)
    trajectory: TrajectoryConfig = dc_field(default_factory=TrajectoryConfig)
    experiment: ExperimentConfig = dc_field(default_factory=ExperimentConfig)
    controller: ControllerConfig = dc_field(default_factory=ControllerConfig)
    gains: GainsConfig = dc_field(default_factory=GainsConfig)
    saturation: SaturationConfig = dc_field(default_factory=SaturationConfig)
    body: BodyConfig = dc_field(default_factory=BodyConfig)
    plant: PlantConfig = dc_field(default_factory=PlantConfig)
    vehicle: VehicleConfig = dc_field(default_factory=VehicleConfig)
    sim: SimConfig = dc_field(default_factory=SimConfig)
    sweep: SweepConfig = dc_field(default_factory=SweepConfig)
    study: StudyConfig = dc_field(default_factory=StudyConfig)
    diagnose: DiagnoseConfig = dc_field(default_factory=DiagnoseConfig)
    compare: CompareConfig = dc_field(default_factory=CompareConfig)
    tune: TuneConfig = dc_field(default_factory=TuneConfig)


def register() -> None:
    """Put the schema in Hydra's ConfigStore, where conf/config.yaml's defaults list finds it."""
    from hydra.core.config_store import ConfigStore

    ConfigStore.instance().store(name=SCHEMA_NAME, node=RmpConfig)
