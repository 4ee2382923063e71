"""The studies of one shape, by command: a config per experiment (``controller`` unless one is
chosen), the work planned and checked by ``module.PREPARE(cfgs)`` before anything flies, flown
by ``module.RUN(cfgs, work, folder, mapper, progress) -> outputs`` on local workers or a Dask
cluster, and summed up by ``module.terminal(cfgs, outputs, folder)``. The command line
registers a command for each; the modules are imported when their command runs."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class StudySpec:
    command: str
    doc: str
    examples: tuple[str, ...]
    controller: str
    module: str
    prepare: str
    run: str


STUDIES = (
    StudySpec(
        "compare",
        "The paired ablation: the same gains with the preconditioner at each compare.lams and at lambda = 0.",
        ("rmp compare experiment=inexact compare.lams='[1,3,10]' --out outputs/cmp",),
        "preconditioned",
        "rmp.studies.compare",
        "tasks",
        "compare_study",
    ),
    StudySpec(
        "study lambda",
        "lambda from study.lam.curve at the configured gains, jointly with sweep.grid (study.lam.joint), "
        "and the map of where the preconditioner helps.",
        ("rmp study lambda study.lam.curve='range(0,3,0.5)' study.lam.joint=''",),
        "preconditioned",
        "rmp.studies.lambda_study",
        "lambda_plans",
        "lambda_study",
    ),
    StudySpec(
        "study robustness",
        "Monte-Carlo over start offsets, mass/inertia errors, a constant force and measurement noise: "
        "each draw at lambda = 0 and at each study.robustness.lams with the same gains "
        "(study.robustness.protocol=own_gains: each law at its own gains).",
        ("rmp study robustness study.robustness.samples=200 study.robustness.seed=3",),
        "euclidean",
        "rmp.studies.robustness",
        "robustness_tasks",
        "robustness_study",
    ),
    StudySpec(
        "study sensitivity",
        "The paired ablation at the samples of a seeded design over what the paper does not report "
        "(the fields' speed, centring, widths, gates; the second field); resumable.",
        (
            "rmp study sensitivity study.sensitivity.samples=64 --out outputs/sens",
            "rmp study sensitivity study.sensitivity.method=sobol "
            "study.sensitivity.ranges.field.v0='[0.3,0.7]'",
        ),
        "preconditioned",
        "rmp.studies.sensitivity",
        "sensitivity_tasks",
        "sensitivity_study",
    ),
    StudySpec(
        "study geodesics",
        "Where g_lambda-geodesics of X go as lambda grows: from seeded starts and angles to X, their "
        "distance to the integral curve of X through the start and their alignment with X.",
        ("rmp study geodesics study.geodesics.lams='[0,10,100]' study.geodesics.angles='[0,45]'",),
        "preconditioned",
        "rmp.studies.geodesics",
        "geodesic_tasks",
        "geodesics_study",
    ),
    StudySpec(
        "study stability",
        "Finite-time Lyapunov exponents along the flight, by jax.jacfwd through it: each gain set of "
        "compare.gain_sets at lambda = 0 and at each study.stability.lams, beside the frozen-time "
        "diagnostic's rates and the slow root of s^2 + kv s + kq.",
        ("rmp study stability study.stability.lams='[1,5]' study.stability.window=1",),
        "preconditioned",
        "rmp.studies.stability",
        "stability_tasks",
        "stability_study",
    ),
    StudySpec(
        "study peer",
        "rmp's Euclidean law beside rotorpy's own Lee et al. controller (SE3Control, its gains and "
        "rmp's matched) on rotorpy's vehicle, the same reference and start (docs/vehicle.md).",
        ("rmp study peer vehicle=crazyflie", "rmp study peer experiment=exact plant.wind='[1,0,0]'"),
        "euclidean",
        "rmp.studies.peer",
        "peer_tasks",
        "peer_study",
    ),
)
