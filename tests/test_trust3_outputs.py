"""Trust, round 3 (issues 42, 43): rmp verify checks the folder's numbers against its own tables
and lists files no manifest names, damaged records are recomputed, runs stopped at once measure
nothing, resumed studies write the same bytes, and Flights.save/plot keep the CLI's rules."""

from __future__ import annotations

import hashlib
import json
import re
import shutil

import pandas as pd
import pytest

from tests.conftest import run_rmp

REPRODUCE = ["reproduce", "--quiet", "--workers", "1", "sweep.grid.kR=5.75", "sweep.grid.kv=2.575"]
REPRODUCE += ["sweep.grid.kOmega=2.575", "sweep.grid.kq=[5.75,9]"]
NESTED = "[" * 100_000 + "]" * 100_000


def _refused(args, fragment):
    """``rmp ARGS`` fails as a user error: exit 2, one line naming ``fragment``, no traceback."""
    from typer.testing import CliRunner

    from rmp.cli import app

    result = CliRunner().invoke(app, [str(a) for a in args])
    assert result.exit_code == 2, (result.output, result.exception)
    assert fragment in result.stderr and len(result.stderr.strip().splitlines()) == 1, result.stderr
    assert "Traceback" not in result.output


@pytest.fixture(scope="module")
def reproduced(tmp_path_factory):
    out = tmp_path_factory.mktemp("rep") / "paper"
    run_rmp([*REPRODUCE, "--out", str(out)])
    return out


def _copy(reproduced, tmp_path):
    folder = tmp_path / "copy"
    shutil.copytree(reproduced, folder)
    return folder


def _rehash(folder):
    """What anyone can do: write manifest.json's sha256 of every file it lists again."""
    path = folder / "manifest.json"
    manifest = json.loads(path.read_text())
    for key in ("csv_sha256", "file_sha256"):
        for rel in manifest[key]:
            manifest[key][rel] = hashlib.sha256((folder / rel).read_bytes()).hexdigest()
    path.write_text(json.dumps(manifest))


@pytest.mark.slow
@pytest.mark.parametrize(
    "name, column",
    [
        ("compare_verdicts.csv", "outcome"),
        ("compare_verdicts.csv", "experiment"),
        ("compare_paired.csv", "tensor"),
        ("compare_paired.csv", "measure"),
    ],
)
def test_verify_names_a_dropped_column(reproduced, tmp_path, name, column):
    folder = _copy(reproduced, tmp_path)
    table = pd.read_csv(folder / name)
    table.drop(columns=column).to_csv(folder / name, index=False)
    _rehash(folder)
    _refused(["verify", folder], f"{name} has no column '{column}'")


@pytest.mark.slow
def test_verify_of_a_deeply_nested_manifest_is_one_line(reproduced, tmp_path):
    folder = _copy(reproduced, tmp_path)
    (folder / "manifest.json").write_text(NESTED)
    _refused(["verify", folder], "manifest.json is missing or malformed")


@pytest.mark.slow
@pytest.mark.parametrize(
    "extra", ["extra.csv", "figures/extra.png", "NOTES.md", "data/more.csv", "paper_gains/x.txt"]
)
def test_verify_refuses_files_no_manifest_lists(reproduced, tmp_path, extra):
    folder = _copy(reproduced, tmp_path)
    shutil.copy(
        folder / ("REPORT.md" if extra.endswith((".md", ".txt")) else "data/trajectory.csv"), folder / extra
    )
    _refused(["verify", folder], f"does not list, e.g. {extra}")


@pytest.mark.slow
@pytest.mark.parametrize(
    "name, old, new, fragment",
    [
        ("REPORT.md", r"lower position error: \*\*\d+ %", "lower position error: **99 %", "says 99 % lower"),
        ("REPORT.md", r"tie within the band \d+ %", "tie within the band 99 %", "99 % tied for exact"),
        ("REPORT.md", r"helps \d+", "helps 99", "its one-minute answer is not what"),
        ("COMPARE.md", r"helps \d+", "helps 99", "COMPARE.md: its one-minute answer"),
        (
            "REPORT.md",
            r"\| integral curve \| RMS position error \| [^|]*",
            "| integral curve | RMS position error | better (3) ",
            "its verdict table is not what",
        ),
    ],
)
def test_verify_recomputes_the_reports_numbers_from_its_tables(
    reproduced, tmp_path, name, old, new, fragment
):
    """An edited report whose manifest was re-hashed to match is caught by its own tables."""
    folder = _copy(reproduced, tmp_path)
    text = (folder / name).read_text()
    edited = re.sub(old, new, text, count=1)
    assert edited != text
    (folder / name).write_text(edited)
    _rehash(folder)
    _refused(["verify", folder], fragment)
    assert run_rmp(["verify", str(reproduced)])


def test_a_deeply_nested_checkpoint_record_is_recomputed(tmp_path):
    from rmp.config.compose import compose_sweep
    from rmp.infra.executors import connect
    from rmp.infra.sweep import plan, run

    grid = ["sim.duration=0.3", "sweep.grid.kR=5.75", "sweep.grid.kq=5.75", "sweep.grid.kv=5.05"]
    sweep = plan(compose_sweep([*grid, "sweep.grid.kOmega=2.575,5.05", "sweep.chunk_size=1"]))
    fresh = run(sweep, tmp_path, connect("local", 1))
    (tmp_path / ".sweep" / "chunk_00000.csv.json").write_text(NESTED)
    said = []
    pd.testing.assert_frame_equal(run(sweep, tmp_path, connect("local", 1), say=said.append), fresh)
    assert len(said) == 1 and "does not match its record: recomputing it" in said[0]


