"""Fields given as importable callables (Hydra _target_): derivatives and every command."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from rmp.config.compose import compose
from rmp.flights.experiment import build_field, build_maze, build_reference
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
        ("nowhere.field", "field._target_ = nowhere.field: nowhere is not a module of the working directory"),
        ("math.sin", "field._target_ = math.sin: math is not a module of the working directory"),
        ("rmp.world.fields.MazeField", "of rmp's own modules only rmp.examples holds fields"),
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
            "pathlib is not a module of the working directory",
        ),
        (["field._target_=tests.fields_for_tests.Corridors.components"], "is not a module of the working"),
        (["field._target_=pathlib.Path", "+field.x=1"], "pathlib is not a module of the working directory"),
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


@pytest.mark.parametrize(
    "target",
    ["venv.__main__.f", "antigravity.f", "unittest.__main__.main", "this.f", "os.spawnl", "subprocess.call"],
)
def test_a_module_is_judged_before_it_is_imported(tmp_path, monkeypatch, target):
    """S1: naming a module never runs its top-level code: standard-library and installed modules
    and __main__ modules are refused by where they are, before anything is imported (nothing
    appears in the working directory, no module is loaded); the same through alt_field."""
    import sys

    monkeypatch.chdir(tmp_path)
    module = target.rpartition(".")[0]
    for node in ("field", "alt_field"):
        out = tmp_path / "out"
        assert_refused(
            ["simulate", "--out", str(out), "field=python" if node == "field" else "field@alt_field=python"]
            + [f"{node}._target_={target}"],
            f"{node}._target_ = {target}",
            out,
        )
    assert sorted(p.name for p in tmp_path.iterdir()) == []
    assert module not in sys.modules or module.split(".")[0] in ("os", "subprocess", "unittest")


def test_a_function_is_judged_by_where_it_is_defined_and_what_it_takes(tmp_path, monkeypatch):
    """S2: a function of the user's module that is another module's (re-exported), or whose
    signature does not take (x, y, z) and the config's keys, is refused before it is called."""
    monkeypatch.chdir(tmp_path)
    victim = tmp_path / "victim"
    (tmp_path / "mine.py").write_text(
        "from shutil import copyfile as copy\n"
        "def two(x, y):\n    raise SystemExit('called')\n"
        "def ok(x, y, z, speed=0.5):\n    return speed + 0 * x, 0 * y, 0 * z\n"
    )
    out = tmp_path / "out"
    for target, extra, fragment in (
        ("mine.copy", [], "defined in shutil, not in mine"),
        ("mine.two", [], "does not take the config's arguments"),
        ("mine.ok", ["+field.gain=2"], "does not take the config's arguments (gain)"),
    ):
        assert_refused(
            ["simulate", "--out", str(out), "field=python", f"field._target_={target}", *extra], fragment, out
        )
    assert not victim.exists()
    run_rmp(["config", "field=python", "field._target_=mine.ok"])


def test_editing_a_helper_the_field_imports_changes_the_fingerprint(tmp_path, monkeypatch):
    """W1: the fingerprint hashes every user module the field's module loads, transitively."""
    from rmp.config.compose import compose
    from rmp.flights.user import user_modules
    from rmp.infra.sweep import fingerprint

    monkeypatch.chdir(tmp_path)
    (tmp_path / "helper.py").write_text("SPEED = 0.5\n")
    (tmp_path / "lazy.py").write_text("GAIN = 2.0\n")
    (tmp_path / "outer.py").write_text(
        "import helper\n"
        "def f(x, y, z):\n    import lazy\n    return helper.SPEED + 0 * x, 0 * y, lazy.GAIN * 0 * z\n"
    )
    cfg = compose(["field=python", "field._target_=outer.f", "sim.engine=numpy"])
    files = user_modules(cfg)
    assert [p.name for p in files] == ["helper.py", "lazy.py", "outer.py"]
    before = fingerprint(cfg)
    (tmp_path / "lazy.py").write_text("GAIN = 3.0\n")
    assert fingerprint(cfg) != before
