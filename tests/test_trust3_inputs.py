"""Trust, round 3 (issues 42 and 43): inputs, numbers and bounds. Each input is refused in one
line naming the key and the limit, exit 2, nothing written (docs/reliability.md)."""

from __future__ import annotations

import os

import pytest
import yaml
from typer.testing import CliRunner

from rmp.cli import app
from tests.conftest import assert_refused

BIG = "7" * 400  # an integer no float holds
FAST = ["sim.engine=numpy", "sim.duration=0.02"]


@pytest.mark.parametrize(
    "key",
    [
        "sim.substeps", "plant.seed", "sweep.chunk_size", "sweep.max_runs", "study.robustness.samples",
        "tune.iterations", "compare.refine", "field.v0", "alt_field.alpha", "sim.control_rate",
    ],
)  # fmt: skip
@pytest.mark.parametrize("sign", ["", "-"])
def test_a_400_digit_integer_in_any_numeric_key_is_refused(tmp_path, key, sign):
    assert_refused(
        ["config", f"{key}={sign}{BIG}"], f"{key} is a number too large for a float", tmp_path / "o"
    )


@pytest.mark.parametrize("spec", ["range(0,nan)", "range(nan)", "range(0,inf,1)", "range(0,1,nan)"])
def test_a_range_of_nan_or_inf_is_refused(tmp_path, spec):
    out = tmp_path / "o"
    assert_refused(
        ["sweep", f"sweep.grid.kq={spec}", "--out", out], "must have a finite start, stop and step", out
    )


VEHICLES = [
    (["plant=multirotor", "+vehicle.params.mass=1e300"], "vehicle.params.mass must be in [0.001, 1000]"),
    (
        ["plant=multirotor", "+vehicle.params.rotor_speed_max=1e160"],
        "vehicle.params.rotor_speed_max must be in (0,",
    ),
    (
        ["plant=rotorpy", "+vehicle.params.rotor_speed_max=1e160"],
        "vehicle.params.rotor_speed_max must be in (0,",
    ),
    (["plant=rotorpy", "+vehicle.params.mass=1e-300"], "vehicle.params.mass must be in [0.001, 1000]"),
    (
        ["plant=rotorpy", "+vehicle.params.motor_noise_std=-1"],
        "vehicle.params.motor_noise_std must be in [0,",
    ),
    (["plant=rotorpy", "vehicle=crazyflie", "+vehicle.params.tau_m=1e-9"], "vehicle.params.tau_m must be in"),
    (["reference.quiver_z=1e308"], "reference.quiver_z must be <= 2"),
]


@pytest.mark.parametrize("overrides, fragment", VEHICLES)
def test_vehicle_parameters_out_of_their_physical_ranges_are_refused(tmp_path, overrides, fragment):
    out = tmp_path / "o"
    assert_refused(["simulate", *overrides, *FAST, "--out", out], fragment, out)


BOUNDS = [
    (["study", "sensitivity", "study.sensitivity.samples=1000000"], "sweep.max_runs is 1000000"),
    (["study", "robustness", "study.robustness.samples=1000000"], "sweep.max_runs is 1000000"),
    (["reference", "reference.quiver_step=1e-4"], "reference.quiver_step = 0.0001 would need about"),
    (["reference", "reference.quiver_step=1e-9"], "sim.max_memory_gb is 4"),
    (
        ["study", "geodesics", "study.geodesics.lams=[1e308]"],
        "study.geodesics.lams must list lambdas in [0, 1000]",
    ),
    (
        ["study", "stability", "study.stability.lams=[1e308]"],
        "study.stability.lams must list lambdas in (0, 1000]",
    ),
    (["compare", "compare.lams=[1e308]"], "compare.lams must list lambdas in (0, 1000]"),
    (["tune", "tune.iterations=100000000"], "tune.iterations must be <= 10000"),
    (
        ["study", "sensitivity", "study.sensitivity.ranges.field.gamma=[0,1e308]"],
        "field.gamma must be <= 1000",
    ),
]


