"""``rmp study sensitivity``: the paired ablation at the samples of a seeded design over what
the paper does not report (docs/studies.md)."""

from rmp.infra.study import Study, Table
from rmp.output.files import SENSITIVITY_DRIVERS, SENSITIVITY_SAMPLES, SENSITIVITY_SUMMARY

STUDY = Study(
    package=__name__,
    tables=(
        Table(SENSITIVITY_SUMMARY, ("lam", "share_better", "share_failed")),
        Table(SENSITIVITY_SAMPLES),
        Table(SENSITIVITY_DRIVERS),
    ),
    drawn=((SENSITIVITY_SUMMARY, "sensitivity"),),
    section="study.sensitivity",
    command="study sensitivity",
    doc="The paired ablation at the samples of a seeded design over what the paper does not report "
    "(the fields' speed, centring, widths, gates; the second field); resumable.",
    examples=(
        "rmp study sensitivity study.sensitivity.samples=64 --out outputs/sens",
        "rmp study sensitivity study.sensitivity.method=sobol study.sensitivity.ranges.field.v0='[0.3,0.7]'",
    ),
)
