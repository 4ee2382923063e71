"""Trust (docs/reliability.md): configs and gains files are data, writes stay under --out,
checkpoints know the code they were made with, bad values stop with one line."""

from __future__ import annotations

import os
from pathlib import Path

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
    from rmp.config.compose import compose
    from rmp.errors import UserError
    from rmp.flights.experiment import build_maze, build_reference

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
    from rmp.config.compose import compose_sweep
    from rmp.errors import UserError
    from rmp.infra.executors import connect
    from rmp.infra.sweep import plan, run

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
    (
        ["simulate", "controller=euclidean", "controller.form=full"],
        "controller.form is for the preconditioned",
    ),
    (["simulate", "reference.csv_dt=1e-8"], "reference.csv_dt = 1e-08 would need about"),
    (["simulate", "sim.control_rate=1e8"], "sim.max_plant_steps is 1e+08"),
    (["sweep", "sweep.grid.kq=range(0,1e7)"], "sweep.max_runs is 1000000"),
    (
        ["sweep", "sweep.grid.substeps=1,1.5,2"],
        "sim.substeps: Value '1.5' of type 'float' could not be converted to Integer",
    ),
    (["sweep", "sweep.grid.control_rate=500,1e8"], "sim.max_plant_steps is 1e+08"),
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
    (["simulate", "experiment.name=" + "a" * 230], "at most 64 of them"),  # T2
    (["simulate", "gains.kq=" + "9" * 60000], "characters long; at most 4096"),  # T5
    (["simulate", "gains.kq=" + "9" * 400], "gains.kq is a number too large for a float"),  # T5
    (["simulate", "a." * 40 + "b=1"], "nested deeper than 32 levels"),  # T8
    (["sweep", "sweep.grid.kq=range(0,10,0)"], "has a step of 0"),  # T7
    (["sweep", "sweep.grid.kq=range(0,1e300)"], "no machine flies that many"),  # T16
    (["simulate", "sim.substeps=100000000"], "sim.max_plant_steps is 1e+08"),  # F4
    (["study", "robustness", "study.robustness.samples=1000000000"], "sweep.max_runs is 1000000"),  # F4
    (["study", "sensitivity", "study.sensitivity.samples=1000000000"], "sweep.max_runs is 1000000"),  # F4
    (["study", "sensitivity", "study.sensitivity.ranges.field.v0=[-1,-0.5]"], "field.v0 must be > 0"),  # T14
]


@pytest.mark.parametrize(
    "args, fragment", BAD_INPUTS, ids=lambda a: " ".join(a) if isinstance(a, list) else None
)
def test_bad_input_is_one_line_exit_2_and_nothing_written(tmp_path, args, fragment):
    out = tmp_path / "out"
    assert_refused([*args, "--out", str(out)], fragment, out)


def _yaml_file(tmp_path, text):
    path = tmp_path / "received.yaml"
    path.write_text(text)
    return path


ALIAS_BOMB = "a: &a [x, x, x, x, x, x, x, x, x]\n" + "".join(
    f"{chr(98 + i)}: &{chr(98 + i)} [*{chr(97 + i)}, *{chr(97 + i)}, *{chr(97 + i)}, *{chr(97 + i)}]\n"
    for i in range(20)
)


