"""The config schema: one structured config (dataclasses, registered in Hydra's ConfigStore) per
group, so that composition rejects unknown keys (typos and ``+key`` additions alike) and values
of the wrong type, naming the key. Cross-field checks (inside the maze, q_on < q_off,
f_min < f_max) are rmp.setup.build's. Arrays are ``Any`` here: build checks their shapes.

A field node (``field``, ``alt_field``) is the maze field (``MazeFieldConfig``, checked when it
is built) or a user's ``_target_`` with keyword arguments of the user's choosing.
"""

from __future__ import annotations

from dataclasses import dataclass
from dataclasses import field as dc_field
from typing import Any, Dict, List, Optional

from hydra.core.config_store import ConfigStore
from omegaconf import MISSING

SCHEMA_NAME = "rmp_schema"


@dataclass
class MazeConfig:
    z_min: float = MISSING
    z_max: float = MISSING
    walls: Any = MISSING
    centre_line: Any = MISSING
    boxes: Any = MISSING


@dataclass
class MazeFieldConfig:
    kind: str = "maze"
    v0: float = MISSING
    alpha: float = MISSING
    s_bar: float = MISSING
    l: float = MISSING
    gamma: float = MISSING
    sigma: float = MISSING
    gate_width: float = MISSING
    gates: Any = MISSING
    offsets: Any = MISSING
    wave_amplitude: float = MISSING
    wave_omega: float = MISSING
    wave_phase: float = MISSING
    saturation: float = MISSING
    saturation_order: int = MISSING
    blend: str = MISSING
    eps: float = MISSING


@dataclass
class ReferenceConfig:
    p0: Any = MISSING
    p_end: Any = MISSING
    end_radius: float = MISSING
    t_max: float = MISSING
    rtol: float = MISSING
    atol: float = MISSING
    csv_dt: float = MISSING
    quiver_step: float = MISSING
    quiver_z: float = MISSING


@dataclass
class InitialConfig:
    offset: Any = MISSING
    attitude: str = MISSING
    velocity: str = MISSING
    rates: str = MISSING


@dataclass
class ExperimentConfig:
    name: str = MISSING
    reference_field: str = MISSING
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

    name: str = MISSING
    omega_d: str = "finite_difference"
    law: Optional[str] = None
    lam: Optional[float] = None
    tensor: Optional[str] = None
    switch: Optional[SwitchConfig] = None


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
    inertia: Any = MISSING
    torque_input: str = MISSING


@dataclass
class SimConfig:
    control_rate: float = MISSING
    substeps: int = MISSING
    engine: str = MISSING
    duration: Optional[float] = None
    bound: float = MISSING
    body_radius: float = MISSING
    rtol: float = MISSING
    atol: float = MISSING
    max_memory_gb: float = 4.0
    max_plant_steps: float = 1.0e8


@dataclass
class SuccessConfig:
    final_tol: float = MISSING
    settle_time: float = MISSING
    settle_tol: float = MISSING
    settle_att_tol: float = MISSING
    body_radius: float = MISSING


@dataclass
class SweepConfig:
    grid: Dict[str, Any] = dc_field(default_factory=dict)
    chunk_size: int = MISSING
    max_runs: int = 1_000_000
    effort: str = MISSING
    success: SuccessConfig = dc_field(default_factory=SuccessConfig)


@dataclass
class LambdaStudyConfig:
    curve: Any = MISSING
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
    controllers: List[str] = MISSING
    omega_d: List[str] = dc_field(default_factory=lambda: ["finite_difference"])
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
    method: str = MISSING
    lams: List[float] = MISSING
    engine: str = MISSING
    share: float = MISSING
    ranges: Dict[str, Any] = dc_field(default_factory=dict)


@dataclass
class StudyConfig:
    lam: LambdaStudyConfig = dc_field(default_factory=LambdaStudyConfig)
    robustness: RobustnessConfig = dc_field(default_factory=RobustnessConfig)
    sensitivity: SensitivityConfig = dc_field(default_factory=SensitivityConfig)


@dataclass
class DiagnoseConfig:
    dt: float = MISSING
    gains: str = MISSING
    tol: float = MISSING
    simulate: bool = MISSING


@dataclass
class TieConfig:
    position: float = MISSING
    velocity: float = MISSING
    relative: float = MISSING


@dataclass
class CompareConfig:
    lams: Any = MISSING
    tensors: Any = MISSING
    gain_sets: Any = MISSING
    band: str = MISSING
    refine: int = MISSING
    tie: TieConfig = dc_field(default_factory=TieConfig)
    transient_tol: float = MISSING
    fit_window: Any = MISSING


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
    objective: str = MISSING
    tracking_weight: float = MISSING


@dataclass
class RmpConfig:
    """The whole composed config (conf/config.yaml)."""

    maze: MazeConfig = dc_field(default_factory=MazeConfig)
    field: Any = MISSING
    alt_field: Any = MISSING
    reference: ReferenceConfig = dc_field(default_factory=ReferenceConfig)
    experiment: ExperimentConfig = dc_field(default_factory=ExperimentConfig)
    controller: ControllerConfig = dc_field(default_factory=ControllerConfig)
    gains: GainsConfig = dc_field(default_factory=GainsConfig)
    saturation: SaturationConfig = dc_field(default_factory=SaturationConfig)
    body: BodyConfig = dc_field(default_factory=BodyConfig)
    sim: SimConfig = dc_field(default_factory=SimConfig)
    sweep: SweepConfig = dc_field(default_factory=SweepConfig)
    study: StudyConfig = dc_field(default_factory=StudyConfig)
    diagnose: DiagnoseConfig = dc_field(default_factory=DiagnoseConfig)
    compare: CompareConfig = dc_field(default_factory=CompareConfig)
    tune: TuneConfig = dc_field(default_factory=TuneConfig)


def register() -> None:
    """Put the schema in Hydra's ConfigStore, where conf/config.yaml's defaults list finds it."""
    ConfigStore.instance().store(name=SCHEMA_NAME, node=RmpConfig)
