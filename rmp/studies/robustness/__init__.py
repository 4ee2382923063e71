"""``rmp study robustness``: Monte-Carlo over start offsets, model errors, a constant force and
measurement noise, each draw paired at λ = 0 and at each λ (docs/studies.md)."""

from rmp.infra.study import Study, Table
from rmp.output.files import ROBUSTNESS, ROBUSTNESS_SUMMARY

STUDY = Study(
    package=__name__,
    tables=(Table(ROBUSTNESS, ("pos_rms", "u2_l2")), Table(ROBUSTNESS_SUMMARY)),
    drawn=((ROBUSTNESS, "robustness"),),
    section="study.robustness",
    command="study robustness",
    doc="Monte-Carlo over start offsets, mass/inertia errors, a constant force and measurement noise: "
    "each draw at lambda = 0 and at each study.robustness.lams with the same gains "
    "(study.robustness.protocol=own_gains: each law at its own gains).",
    examples=("rmp study robustness study.robustness.samples=200 study.robustness.seed=3",),
    controller="euclidean",
)