@pytest.mark.parametrize(
    "text, fragment",
    [
        (ALIAS_BOMB, "anchors (&name) are not allowed"),  # S3
        ("a: [x]\nb: *a\n", "aliases (*name) are not allowed"),
        ("kR: &k 5\nkq: 5\nkv: 5\nkOmega: 5\n", "anchors (&name) are not allowed"),
        ("x: " + "[" * 2000 + "]" * 2000 + "\n", "nested deeper than 32 levels"),  # T4
        ("kR: " + "9" * 400 + "\nkq: 5\nkv: 5\nkOmega: 5\n", "too large for a float"),  # T5
        ("gains: {kq: '${gains.kR}'}\n", "holds an interpolation"),  # T6
        ("sim: {duration: '${oc.decode:1}'}\n", "holds an interpolation"),
        ("\xff\xfe binary", "--"),
        ("#" * (1 << 21), "more than a config holds"),
    ],
)
@pytest.mark.parametrize("option", ["--config", "--gains"])
def test_a_received_yaml_file_is_read_as_bounded_plain_data(tmp_path, text, fragment, option):
    """S3, T4-T6: refused quickly, in one line, before any parsing work can grow."""
    import time

    out = tmp_path / "out"
    path = _yaml_file(tmp_path, text)
    if text.startswith("\xff"):
        path.write_bytes(b"\xff\xfe binary \x00")
    start = time.monotonic()
    assert_refused(["simulate", option, str(path), "--out", str(out)], fragment, out)
    assert time.monotonic() - start < 5


def test_symlinks_under_out_that_leave_it_are_refused(tmp_path):
    """S4: a checkpoint folder or a figures folder that links outside --out: nothing is
    written through it."""
    outside = tmp_path / "outside"
    outside.mkdir()
    sweep = tmp_path / "sw"
    sweep.mkdir()
    (sweep / ".sweep").symlink_to(outside)
    assert_refused_in(
        ["sweep", "--quiet", *TINY_SWEEP, "--out", str(sweep)], "outside the output folder", sweep
    )
    sim = tmp_path / "sim"
    run_rmp(["simulate", "--quiet", "--out", str(sim), "sim.duration=0.2", "sim.engine=numpy"])
    (sim / "figures").symlink_to(outside)
    assert_refused_in(["plot", str(sim)], "outside the output folder", sim)
    assert list(outside.iterdir()) == []


def assert_refused_in(args, fragment, folder):
    """``rmp ARGS`` is one line and exit 2, and ``folder`` is as it was."""
    from typer.testing import CliRunner

    from rmp.cli import app

    before = sorted(p.relative_to(folder) for p in folder.rglob("*"))
    result = CliRunner().invoke(app, [str(a) for a in args])
    assert result.exit_code == 2 and fragment in result.stderr, result.output
    assert len(result.stderr.strip().splitlines()) == 1 and "Traceback" not in result.output
    assert sorted(p.relative_to(folder) for p in folder.rglob("*")) == before


def test_chunks_copied_from_another_sweep_are_recomputed(tmp_path):
    """W2: a chunk and its record copied from an inexact sweep into an exact sweep's
    checkpoints (same grid, same chunk indices) are not merged."""
    import shutil

    from rmp.config.compose import compose_sweep
    from rmp.infra.executors import connect
    from rmp.infra.sweep import plan, run

    exact, inexact = (plan(compose_sweep([f"experiment={e}", *TINY_SWEEP])) for e in ("exact", "inexact"))
    run(exact, tmp_path / "exact", connect("local", 1))
    fresh = run(inexact, tmp_path / "inexact", connect("local", 1))
    target = tmp_path / "exact" / ".sweep"
    for path in (tmp_path / "inexact" / ".sweep").glob("chunk_*"):
        shutil.copy(path, target / path.name)
    said = []
    table = run(exact, tmp_path / "exact", connect("local", 1), say=said.append)
    assert said and all("recomputing" in s for s in said)
    assert not table["pos_rms"].equals(fresh["pos_rms"])


