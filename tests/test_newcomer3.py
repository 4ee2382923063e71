"""A newcomer's first day, round 3 (issue 41, the items taken so far): errors that propose the
fix, a scalar where a list is expected, no line said twice."""

from __future__ import annotations

import pandas as pd
import pytest

from rmp.config.compose import compose
from tests.conftest import assert_refused


@pytest.mark.parametrize(
    "args, fragment",
    [
        (
            ["simulate", "controller=euclidean", "controller.lam=2"],
            "choose one with controller=preconditioned",
        ),
        (["sweep", "sweep.grid.kq=1,,5"], "sweep.grid.kq=1,,5 is not an axis: give values between commas"),
        (["reference", "reference.end_radius=1e-6"], "m from p_end, outside end_radius = 1e-06 m: move"),
    ],
    ids=["law-without-lambda", "empty-axis-value", "end-plane"],
)
def test_an_error_says_what_to_change(tmp_path, args, fragment):
    out = tmp_path / "out"
    assert_refused([*args, "--out", str(out)], fragment, out)


def test_a_gains_file_with_a_misspelt_key_names_it(tmp_path):
    gains = tmp_path / "gains.yaml"
    gains.write_text("kR: 1\nkq: 1\nkv: 1\nkomega: 1\n")
    out = tmp_path / "out"
    fragment = "has no kOmega (it has 'komega': keys are case-sensitive)"
    assert_refused(["simulate", "--gains", str(gains), "--out", str(out)], fragment, out)


@pytest.mark.parametrize("key", ["compare.lams", "study.tasks.lams", "study.robustness.lams"])
def test_a_bare_value_for_a_list_key_is_a_one_element_list(key):
    cfg = compose([f"{key}=5"])
    node = cfg
    for part in key.split("."):
        node = getattr(node, part)
    assert list(node) == [5.0]
    assert compose(["sim.duration=5"]).sim.duration == 5.0  # a scalar key stays a scalar


def test_tune_says_the_papers_objective_once_when_it_is_the_one_tuned():
    from rmp.studies.tune.work import summary

    path = pd.DataFrame(
        {"iteration": [0], "tune_objective": [93.0697], "objective": [93.0697], "pos_rms": [0.01],
         "success": [True], "reason": ["ok"]}
    )  # fmt: skip
    line = summary(path, "paper").splitlines()[0]
    assert line.count("93.0697") == 1 and "the paper's objective" not in line
    assert "the paper's objective 90" in summary(path.assign(objective=90.0), "tracking")


@pytest.mark.parametrize(
    "command, key",
    [
        (["compare"], "compare.lams"),
        (["study", "tasks"], "study.tasks.count"),
        (["sweep"], "sweep.chunk_size"),
    ],
)
def test_a_commands_help_lists_the_keys_of_its_own_section(command, key):
    from typer.testing import CliRunner

    from rmp.cli import app

    shown = CliRunner().invoke(app, [*command, "--help"], terminal_width=200)
    assert shown.exit_code == 0 and key in shown.output
