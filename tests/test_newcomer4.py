"""A newcomer's first day, round 4 (issue 41, the rest): errors that propose the fix."""

from __future__ import annotations

import pytest

from rmp.config.compose import compose, study_configs
from tests.conftest import assert_refused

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
