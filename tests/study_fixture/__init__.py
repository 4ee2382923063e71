"""The smallest study, as a test's fixture: a package like rmp/studies/<name>/ and one line in
the test's registry (docs/architecture.md, "Adding a study")."""

from rmp.infra.study import Study, Table

SPEEDS = "speeds.csv"

STUDY = Study(
    package=__name__,
    tables=(Table(SPEEDS, ("duration",)),),
    drawn=((SPEEDS, "speeds"),),
    command="study speeds",
    doc="The flight duration of each experiment, as a table and a bar chart.",
    examples=("rmp study speeds sim.duration=3",),
)
