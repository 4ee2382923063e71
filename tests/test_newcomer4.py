"""A newcomer's first day, round 4 (issue 41, the rest): errors that propose the fix, and the
terminal (tables that fit it, units that say what a number is, progress through every long
stage, --help without <bool>)."""

from __future__ import annotations

import time

import numpy as np
import pandas as pd
import pytest

from rmp.config.compose import compose, study_configs
from tests.conftest import assert_refused, run_rmp

# -- errors that propose the fix ----------------------------------------------------------------


@pytest.mark.parametrize(
    "override, fragment",
    [
        (
            "study.lam.curv=range(0,3,0.5)",
            "unknown key 'study.lam.curv'; keys under 'study.lam': curve, joint",
        ),
        ("study.lam.curv=1,2", "unknown key 'study.lam.curv'; keys under 'study.lam': curve, joint"),
        ("study.lam.chunk_size=range(1,3)", "study.lam.chunk_size=range(1,3) gives several values"),
    ],
    ids=["typo-range", "typo-commas", "known-key-range"],
)
def test_a_sweep_value_for_a_key_says_what_is_wrong_not_multirun(tmp_path, override, fragment):
    out = tmp_path / "out"
    assert_refused(["study", "lambda", override, "--out", out], fragment, out)


@pytest.mark.parametrize(
    "command",
    [["simulate"], ["sweep"], ["compare"], ["reproduce"], ["tune"], ["diagnose"], ["study", "robustness"]],
)
@pytest.mark.parametrize("vehicle", ["vehicle=crazyflie", "+vehicle.params.mass=0.6"])
def test_a_vehicle_for_the_ideal_body_is_refused_with_the_plants_that_fly_it(tmp_path, command, vehicle):
    out = tmp_path / "out"
    assert_refused([*command, "plant=ideal", vehicle, "--out", out], "add plant=multirotor", out)


def test_a_vehicle_without_a_plant_is_refused_and_the_default_vehicle_is_not():
    with pytest.raises(Exception, match="plant=ideal .* flies no vehicle"):
        compose(["vehicle=crazyflie"])
    assert str(compose([]).vehicle.name) == "hummingbird"  # the default is no mistake
    assert str(compose(["plant=multirotor", "vehicle=crazyflie"]).vehicle.name) == "crazyflie"


def test_a_study_that_sets_the_plant_itself_takes_a_vehicle():
    """rmp study peer flies rotorpy's vehicle whatever plant= says: vehicle=crazyflie is for it."""
    from rmp.studies.registry import STUDIES

    peer = next(s for s in STUDIES if s.command == "study peer")
    assert peer.sets_plant
    cfgs = study_configs(
        ["experiment=exact", "vehicle=crazyflie"], peer.controller, sets_plant=peer.sets_plant
    )
    assert str(cfgs[0].vehicle.name) == "crazyflie"
    with pytest.raises(Exception, match="add plant=multirotor"):  # a study that does not set it
        study_configs(["experiment=exact", "vehicle=crazyflie"], "preconditioned")


def test_ints_are_floats_in_a_list_of_lists_as_in_a_flat_list():
    boxes = "[[0,1,-2,0.5],[-1,1,0,0.5],[-1,-0.5,0,1.5]]"  # the paper's, with ints
    cfg = compose([f"maze.boxes={boxes}", "maze.z_max=2", "plant.wind=[1,0,0]"])
    assert [list(b) for b in cfg.maze.boxes] == [
        [0.0, 1.0, -2.0, 0.5],
        [-1.0, 1.0, 0.0, 0.5],
        [-1.0, -0.5, 0.0, 1.5],
    ]
    assert [list(b) for b in cfg.maze.boxes] == [list(b) for b in compose([]).maze.boxes]
    assert cfg.plant.wind == [1.0, 0.0, 0.0]