def test_overflowing_gains_are_diverged_and_no_table_holds_infinity(tmp_path):
    """W3, W4: kv = 1e160 overflows |nu| (thrust and torque would read 0, 'ok'); kR = 1e160 stops
    a run before its first sample: both diverged, and no CSV or JSON holds inf."""
    import json

    sim = tmp_path / "sim"
    run_rmp(
        [
            "simulate",
            "--quiet",
            "controller=euclidean",
            "gains.kv=1e160",
            "sim.engine=numpy",
            "--out",
            str(sim),
        ]
    )
    summary = (sim / "summary.json").read_text()
    assert json.loads(summary)["euclidean"]["status"] == "diverged" and "Infinity" not in summary
    sw = tmp_path / "sw"
    grid = ["sweep.grid.kR=1,1e160,5", "sweep.grid.kq=5.75", "sweep.grid.kv=5.05", "sweep.grid.kOmega=5.05"]
    run_rmp(["sweep", "--quiet", "--workers", "1", "--out", str(sw), "sim.duration=0.3", *grid])
    table = pd.read_csv(sw / "sweep_exact_euclidean.csv")
    assert list(table["status"]) == ["ok", "diverged", "ok"] and np.isfinite(table["min_clearance"]).all()


def test_a_full_disk_leaves_nothing_half_written(tmp_path, monkeypatch):
    """F3: the third file of a command's outputs hits ENOSPC: one line, and none of its files
    (nor the folders made for them) remain."""
    import errno
    import os as real_os

    from rmp.output import files

    calls = {"n": 0}
    fsync = real_os.fsync

    def full(fd):
        calls["n"] += 1
        if calls["n"] == 3:
            raise OSError(errno.ENOSPC, "No space left on device")
        return fsync(fd)

    monkeypatch.setattr(files.os, "fsync", full)
    out = tmp_path / "sim"
    from typer.testing import CliRunner

    from rmp.cli import app

    result = CliRunner().invoke(app, ["simulate", "sim.duration=0.2", "sim.engine=numpy", "--out", str(out)])
    assert result.exit_code == 2 and "No space left on device" in result.stderr, result.output
    assert len(result.stderr.strip().splitlines()) == 1
    assert not out.exists() or list(out.rglob("*")) == []


def test_bad_tables_and_frames_per_second_are_one_line(tmp_path):
    """T9, T10: --fps inf or 1e-300, a sweep CSV whose success is 'maybe', a binary table."""
    sim = tmp_path / "sim"
    run_rmp(["simulate", "--quiet", "--out", str(sim), "sim.duration=0.2", "sim.engine=numpy"])
    for fps in ("inf", "1e-300", "nan"):
        assert_refused_in(["animate", str(sim), "--fps", fps], "--fps must be between", sim)
    sweep = tmp_path / "sweep"
    sweep.mkdir()
    (sweep / "sweep_exact_euclidean.csv").write_text("index,objective,success\n0,1.0,maybe\n")
    assert_refused_in(["plot", str(sweep)], "column 'success' must hold True or False", sweep)
    lam = tmp_path / "lam"
    lam.mkdir()
    (lam / "lambda_study.csv").write_text("lam,pos_rms,effort_l2,experiment\n0,0.1,1,exact\n")
    (lam / "lambda_joint_best.csv").write_bytes(b"\x89PNG\x00\xff\xfe")
    assert_refused_in(["plot", str(lam)], "is not a CSV table", lam)


def test_an_empty_out_is_refused():
    """D1: --out '' would write into the working directory."""
    from typer.testing import CliRunner

    from rmp.cli import app

    result = CliRunner().invoke(app, ["simulate", "sim.duration=0.1", "--out", ""])
    assert result.exit_code == 2 and "--out '' names no folder" in result.stderr


def test_the_python_api_refuses_what_is_not_its_input():
    """T13: UserError, with the command line's kind of message, for arguments of the wrong type."""
    from rmp import api
    from rmp.errors import UserError

    for call in (
        lambda: api.fly(123),
        lambda: api.fly(["gains.kq=5"]),
        lambda: api.fly(None),
        lambda: api.fly(gains=123),
        lambda: api.config(None),
    ):
        with pytest.raises(UserError):
            call()


