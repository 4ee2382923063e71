"""``rmp compare``: the paired ablation, the same gains with the preconditioner at each
compare.lams and at λ = 0 (docs/compare.md)."""

from rmp.infra.study import Study, Table
from rmp.output.files import COMPARE_FILES

STUDY = Study(
    package=__name__,
    tables=(
        Table(COMPARE_FILES["paired"], ("lam", "base", "value", "diff", "band")),
        Table(COMPARE_FILES["runs"], ("lam", "pos_rms", "u2_l2")),
        Table(COMPARE_FILES["verdicts"], ("lam",)),
    ),
    drawn=((COMPARE_FILES["paired"], "compare_lambda"),),
    section="compare",
    command="compare",
    doc="The paired ablation: the same gains with the preconditioner at each compare.lams and at lambda = 0.",
    examples=("rmp compare experiment=inexact compare.lams='[1,3,10]' --out outputs/cmp",),
)