@pytest.mark.parametrize(
    "overrides, fragment",
    [
        (
            ["maze.boxes=[[-3,3,-3,3]]"],
            "maze.centre_line's 4 points make 3 corridors: give maze.boxes 3 of them",
        ),
        (
            ["maze.centre_line=[[0.5,-2],[0.5,1]]", "maze.boxes=[[0,1,-2,1]]"],
            "one (s_min, s_max) per corridor, and maze.centre_line's 2 points make 1 corridor: give "
            "field.gates and alt_field.gates (both maze fields) 1 of them",
        ),
    ],
    ids=["boxes", "gates"],
)
def test_a_shape_tied_to_the_corridors_says_so(tmp_path, overrides, fragment):
    out = tmp_path / "out"
    assert_refused(["reference", *overrides, "--out", out], fragment, out)


def test_the_success_line_says_why_a_run_that_flew_to_its_end_passes_or_fails():
    from rmp.infra.sweep import success_line

    test = compose([]).sweep.success
    good = {"pos_final": 0.01, "pos_max_settled": 0.02, "att_max_settled": 0.05, "min_clearance": 0.2}
    line = success_line("ok", "reached the end of the reference", good, test)
    assert line.startswith("passes the success test (sweep.success): final position error 0.01 m <= 0.05")
    loose = good | {"pos_final": 0.31, "pos_max_settled": 0.31}  # gains.kq=0: no position feedback
    line = success_line("ok", "reached the end of the reference", loose, test)
    assert line == (
        "flew to its end (status ok) but fails the success test (sweep.success): position error 0.31 m > "
        "0.05 after t = 3 s"
    )
    assert success_line("collided", "collided at t = 6 s", good, test).startswith("fails the success test")


def test_simulate_prints_what_flew_on_what_and_why_it_passes_or_fails(tmp_path, monkeypatch):
    """gains.kq=0 reaches the end of the reference (status ok) 0.31 m off it: the terminal says
    that the success test fails, in tables no wider than the terminal."""
    monkeypatch.setenv("COLUMNS", "100")
    shown = run_rmp(["simulate", "controller=euclidean", "gains.kq=0", "--out", str(tmp_path / "out")])
    lines = shown.splitlines()
    assert "runs: experiment=exact, plant=ideal: the paper's rigid body" in lines
    assert max(map(len, lines[: lines.index("")])) <= 100, shown
    assert "euclidean: flew to its end (status ok) but fails the success test (sweep.success):" in shown


def test_a_quiver_grid_with_no_point_in_the_maze_writes_no_file_and_plots(tmp_path):
    """reference.quiver_step=5 leaves no grid point in the maze: no vector_field.csv (it was one
    with a header only, which rmp plot refused), and rmp plot draws the folder."""
    out = tmp_path / "out"
    run_rmp(["reference", "reference.quiver_step=5", "--out", str(out)])
    assert not (out / "data" / "vector_field.csv").exists()
    assert "references.png" in run_rmp(["plot", str(out)])


def test_the_quiver_keeps_only_the_samples_where_a_field_is_finite(maze):
    from rmp.output.tables import vector_field_frame

    def half(p):  # a user's field undefined for x > 0
        return np.where(p[:, :1] > 0, np.nan, 1.0) * np.ones((len(p), 3))

    frame = vector_field_frame(half, maze, 0.125, 1.0)
    assert len(frame) and (frame["x"] <= 0).all() and np.isfinite(frame.to_numpy()).all()


# -- the terminal --------------------------------------------------------------------------------


def _runs_frame() -> pd.DataFrame:
    columns = [
        "kR",
        "kq",
        "kv",
        "kOmega",
        "lam",
        "pos_rms",
        "pos_max",
        "pos_final",
        "vel_rms",
        "u2_l2",
        "u2_peak",
    ]
    frame = pd.DataFrame({c: [5.75 + i, 0.123456] for i, c in enumerate(columns)})
    return frame.assign(controller=["euclidean", "preconditioned"], status=["ok", "collided"])[
        ["controller", *columns[:5], "status", *columns[5:]]
    ]


