"""``rmp study stability``: finite-time Lyapunov exponents along the flight, by jax.jacfwd
through it (Section VI's open stability question; docs/studies.md)."""

from rmp.infra.study import Study, Table
from rmp.output.files import STABILITY, STABILITY_SUMMARY

STUDY = Study(
    package=__name__,
    tables=(
        Table(STABILITY, ("lam", "t_start", "ftle_tracking", "frozen_abscissa")),
        Table(STABILITY_SUMMARY),
    ),
    drawn=((STABILITY, "stability"),),
    section="study.stability",
    command="study stability",
    doc="Finite-time Lyapunov exponents along the flight, by jax.jacfwd through it: each gain set of "
    "compare.gain_sets at lambda = 0 and at each study.stability.lams, beside the frozen-time "
    "diagnostic's rates and the slow root of s^2 + kv s + kq.",
    examples=("rmp study stability study.stability.lams='[1,5]' study.stability.window=1",),
)
