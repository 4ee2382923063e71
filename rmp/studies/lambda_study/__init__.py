"""``rmp study lambda``: λ at the configured gains, jointly with the gain grid, and the map of
where the preconditioner helps (docs/studies.md)."""

from rmp.infra.study import Study, Table
from rmp.output.files import LAMBDA_MAP_POINTS, LAMBDA_STUDY

STUDY = Study(
    package=__name__,
    tables=(
        Table(LAMBDA_STUDY, ("lam", "pos_rms", "effort_l2")),
        Table(LAMBDA_MAP_POINTS, ("lam", "kq", "kv")),
    ),
    drawn=((LAMBDA_STUDY, "lambda_study"), (LAMBDA_MAP_POINTS, "lambda_map")),
    section="study.lam",
    command="study lambda",
    doc="lambda from study.lam.curve at the configured gains, jointly with sweep.grid (study.lam.joint), "
    "and the map of where the preconditioner helps.",
    examples=("rmp study lambda study.lam.curve='range(0,3,0.5)' study.lam.joint=''",),
)