@pytest.mark.parametrize("width", [60, 100])
def test_a_table_fits_the_terminal_and_keeps_every_column(width):
    from rmp.output.terminal import table

    frame = _runs_frame()
    shown = table(frame, "runs", width)
    assert max(map(len, shown.splitlines())) <= width, shown
    assert all(c in shown for c in frame.columns)
    assert shown.count("preconditioned") >= 2  # each part repeats what a row is


def test_every_part_of_a_split_table_says_what_its_rows_are():
    """rmp study peer's rows are an experiment and a controller: both lead every part."""
    from rmp.output.terminal import table

    frame = _runs_frame().assign(experiment="exact")
    frame = frame[["experiment", *[c for c in frame.columns if c != "experiment"]]]
    parts = table(frame, "runs", 80).split("runs (continued)")
    assert len(parts) > 1 and all("exact" in p and "preconditioned" in p for p in parts)


def test_the_tables_width_is_the_terminals(monkeypatch):
    from rmp.output.terminal import terminal_width

    monkeypatch.setenv("COLUMNS", "73")
    assert terminal_width() == 73


def test_fractions_beside_a_share_in_per_cent_are_in_per_cent_too():
    """diagnose printed share_of_time [%] 100 beside helps 0.1824: every fraction in %."""
    from rmp.output.terminal import table

    shown = table(
        pd.DataFrame({"corridor": ["all"], "share_of_time": [1.0], "helps": [0.1824], "hurts": [0.5]})
    )
    assert "0.1824" not in shown and "18" in shown and shown.count("[%]") == 3, shown


def test_a_long_stage_without_a_tick_still_says_it_is_working(monkeypatch, capsys):
    from rmp.output import terminal

    monkeypatch.setattr(terminal, "HEARTBEAT", 0.05)
    with terminal.progress(False, "tune exact preconditioned") as tick:
        time.sleep(0.4)  # a compilation: no tick yet
        tick(1, 25)
    err = capsys.readouterr().err
    assert "rmp: tune exact preconditioned: started, still working after" in err
    assert "rmp: tune exact preconditioned: 1/25 after" in err


def test_stability_counts_a_task_per_gain_set_not_per_experiment():
    from rmp.studies.stability.work import plan

    cfgs = study_configs(["experiment=exact"], "preconditioned")
    tasks = plan(cfgs)
    assert len(tasks) == len(tasks[0]["sets"]) > 1


def test_reproduces_ablation_stage_ticks(monkeypatch):
    from rmp import reproduce

    seen = []

    def run(cfgs, work, mapper, progress=None):
        seen.append(progress)
        return {}, {}

    for name, fake in {
        "plan": lambda *a: [],
        "run": run,
        "context": lambda *a: None,
        "outputs": lambda *a: {},
    }.items():
        monkeypatch.setattr(reproduce.compare, name, fake)
    monkeypatch.setattr(reproduce, "write_outputs", lambda *a: [])
    base = {e: {"preconditioned": None} for e in reproduce.EXPERIMENTS}

    def tick(done, total):
        return None

    reproduce._ablation(None, base, {e: [] for e in reproduce.EXPERIMENTS}, (), None, tick)
    assert seen == [tick]


def test_the_readme_says_which_commands_take_more_than_a_minute():
    from pathlib import Path

    readme = (Path(__file__).parent.parent / "README.md").read_text()
    assert (
        "take more than a minute" in readme and "rmp tune" in readme.split("take more than a minute")[1][:600]
    )


# -- --help --------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "command", [[], ["simulate"], ["reproduce"], ["plot"], ["study"], ["study", "peer"], ["config"]]
)
def test_help_shows_no_bool_metavar(command):
    from typer.testing import CliRunner

    from rmp.cli import app

    shown = CliRunner().invoke(app, [*command, "--help"], terminal_width=200)
    assert shown.exit_code == 0 and "--help" in shown.output
    assert "<bool>" not in shown.output, shown.output
