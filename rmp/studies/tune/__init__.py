"""``rmp tune``: the gains by gradient descent through the jax flight (docs/tune.md); its figure."""

from rmp.infra.study import Drawn, Table
from rmp.output.files import TUNE_PATH

FIGURES = Drawn(
    package=__name__,
    tables=(Table(TUNE_PATH, ("iteration", "smooth_objective", "effort_l2")),),
    drawn=((TUNE_PATH, "tune"),),
)