def test_a_server_that_is_not_dask_is_one_line(tmp_path):
    """T12: whatever answers at --address and is not a Dask scheduler (here one that announces a
    message of 3 EiB) is a one-line refusal."""
    import socket
    import threading

    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen()

    def answer():
        while True:
            try:
                conn, _ = server.accept()
            except OSError:
                return
            conn.sendall(b"\xff" * 64)
            conn.close()

    threading.Thread(target=answer, daemon=True).start()
    out = tmp_path / "sw"
    address = f"tcp://127.0.0.1:{server.getsockname()[1]}"
    try:
        assert_refused(
            ["sweep", *TINY_SWEEP, "--executor", "dask", "--address", address, "--out", str(out)],
            "--address",
            out,
        )
    finally:
        server.close()


@pytest.mark.skipif(not hasattr(os, "geteuid"), reason="POSIX users only")
@pytest.mark.filterwarnings("ignore:os.fork:RuntimeWarning")  # the child only sets its user and execs
def test_an_unprivileged_user_gets_one_line_not_a_traceback(tmp_path):
    """T11: plot and animate on a folder the user cannot write, a CSV the user cannot read, and
    --out a folder no one can write in: one line, exit 2. Run as 'nobody' when the tests run as
    root (root's permissions would let everything through), else as the user running them."""
    import shutil
    import subprocess
    import sys
    import tempfile

    sim = tmp_path / "sim"
    run_rmp(["simulate", "--quiet", "--out", str(sim), "sim.duration=0.2", "sim.engine=numpy"])
    shared = Path(tempfile.mkdtemp(prefix="rmp-unprivileged-", dir="/tmp"))
    try:
        shutil.copytree(sim, shared / "sim")
        unreadable = shared / "unreadable"
        shutil.copytree(sim, unreadable)
        (unreadable / "data" / "trajectory.csv").chmod(0o000)
        home = shared / "home"
        home.mkdir()
        for path in [shared, *shared.rglob("*")]:
            if path != unreadable / "data" / "trajectory.csv":
                path.chmod(0o755 if path.is_dir() else 0o644)
        home.chmod(0o777)
        (shared / "sim").chmod(0o555)
        demote = None
        if os.geteuid() == 0:
            import pwd

            nobody = pwd.getpwnam("nobody")

            def demote():
                os.setgid(nobody.pw_gid)
                os.setuid(nobody.pw_uid)

        try:
            subprocess.run(
                [sys.executable, "-c", "import rmp"], check=True, capture_output=True, preexec_fn=demote
            )
        except (OSError, subprocess.CalledProcessError) as exc:
            pytest.skip(f"an unprivileged user cannot run this interpreter or import rmp here: {exc}")
        env = os.environ | {"HOME": str(home), "RMP_JAX_CACHE": "", "MPLCONFIGDIR": str(home)}
        for args in (
            ["plot", str(shared / "sim")],
            ["animate", str(shared / "sim")],
            ["plot", str(unreadable)],
            ["simulate", "sim.duration=0.1", "sim.engine=numpy", "--out", "/proc/self/fdinfo"],
        ):
            done = subprocess.run(
                [sys.executable, "-m", "rmp", *args],
                capture_output=True,
                text=True,
                env=env,
                preexec_fn=demote,
            )
            assert done.returncode == 2, (args, done.stderr)
            assert len(done.stderr.strip().splitlines()) == 1 and "Traceback" not in done.stderr, done.stderr
    finally:
        for path in shared.rglob("*"):
            path.chmod(0o755) if path.is_dir() else path.chmod(0o644)
        shutil.rmtree(shared)


@pytest.mark.skipif(not Path("/proc/self/fdinfo").is_dir(), reason="needs Linux's /proc")
def test_out_where_the_kernel_refuses_files_is_one_line():
    """T11: --out /proc/self/fdinfo, where no user (root included) can create a file."""
    from typer.testing import CliRunner

    from rmp.cli import app

    result = CliRunner().invoke(
        app, ["simulate", "sim.duration=0.1", "sim.engine=numpy", "--out", "/proc/self/fdinfo"]
    )
    assert result.exit_code == 2 and len(result.stderr.strip().splitlines()) == 1, result.output
    assert "Traceback" not in result.output
