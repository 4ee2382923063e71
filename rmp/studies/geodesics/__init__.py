"""``rmp study geodesics``: where g_λ-geodesics of X go as λ grows (the remark after eq.
g-lambda; docs/studies.md)."""

from rmp.infra.study import Study, Table
from rmp.output.files import GEODESIC_CURVES, GEODESIC_PATHS, GEODESICS, GEODESICS_SUMMARY

STUDY = Study(
    package=__name__,
    tables=(
        Table(GEODESICS_SUMMARY, ("angle_deg", "lam", "dist_final_median")),
        Table(GEODESICS, ("start", "angle_deg", "lam", "dist_final")),
        Table(GEODESIC_PATHS, ("start", "angle_deg", "lam", "s", "x", "y", "distance")),
        Table(GEODESIC_CURVES, ("start", "x", "y")),
    ),
    drawn=((GEODESICS_SUMMARY, "geodesics"),),
    section="study.geodesics",
    command="study geodesics",
    doc="Where g_lambda-geodesics of X go as lambda grows: from seeded starts and angles to X, their "
    "distance to the integral curve of X through the start and their alignment with X.",
    examples=("rmp study geodesics study.geodesics.lams='[0,10,100]' study.geodesics.angles='[0,45]'",),
)
