"""Fields given as importable callables (Hydra _target_): derivatives and every command."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from rmp.setup.build import build_field, build_maze, build_reference
from rmp.setup.compose import compose
from tests.conftest import assert_refused, central_difference, run_rmp

USER = ["field=python", "field._target_=rmp.examples.maze_follower.corridors"]


@pytest.fixture(scope="module")
def user_field():
    cfg = compose(USER)
    return cfg, build_field(cfg, "field", build_maze(cfg))


def test_user_field_derivatives_are_exact(user_field, rng):
    from rmp.examples.maze_follower import corridors

    _, F = user_field
    p = np.column_stack([rng.uniform(0.1, 0.9, 30), rng.uniform(-1.9, 0.4, 30), rng.uniform(0.2, 1.8, 30)])
    np.testing.assert_array_equal(F(p), np.stack(np.broadcast_arrays(*corridors(*p.T)), -1))
    value, J = F.with_jacobian(p)
    for j in range(3):
        numeric = central_difference(lambda h: F(p + h[:, None] * np.eye(3)[j]), np.zeros(len(p)), 1e-3)
        np.testing.assert_allclose(J[..., j], numeric, atol=1e-9)
    # along the flow: a = DX X, and the jets' jerk is the derivative of a along the flow
    d = F.flow_derivatives(p, order=3)
    np.testing.assert_allclose(d[2], np.einsum("bij,bj->bi", J, value), rtol=1e-12, atol=1e-14)

    def accel(q):
        return np.einsum("bij,bj->bi", F.with_jacobian(q)[1], F(q))

    numeric = central_difference(lambda h: accel(p + h[:, None] * value), np.zeros(len(p)), 1e-3)
    np.testing.assert_allclose(d[3], numeric, atol=1e-8)


def test_a_class_target_is_used_as_it_is():
    cfg = compose(["field=python", "field._target_=tests.fields_for_tests.Corridors"])
    F = build_field(cfg, "field", build_maze(cfg))
    assert type(F).__name__ == "Corridors"
    curve = build_reference(cfg, "field", build_maze(cfg))
    assert curve.t_f > 5


def test_user_field_flies_simulate_sweep_and_diagnose(tmp_path):
    run_rmp(
        ["simulate", "--quiet", "--out", str(tmp_path / "sim"), "sim.duration=1", "+field.speed=0.6"] + USER
    )
    frame = pd.read_csv(tmp_path / "sim" / "data" / "exact_f10_u100_preconditioned_trajectory.csv")
    assert len(frame) == 501 and np.isfinite(frame.to_numpy()).all()
    # two spawned workers import the user's module by themselves
    run_rmp(
        [
            "sweep",
            "--quiet",
            "--workers",
            "2",
            "--out",
            str(tmp_path / "sw"),
            "controller=preconditioned",
            "sim.duration=1",
            "sweep.chunk_size=1",
            "sweep.grid.kR=5.75",
            "sweep.grid.kq=5.75,10",
            "sweep.grid.kv=5.05",
            "sweep.grid.kOmega=5.05",
        ]
        + USER
    )
    assert len(pd.read_csv(tmp_path / "sw" / "sweep_exact_preconditioned.csv")) == 2
    run_rmp(
        [
            "diagnose",
            "--quiet",
            "--out",
            str(tmp_path / "dg"),
            "experiment=exact",
            "diagnose.simulate=false",
            "diagnose.dt=0.1",
        ]
        + USER
    )
    assert np.isfinite(pd.read_csv(tmp_path / "dg" / "data" / "diagnose_exact.csv")["full_stiffness_t"]).all()


@pytest.mark.parametrize(
    "target, fragment",
    [
        ("nowhere.field", "field._target_ = nowhere.field: cannot import it"),
        (
            "math.sin",
            "field._target_ = math.sin is builtin_function_or_method; it must name a plain Python function",
        ),
        ("tests.fields_for_tests.three_vectors", "cannot be differentiated"),
        (None, "field._target_ must name a function"),
    ],
)
def test_bad_user_fields_are_refused(tmp_path, target, fragment):
    out = tmp_path / "out"
    args = ["simulate", "--out", str(out), "field=python"] + ([f"field._target_={target}"] if target else [])
    assert_refused(args, fragment, out)


@pytest.mark.parametrize(
    "overrides, fragment",
    [
        (
            ["field._target_=builtins.open", "field._partial_=false", "+field._args_=[{path},w]"],
            "field._partial_",
        ),
        (
            ["field._target_=builtins.open", "+field.file={path}", "+field.mode=w"],
            "field.file must be a number",
        ),
        (
            ["field._target_=pathlib.Path.write_text", "+field.data=1"],
            "pathlib.Path.write_text: cannot import it",
        ),
        (["field._target_=tests.fields_for_tests.Corridors.components"], "cannot import it"),
        (["field._target_=pathlib.Path", "+field.x=1"], "is a class; it must name a plain Python function"),
        (
            ["field._target_=shutil.copyfile", "+field.src=/etc/hostname", "+field.dst={path}"],
            "must be a number",
        ),
        (["field._target_=numpy.savetxt", "+field.fname={path}"], "field.fname must be a number"),
        (["field._target_=os.makedirs", "+field.name={path}"], "field.name must be a number"),
        (
            ["field._target_=tests.fields_for_tests.corridors", "+field.extra.nested._target_=os.system"],
            "field.extra must be a number",
        ),
    ],
)
def test_a_config_cannot_run_other_code_or_write_files(tmp_path, overrides, fragment):
    """The trust model (README): a config names the user's own field function, called with the
    coordinates and numbers only; nothing a config names can create a file."""
    victim, out = tmp_path / "victim", tmp_path / "out"
    args = ["simulate", "--out", str(out), "field=python"] + [o.format(path=victim) for o in overrides]
    assert_refused(args, fragment, out)
    assert not victim.exists()
