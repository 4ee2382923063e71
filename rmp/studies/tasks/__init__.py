"""``rmp study tasks``: when does the preconditioner help, in general? The paired ablation over
many drawn tasks, the answer as a distribution and the task features that predict it
(docs/studies.md)."""

from rmp.infra.study import Study, Table

TABLES = {
    "tasks": "tasks.csv",  # one row per task: what was drawn, its features, whether it was refused
    "flights": "tasks_flights.csv",  # one row per flight: task, rate, lambda, every measure
    "paired": "tasks_paired.csv",  # per task, lambda and measure: the difference, its band, the verdict
    "shares": "tasks_shares.csv",  # per family, lambda and measure: shares with intervals, effect sizes
    "predictor": "tasks_predictor.csv",  # per lambda and feature: rank correlation, the threshold rule
    "report": "TASKS.md",  # the rule and the shares first
}

STUDY = Study(
    package=__name__,
    tables=(
        Table(TABLES["shares"], ("lam", "tasks", "share_better", "share_tie", "share_worse", "share_failed")),
        Table(TABLES["paired"], ("task", "lam", "diff", "band")),
        Table(TABLES["predictor"], ("lam", "fitted", "held_out")),
        Table(TABLES["tasks"], ("task",)),
    ),
    drawn=((TABLES["shares"], "tasks"),),
    section="study.tasks",
    command="study tasks",
    doc="The paired ablation over study.tasks.count drawn tasks (rotorpy's circle and ellipse, waypoint "
    "splines, the maze; X from the reference or a perturbed one): the shares better / tied / worse "
    "per lambda with intervals, and the task features that predict them.",
    examples=("rmp study tasks study.tasks.count=200 --out outputs/tasks",),
)