@pytest.mark.parametrize("args, fragment", BOUNDS)
def test_counts_and_values_a_study_cannot_fly_are_refused_with_the_limit(tmp_path, args, fragment):
    out = tmp_path / "o"
    assert_refused([*args, "--out", out], fragment, out)


GAINS = "kq: 1\nkv: 1\nkOmega: 1\n"
FILES = [
    ("--gains", "kR: 1\nkR: 2\n" + GAINS, "key 'kR' is given twice"),
    ("--gains", "kR: 1:30\n" + GAINS, "1:30 (line 1) is a number in base 60 or 8"),
    ("--gains", "kR: 010\n" + GAINS, "010 (line 1) is a number in base 60 or 8"),
]


@pytest.mark.parametrize("option, text, fragment", FILES)
def test_a_gains_file_with_a_key_twice_or_a_number_not_in_decimal_is_refused(
    tmp_path, option, text, fragment
):
    path = tmp_path / "received.yaml"
    path.write_text(text)
    out = tmp_path / "o"
    assert_refused(["simulate", option, path, *FAST, "--out", out], fragment, out)


def _saved_config(tmp_path, change):
    """The default config as rmp config prints it, with ``change(data)`` applied, as a file."""
    from rmp.config.compose import compose
    from rmp.config.values import plain

    data = plain(compose([]))
    change(data)
    path = tmp_path / "config.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize("value", [float("nan"), float("inf"), -float("inf")])
def test_a_config_with_a_gain_not_finite_is_refused(tmp_path, value):
    path = _saved_config(tmp_path, lambda d: d["gains"].update(kq=value))
    out = tmp_path / "o"
    assert_refused(
        ["simulate", "--config", path, *FAST, "--out", out], "gains.kq must be a finite number", out
    )


def test_a_long_list_is_refused_by_its_length_at_once_in_a_short_line(tmp_path):
    import time

    path = _saved_config(tmp_path, lambda d: d["field"].update(offsets=[0.0] * 100_000))
    out = tmp_path / "o"
    start = time.perf_counter()
    assert_refused(
        ["simulate", "--config", path, *FAST, "--out", out], "a list of more than 10000 items", out
    )
    assert time.perf_counter() - start < 5


def test_an_echoed_value_is_cut(tmp_path):
    result = CliRunner().invoke(app, ["config", "field.offsets=[" + ",".join(["0.0"] * 600) + "]"])
    assert result.exit_code == 2 and "field.offsets must be a 3 array" in result.stderr
    assert len(result.stderr) < 400, result.stderr


def test_blank_and_broken_links_as_out_are_refused(tmp_path):
    loop, dangling, target = tmp_path / "loop", tmp_path / "dangling", tmp_path / "elsewhere"
    os.symlink(loop, loop)
    os.symlink(target, dangling)
    for out, fragment in [
        (" ", "--out ' ' names no folder"),
        (loop, "is a symbolic link that loops"),
        (loop / "sub", "is a symbolic link that loops"),
        (dangling, "which does not exist"),
        (dangling / "sub", "which does not exist"),
    ]:
        assert_refused(["simulate", *FAST, "--out", out], fragment, tmp_path / "none")
    assert not target.exists() and not (tmp_path / " ").exists()


def test_workers_beyond_the_cores_are_bounded_and_said(tmp_path):
    from rmp.infra.executors import cores

    grid = [f"sweep.grid.{k}=5" for k in ("kR", "kq", "kv", "kOmega")]
    args = ["sweep", *FAST, *grid, "--workers", "99999999999999999999", "--out", tmp_path / "o"]
    result = CliRunner().invoke(app, [str(a) for a in args])
    assert result.exit_code == 0, result.output
    assert f"is more than this machine's {cores()} cores: running {cores()}" in result.stderr


def test_a_trajectorys_quiver_grid_is_bounded_before_it_is_made(tmp_path):
    """Issue 43: the quiver grid around a trajectory (not the maze) is sized before any array."""
    out = tmp_path / "out"
    assert_refused(
        ["reference", "trajectory=circle", "reference.quiver_step=1e-5", "--out", str(out)],
        "reference.quiver_step = 1e-05 would need about",
        out,
    )
