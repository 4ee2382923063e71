"""rmp study tasks (rmp.studies.tasks): tasks drawn reproducibly; an exact task's reference is
an integral curve of its field; a family whose answer is known by construction (lambda = 0
against a tiny lambda: every pair ties) gives it; the rule's accuracy is measured on tasks it
was not fitted on; the tables do not depend on the workers or on resuming."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from rmp.config.compose import study_configs
from rmp.studies.tasks import TABLES, predictor, work
from tests.conftest import assert_refused, run_rmp

QUICK = ["sim.engine=numpy", "study.tasks.duration=1.5", "study.tasks.lams=[2]"]


def _cfg(*overrides):
    return study_configs(list(overrides), "preconditioned")[0]


def test_task_j_is_the_same_whatever_the_count():
    few, many = _cfg("study.tasks.count=3").study.tasks, _cfg("study.tasks.count=50").study.tasks
    assert [work.draw(few, j) for j in range(3)] == [work.draw(many, j) for j in range(3)]
    assert work.draw(few, 0) != work.draw(few, 1)


@pytest.mark.parametrize("family", ["circle", "lissajous", "waypoints"])
def test_an_exact_task_flies_an_integral_curve_of_its_field(family):
    """X on the reference is the reference's velocity (the tube field's definition, speed 1, no
    shift): the misalignment is 0. The same task made inexact is misaligned."""
    from rmp.flights.experiment import Experiment

    cfg = _cfg(f"study.tasks.families=[{family}]", "study.tasks.inexact_share=0", *QUICK)
    task = work.draw(cfg.study.tasks, 0)
    experiment = Experiment.build(work.task_config(cfg, task))
    t = experiment.curve.grid(0.01)
    ref = experiment.curve.sample(t)
    np.testing.assert_allclose(experiment.field(ref.p), ref.v, atol=1e-9)
    assert work.features(experiment)["misalignment_max"] < 1e-6
    inexact = task | {"case": "inexact", "shift": 0.4, "speed": 1.2}
    assert work.features(Experiment.build(work.task_config(cfg, inexact)))["misalignment_max"] > 1.0


def test_a_tiny_lambda_ties_with_lambda_zero_on_every_task(tmp_path):
    """λ = 1e-9 changes each flight by about 1e-9 of itself, far inside the band of the
    paired difference: every measure of every task ties."""
    out = tmp_path / "tiny"
    args = [
        "study.tasks.count=4",
        "study.tasks.families=[maze]",
        "study.tasks.lams=[1e-9]",
        "sim.engine=numpy",
    ]
    run_rmp(["study", "tasks", "--out", str(out), *args, "study.tasks.duration=2"])
    paired = pd.read_csv(out / TABLES["paired"])
    assert len(paired) == 4 * 6 and (paired["verdict"] == "tie").all()
    shares = pd.read_csv(out / TABLES["shares"])
    assert (shares["share_tie"] == 1.0).all()
    assert (out / "figures" / "tasks.png").is_file()
    assert run_rmp(["verify", str(out)]).count("tasks") >= 1


def test_the_rule_is_judged_on_tasks_it_was_not_fitted_on():
    """A feature that separates the fitted tasks perfectly, while every held-out task has the
    opposite answer: fitted accuracy 1, held-out accuracy 0. Were the held-out tasks fitted on,
    the held-out accuracy could not be 0."""
    t = _cfg().study.tasks
    tasks = np.arange(40)
    held = predictor.held_out(tasks, t.holdout)
    x = tasks.astype(float)
    helps = x < 20
    helps[held] = ~helps[held]
    verdict = np.where(helps, "better", "worse")
    paired = pd.DataFrame(
        {"task": tasks, "family": "circle", "case": "exact", "lam": 2.0, "measure": t.measure}
    )
    paired = paired.assign(
        verdict=verdict, status="ok", base_status="ok", base=1.0, diff=np.where(helps, -0.1, 0.1)
    )
    flights = pd.DataFrame({"task": tasks, "refine": 1, "lam": 0.0} | {f: x for f in predictor.FEATURES})
    rules = predictor.rules(paired, pd.DataFrame({"task": tasks}), flights, t)
    rule = rules[rules["feature"] == predictor.FEATURES[0]].iloc[0]
    assert rule["fit_accuracy"] == 1.0
    assert rule["held_out_accuracy"] <= 1 / held.sum()  # wrong on all but a task between two fitted ones
    assert rule["fitted"] == (~held).sum() and rule["held_out"] == held.sum() > 0
    assert "no task feature predicts" in predictor.rule_sentence(rule)


@pytest.mark.slow
def test_the_tables_are_the_same_bytes_for_one_and_two_workers_and_after_a_resume(tmp_path):
    args = ["study", "tasks", "study.tasks.count=6", "study.tasks.chunk_size=2", *QUICK]
    one, two = tmp_path / "one", tmp_path / "two"
    run_rmp([*args, "--out", str(one), "--workers", "1"])
    run_rmp([*args, "--out", str(two), "--workers", "2"])
    (two / work.STATE / "chunk_00001.json").unlink()  # as if stopped before its second chunk
    run_rmp([*args, "--out", str(two), "--workers", "2"])
    for name in TABLES.values():
        assert (one / name).read_bytes() == (two / name).read_bytes(), name


@pytest.mark.parametrize(
    "override, fragment",
    [
        (
            "study.tasks.families=[spiral]",
            "study.tasks.families must be one of circle, lissajous, waypoints, maze",
        ),
        ("study.tasks.count=1", "study.tasks.count must be > 2"),
        ("study.tasks.count=100000", "study.tasks.count must be <= 10000"),
        ("study.tasks.lams=[0]", "study.tasks.lams must list lambdas in (0, 1000]"),
        ("study.tasks.shift=0.6", "study.tasks.shift + study.tasks.offset must be < 1"),
        ("controller=euclidean", "rmp study tasks flies the preconditioner against λ = 0"),
    ],
)
def test_bad_tasks_input_is_one_line(tmp_path, override, fragment):
    out = tmp_path / "tasks"
    assert_refused(["study", "tasks", override, "--out", str(out)], fragment, out)