def test_a_run_stopped_before_its_first_sample_measures_nothing(tmp_path):
    """Not 0 m and zero effort, which sorted as the best: its measures are not there (null in
    summary.json, empty in the sweep's CSV), its reason is, and it is never the best."""
    from rmp.infra.sweep import best

    out = tmp_path / "sim"
    args = ["controller=preconditioned", "controller.form=se3", "controller.rotation=1e308"]
    run_rmp(["simulate", "--quiet", "--out", str(out), "sim.duration=0.3", *args])
    run = json.loads((out / "summary.json").read_text())["preconditioned"]
    assert run["status"] == "diverged" and run["pos_rms"] is None and run["pos_max"] is None
    assert run["u2_l2"] is None and run["min_clearance"] > 0
    sweep = tmp_path / "sweep"
    grid = ["sweep.grid.kR=5.75,1e160", "sweep.grid.kq=5.75", "sweep.grid.kv=5.05", "sweep.grid.kOmega=5.05"]
    run_rmp(["sweep", "--quiet", "--workers", "1", "--out", str(sweep), "sim.duration=0.3", *grid])
    (path,) = sweep.glob("sweep_*.csv")
    table = pd.read_csv(path)
    stopped = table[table["gains.kR"] == 1e160].iloc[0]
    assert not stopped["success"] and "diverged" in stopped["reason"]
    assert pd.isna(stopped["pos_rms"]) and pd.isna(stopped["pos_max"]) and pd.isna(stopped["effort_l2"])
    assert "nan" not in path.read_text().lower()
    assert 1e160 not in best(table, 5)["gains.kR"].to_numpy()


FLY = ["sim.duration=0.5"]
RESUMED = {  # command, its smallest size, and a finished part of its resume folder to delete
    "sweep": (
        ["sweep", *FLY, "sweep.grid.kR=5.75", "sweep.grid.kq=5.75,9", "sweep.grid.kv=2.575,5.05"]
        + ["sweep.grid.kOmega=2.575", "sweep.chunk_size=1"],
        ".sweep/chunk_00001.csv",
    ),
    "lambda": (
        ["study", "lambda", *FLY, "study.lam.curve=0,2", "study.lam.joint=0,1", "sweep.grid.kR=5.75"]
        + ["sweep.grid.kv=2.575", "sweep.grid.kOmega=2.575", "sweep.grid.kq=5.75,9", "sweep.chunk_size=1"],
        "sweeps/*/.sweep/chunk_00001.csv",
    ),
    "sensitivity": (
        ["study", "sensitivity", *FLY, "study.sensitivity.samples=2", "study.sensitivity.lams=[1]"],
        ".sensitivity/sample_00001.json",
    ),
    "tasks": (
        ["study", "tasks", "study.tasks.count=3", "study.tasks.families=[maze]", "study.tasks.duration=1"]
        + ["study.tasks.chunk_size=2", "sim.engine=numpy", "study.tasks.lams=[2]"],
        ".tasks/chunk_00001.json",
    ),
}


@pytest.mark.slow
@pytest.mark.parametrize("command", list(RESUMED))
def test_a_resumed_study_writes_the_same_bytes(tmp_path, command):
    args, lost = RESUMED[command]
    whole, resumed = tmp_path / "whole", tmp_path / "resumed"
    for out in (whole, resumed):
        run_rmp([*args, "--quiet", "--workers", "1", "--out", str(out)])
    sorted(resumed.glob(lost))[0].unlink()  # as if stopped before it finished
    run_rmp([*args, "--quiet", "--workers", "1", "--out", str(resumed)])
    tables = sorted(
        p.relative_to(whole) for p in whole.rglob("*.csv") if not any(s.startswith(".") for s in p.parts)
    )
    assert tables
    for rel in tables:
        assert (whole / rel).read_bytes() == (resumed / rel).read_bytes(), rel


def test_flights_save_keeps_the_out_rules_and_plot_refuses_what_is_not_a_figure(tmp_path, monkeypatch):
    from rmp import api
    from rmp.errors import UserError

    monkeypatch.chdir(tmp_path)
    flights = api.fly("sim.duration=0.2", controller="euclidean")
    with pytest.raises(UserError, match="names no folder"):
        flights.save("")
    assert list(tmp_path.iterdir()) == []
    other = tmp_path / "other"
    other.mkdir()
    (other / "summary.json").write_text("mine\n")
    (other / "notes.txt").write_text("mine\n")
    with pytest.raises(UserError, match="already holds files"):
        flights.save(other)
    assert (other / "summary.json").read_text() == "mine\n"
    assert flights.save(tmp_path / "run") and flights.save(tmp_path / "run")  # its own folder again
    assert flights.save(other, force=True) and (tmp_path / "elsewhere.txt").write_text("x")  # not confined
    for bad in ({"ax": 5}, {"fig": "x"}, {"ax": ["a"] * 5}):
        with pytest.raises(UserError, match="ax must be five axes|fig must be a matplotlib Figure"):
            flights.plot(**bad)


@pytest.mark.parametrize("content", [b"", b"\xff\xfe\x00\x01binary"])
def test_plot_of_an_empty_or_binary_file_says_what_it_could_not_read(tmp_path, content):
    afile = tmp_path / "afile"
    afile.write_bytes(content)
    _refused(["plot", afile], f"{afile} is a file, not a folder")
    folder = tmp_path / "folder"
    folder.mkdir()
    (folder / "notes.csv").write_bytes(content)
    _refused(["plot", folder], "none of its files (notes.csv) is one it draws from")
    assert sorted(p.name for p in tmp_path.rglob("*")) == ["afile", "folder", "notes.csv"]
