"""Trust (docs/reliability.md): configs and gains files are data, writes stay under --out,
checkpoints know the code they were made with, bad values stop with one line."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from tests.conftest import assert_refused, run_rmp

TINY_SWEEP = [
    "sim.duration=0.3",
    "sweep.grid.kR=5.75",
    "sweep.grid.kq=5.75",
    "sweep.grid.kv=5.05",
    "sweep.grid.kOmega=5.05,7.525",
    "sweep.chunk_size=2",
]


@pytest.mark.parametrize("name", ["../../escaped", "/tmp/abs", "a/b", ""])
def test_names_that_become_file_names_cannot_leave_out(tmp_path, name):
    out = tmp_path / "deep" / "out"
    for command in (["simulate"], ["sweep", *TINY_SWEEP]):
        assert_refused([*command, f"experiment.name={name}", "--out", str(out)], "experiment.name", out)
    assert sorted(p.name for p in tmp_path.rglob("*")) == []


def test_every_write_is_checked_to_stay_under_out(tmp_path):
    from rmp.errors import UserError
    from rmp.output.tables import write_outputs

    with pytest.raises(UserError, match="outside the output folder"):
        write_outputs(tmp_path / "out", {__import__("pathlib").Path("../x.txt"): "text"})
    assert not (tmp_path / "x.txt").exists() and not (tmp_path / "out").exists()


@pytest.mark.parametrize("command", [["simulate"], ["erratum"], ["reference"], ["compare"], ["diagnose"]])
def test_out_that_is_a_file_is_refused_before_anything_runs(tmp_path, command):
    from typer.testing import CliRunner

    from rmp.cli import app

    afile = tmp_path / "afile"
    afile.write_text("keep me\n")
    result = CliRunner().invoke(app, [*command, "--out", str(afile)])
    assert result.exit_code == 2 and f"--out {afile} exists and is not a folder" in result.stderr
    assert afile.read_text() == "keep me\n"


def test_a_gains_file_holds_gains_and_provenance_only(tmp_path):
    out = tmp_path / "sim"
    bad = tmp_path / "bad.yaml"
    bad.write_text("kR: 5\nkq: 5\nkv: 5\nkOmega: 5\noverrides:\n  - experiment.name=../../x\n")
    assert_refused(["simulate", "--gains", str(bad), "--out", str(out)], "unknown key 'overrides'", out)
    bad.write_text("kR: 5\nkq: 5\nkv: 5\nkOmega: 5\ncontext:\n  sim.duration: 1\n")
    assert_refused(
        ["simulate", "--gains", str(bad), "--out", str(out)], "unknown context key 'sim.duration'", out
    )
    bad.write_text("kR: 5\nkq: 5\nkv: 5\nkOmega: 5\ncontext:\n  experiment: ../x\n")
    assert_refused(
        ["simulate", "--gains", str(bad), "--out", str(out)], "context.experiment must be one of", out
    )
    bad.write_text("kR: 5\nkq: .nan\nkv: 5\nkOmega: 5\n")
    assert_refused(["simulate", "--gains", str(bad), "--out", str(out)], "kq must be a finite number", out)
    good = tmp_path / "good.yaml"
    good.write_text("kR: 5.75\nkq: 5.75\nkv: 5.05\nkOmega: 5.05\nprovenance:\n  lam: 2.0\n  source: mine\n")
    run_rmp(["simulate", "--gains", str(good), "--out", str(out), "--quiet", "sim.duration=0.2"])
    assert all(
        "kR: 5.75" in (out / f"config_exact_{c}.yaml").read_text() for c in ("euclidean", "preconditioned")
    )


def test_editing_your_field_invalidates_the_sweep_checkpoints(tmp_path, monkeypatch):
    """The fingerprint hashes the user's module: a changed field is not answered from the old
    chunks (refused; restarted under reproduce's stale='restart')."""
    from typer.testing import CliRunner

    from rmp.cli import app

    monkeypatch.chdir(tmp_path)
    module = tmp_path / "myfield_for_sweep.py"
    body = "import numpy as np\n\ndef f(x, y, z):\n    return 0 * x + {vx}, 0.5 + 0 * y, 0 * z\n"
    module.write_text(body.format(vx=0.0))
    args = [
        "sweep",
        "--quiet",
        "--workers",
        "1",
        "--out",
        str(tmp_path / "sw"),
        "field=python",
        "field._target_=myfield_for_sweep.f",
        "experiment=exact",
        *TINY_SWEEP,
    ]
    run_rmp(args + ["reference.p_end=[0.5,-1.2,1.0]", "reference.end_radius=0.2"])
    module.write_text(body.format(vx=0.01))
    again = CliRunner().invoke(app, args + ["reference.p_end=[0.5,-1.2,1.0]", "reference.end_radius=0.2"])
    assert again.exit_code == 2 and "field module" in again.stderr, again.output


def test_a_field_that_returns_nan_stops_with_one_line(tmp_path):
    out = tmp_path / "sim"
    args = ["simulate", "--out", str(out), "field=python", "field._target_=tests.fields_for_tests.nan_field"]
    assert_refused(args, "the field is not finite at p = ", out)


def test_nan_field_message_names_the_point():
    from rmp.errors import UserError
    from rmp.setup.build import build_maze, build_reference
    from rmp.setup.compose import compose

    cfg = compose(["field=python", "field._target_=tests.fields_for_tests.nan_field"])
    maze = build_maze(cfg)
    with pytest.raises(UserError) as info:
        build_reference(cfg, "field", maze)
    x = float(str(info.value).split("p = [")[1].split(",")[0])
    assert x > 0.6 and np.isclose(x, 0.6, atol=0.05)


def test_a_reference_that_ends_in_an_early_corridor_is_compared_where_both_fly(tmp_path):
    """p_end inside the maze but in corridor 1: the comparison has rows only where both fly."""
    import pandas as pd

    run_rmp(["reference", "--quiet", "--out", str(tmp_path), "reference.p_end=[0.5,-1.0,1.0]"])
    table = pd.read_csv(tmp_path / "data" / "reference_comparison.csv")
    assert (
        list(table["corridor"].astype(str)) == ["all", "1"]
        and np.isfinite(table.drop(columns="corridor")).all().all()
    )


def test_figures_that_is_a_file_and_junk_figures_are_refused(tmp_path):
    from PIL import Image

    from rmp.errors import UserError
    from rmp.output.plots import plot_folder
    from rmp.output.verify import _check_figure

    run_rmp(["simulate", "--quiet", "--out", str(tmp_path / "sim"), "sim.duration=0.2"])
    (tmp_path / "sim" / "figures").write_text("a file")
    with pytest.raises(UserError, match="exists and is not a folder"):
        plot_folder(tmp_path / "sim")
    good, junk = tmp_path / "good.png", tmp_path / "junk.png"
    Image.new("RGB", (4, 4)).save(good)
    junk.write_bytes(good.read_bytes()[:20])
    _check_figure(good)
    with pytest.raises(UserError, match="does not decode"):
        _check_figure(junk)


def test_damaged_or_foreign_checkpoints_are_recomputed_never_merged(tmp_path):
    """A truncated chunk, a garbage chunk and a deleted fingerprint: the resumed table is the
    table of a fresh run, bit for bit, and each bad chunk is reported."""
    from rmp.errors import UserError
    from rmp.setup.compose import compose_sweep
    from rmp.studies.executors import connect
    from rmp.studies.sweep import plan, run

    grid = [
        "sim.duration=0.3",
        "sweep.grid.kR=5.75",
        "sweep.grid.kq=5.75,10.5",
        "sweep.grid.kv=5.05",
        "sweep.grid.kOmega=2.575,5.05,7.525",
        "sweep.chunk_size=2",
    ]
    sweep = plan(compose_sweep(grid))
    fresh = run(sweep, tmp_path / "fresh", connect("local", 1))
    out = tmp_path / "resumed"
    run(sweep, out, connect("local", 1))
    chunks = sorted((out / ".sweep").glob("chunk_*.csv"))
    lines = chunks[0].read_text().splitlines()
    chunks[0].write_text("\n".join(lines[:2]) + "\n")  # truncated: one row of two
    chunks[1].write_text("garbage,\x00\n1,2,3\n")  # not a chunk at all
    said = []
    table = run(sweep, out, connect("local", 1), say=said.append)
    pd.testing.assert_frame_equal(table, fresh)
    assert len(said) == 2 and all("recomputing" in s for s in said)
    (out / ".sweep" / "fingerprint").unlink()
    other = plan(compose_sweep(grid[:-2] + ["sweep.grid.kOmega=10,11,12", "sweep.chunk_size=2"]))
    with pytest.raises(UserError, match="another config"):
        run(other, out, connect("local", 1))


# The bad inputs tried (docs/reliability.md mirrors this table): each is one line on stderr,
# exit code 2, no traceback and nothing written.
BAD_INPUTS = [
    (["simulate", "experiment.name=../../x"], "experiment.name becomes part of file names"),
    (["simulate", "gains.kq=abc"], "gains.kq: Value 'abc' of type 'str' could not be converted to Float"),
    (["simulate", "+gains.kr=50"], "unknown key 'gains.kr'"),
    (["simulate", "controller=euclidean", "controller.law=full"], "controller.law is for the preconditioned"),
    (["simulate", "reference.csv_dt=1e-8"], "reference.csv_dt = 1e-08 would need about"),
    (["simulate", "sim.control_rate=1e8"], "sim.control_rate = 1e+08 would need about"),
    (["sweep", "sweep.grid.kq=range(0,1e7)"], "sweep.max_runs is 1000000"),
    (["sweep", "sweep.grid.substeps=1,1.5,2"], "sim.substeps must be a positive integer; got 1.5"),
    (["sweep", "sweep.grid.control_rate=500,1e8"], "sim.control_rate = 1e+08 would need about"),
    (
        ["sweep", "controller=hybrid", "sweep.grid.q_on=0.01,0.3", "sweep.grid.q_off=0.2,0.5"],
        "controller.switch.q_on must be < controller.switch.q_off",
    ),
    (
        ["simulate", "field=python", "field._target_=builtins.open", "+field.file=x"],
        "field.file must be a number",
    ),
    (
        ["simulate", "field=python", "field._target_=tests.fields_for_tests.nan_field"],
        "the field is not finite",
    ),
]


@pytest.mark.parametrize(
    "args, fragment", BAD_INPUTS, ids=lambda a: " ".join(a) if isinstance(a, list) else None
)
def test_bad_input_is_one_line_exit_2_and_nothing_written(tmp_path, args, fragment):
    out = tmp_path / "out"
    assert_refused([*args, "--out", str(out)], fragment, out)
