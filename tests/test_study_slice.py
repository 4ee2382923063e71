"""A study is one package plus a line in the registry: the fixture study of tests/study_fixture,
added to the registry's studies, appears in ``rmp study --help``, runs, and is drawn by
``rmp plot`` and checked by ``rmp verify`` like rmp's own."""

from __future__ import annotations

import shutil

from typer.testing import CliRunner

from rmp.cli import make_app
from rmp.studies import registry
from tests.study_fixture import STUDY

APP = make_app((*registry.STUDIES, STUDY), (*registry.DRAWN, STUDY))


def test_a_new_study_is_one_package_and_a_registry_line(tmp_path):
    runner = CliRunner()
    listed = runner.invoke(APP, ["study", "--help"])
    assert listed.exit_code == 0 and "speeds" in listed.output
    out = tmp_path / "speeds"
    flown = runner.invoke(APP, ["study", "speeds", "--out", str(out), "sim.duration=3"])
    assert flown.exit_code == 0, flown.output
    assert "speeds of 2 experiments" in flown.output
    assert (out / "figures" / "speeds.png").is_file()  # drawn by the command, through the study
    shutil.rmtree(out / "figures")
    plotted = runner.invoke(APP, ["plot", str(out)])
    assert plotted.exit_code == 0 and "speeds.png" in plotted.output, plotted.output
    verified = runner.invoke(APP, ["verify", str(out)])
    assert verified.exit_code == 0 and "speeds.csv" in verified.output, verified.output
    (out / "speeds.csv").write_text("experiment,duration\nexact,nan\n")
    broken = runner.invoke(APP, ["verify", str(out)])
    assert broken.exit_code == 2 and "duration" in broken.output


def test_rmp_own_app_knows_every_registered_study():
    from rmp.cli import app

    listed = CliRunner().invoke(app, ["study", "--help"])
    for study in registry.STUDIES:
        if study.command.startswith("study "):
            assert study.command.split()[1] in listed.output
    assert "speeds" not in listed.output
