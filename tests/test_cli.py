"""The command line: config composition, one-line errors with exit code 2, reproduce."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from typer.testing import CliRunner

from rmp.cli import app
from tests.conftest import assert_provenance

runner = CliRunner()
RMP = [sys.executable, "-m", "rmp"]


def test_help_lists_the_commands():
    result = runner.invoke(app, ["--help"])
    assert result.exit_code == 0
    for command in (
        "config",
        "erratum",
        "reference",
        "simulate",
        "sweep",
        "plot",
        "animate",
        "reproduce",
        "verify",
    ):
        assert command in result.output


COMMANDS = {  # command path: whether it takes overrides
    ("config",): True,
    ("reference",): True,
    ("simulate",): True,
    ("sweep",): True,
    ("compare",): True,
    ("diagnose",): True,
    ("tune",): True,
    ("study", "lambda"): True,
    ("study", "robustness"): True,
    ("study", "sensitivity"): True,
    ("reproduce",): True,
    ("erratum",): False,
    ("plot",): False,
    ("animate",): False,
    ("verify",): False,
}


@pytest.mark.parametrize("path, overrides", COMMANDS.items(), ids=["_".join(p) for p in COMMANDS])
def test_each_commands_help_has_an_example_and_the_config_groups(path, overrides):
    """The example is the command itself, and its overrides compose; the groups with more than
    one option are those of the packaged conf/ tree, listed here by walking it."""
    import shlex

    from rmp.config.compose import RAW_KEYS, compose_sweep, config_dir

    result = CliRunner(env={"COLUMNS": "400"}).invoke(app, [*path, "--help"])
    assert result.exit_code == 0
    lines = result.output.splitlines()
    examples = [line.strip() for line in lines if line.strip().startswith(f"rmp {' '.join(path)} ")]
    assert examples, result.output
    for example in examples:
        words = shlex.split(example)[1 + len(path) :]
        values = {
            i + 1 for i, w in enumerate(words) if w.startswith("--") and w not in ("--log-errors", "--hybrid")
        }
        given = [w for i, w in enumerate(words) if not w.startswith("--") and i not in values]
        if overrides:
            compose_sweep(given, raw=RAW_KEYS)
        else:
            assert all("=" not in w for w in given), example
    groups = {d.name: sorted(f.stem for f in d.glob("*.yaml")) for d in config_dir().iterdir() if d.is_dir()}
    for group, options in groups.items():
        shown = any(line.strip().startswith(f"{group}: {', '.join(options)}") for line in lines)
        assert shown == (overrides and len(options) > 1), (group, result.output)


def test_flags_take_no_value():
    """--quiet and the other switches are plain flags (no --no-quiet, no value)."""
    import typer.main

    click_app = typer.main.get_command(app)
    for path in COMMANDS:
        cmd = click_app
        for word in path:
            cmd = cmd.commands[word]
        for param in cmd.params:
            if param.name in ("quiet", "hybrid", "log_errors"):
                assert param.is_flag and not param.secondary_opts
                assert param.opts == ["--" + param.name.replace("_", "-")] and not param.metavar


def test_version_is_the_packages():
    from importlib.metadata import version

    result = runner.invoke(app, ["--version"])
    assert result.exit_code == 0 and result.output.strip() == f"rmp {version('rmp')}"


@pytest.mark.parametrize(
    "args, fragment",
    [
        (["simulate", "--cfg", "job"], "--cfg is Hydra's flag, not rmp's: rmp config OVERRIDES"),
        (["sweep", "-m", "gains.kq=1,2"], "-m is Hydra's flag, not rmp's: rmp sweep sweep.grid.KEY="),
        (["simulate", "--info"], "--info is Hydra's flag, not rmp's"),
        (["simulate", "--nosuch"], "unknown option --nosuch: overrides are KEY=VALUE"),
    ],
)
def test_hydras_flags_are_answered_with_rmps_equivalent(args, fragment, tmp_path):
    from tests.conftest import assert_refused

    assert_refused([args[0], "--out", tmp_path / "run", *args[1:]], fragment, tmp_path / "run")


def test_a_run_cut_short_by_the_duration_says_so():
    from rmp.config.compose import compose
    from rmp.flights.experiment import fly

    (message,) = fly(compose(["sim.duration=0.5"])).message
    assert message.startswith("reached sim.duration = 0.5 s (the reference goes on to t_f = ")
    assert fly(compose(["sim.duration=100", "sim.engine=numpy", "sim.control_rate=50"])).message == (
        "reached the end of the reference",
    )


def test_config_applies_overrides_and_picks_the_papers_gains():
    result = runner.invoke(
        app,
        [
            "config",
            "controller=preconditioned",
            "controller.lam=2.5",
            "controller.tensor=as_printed",
            "experiment=inexact",
        ],
    )
    assert result.exit_code == 0, result.output
    cfg = yaml.safe_load(result.output)
    assert cfg["controller"]["lam"] == 2.5 and cfg["controller"]["tensor"] == "as_printed"
    assert cfg["gains"] == {"kR": 20.0, "kq": 5.75, "kv": 10.0, "kOmega": 7.525}  # Section V-B


@pytest.mark.parametrize(
    "override, fragment",
    [
        (
            "saturation.bogus=1",
            "unknown key 'saturation.bogus'; keys under 'saturation': f_min, f_max, tau_max",
        ),
        ("nosuch=1", "unknown key 'nosuch'"),
        ("saturation=nosuch", "unknown option 'nosuch' for 'saturation'; allowed: paper"),
        ("saturation.f_max==", "bad override"),
        ("+gains.kr=50", "unknown key 'gains.kr'; keys under 'gains': kR, kq, kv, kOmega"),  # the schema
        ("+sim.foo=1", "unknown key 'sim.foo'; keys under 'sim': control_rate"),
        ("+field.speed=1", "unknown key 'field.speed'; keys under 'field': kind, v0"),
        ("gains.kq=abc", "gains.kq: Value 'abc' of type 'str' could not be converted to Float"),
        ("sim.substeps=1.5", "sim.substeps: Value '1.5' of type 'float' could not be converted to Integer"),
        ("controller=hybrid +controller.switch.qq=3", "unknown key 'controller.switch.qq'"),
    ],
)
def test_bad_overrides_are_one_line_errors_with_exit_2(override, fragment, tmp_path):
    proc = subprocess.run(
        RMP + ["config", *override.split()], capture_output=True, text=True, cwd=tmp_path, check=False
    )
    assert proc.returncode == 2
    assert fragment in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
    assert "Traceback" not in proc.stderr and proc.stdout == ""


@pytest.mark.slow
def test_reproduce_is_complete_and_identical_for_one_and_two_workers(tmp_path):
    """The two-worker run adds the hybrid law (--hybrid): the paper's files must not change."""
    hashes = {}
    for workers in (1, 2):
        out = tmp_path / f"w{workers}"
        result = runner.invoke(
            app, ["reproduce", "--out", str(out), "--workers", str(workers)] + ["--hybrid"] * (workers == 2)
        )
        assert result.exit_code == 0, result.output
        assert "stage times:" in result.output and "total" in result.output
        verified = runner.invoke(app, ["verify", str(out)])
        assert verified.exit_code == 0, verified.output
        for said in (result.stdout, verified.stdout):  # both end with the one-minute answer
            tail = said.strip().splitlines()
            start = max(i for i, line in enumerate(tail) if line.startswith("Summary:"))
            assert len(tail) - start <= 8 and max(map(len, tail[start:])) <= 100, tail[start:]
            assert "integral curve" in tail[start + 1] and "REPORT.md" in tail[-1]
        assert_the_reports_claims_hold(out)
        manifest = json.loads((out / "manifest.json").read_text())
        hashes[workers] = manifest["csv_sha256"]
        assert manifest["packages"]["numpy"] and manifest["platform"]["python"]
        assert "config_exact_euclidean.yaml" in assert_provenance(out, "reproduce")["config_files"]
        laws = ("euclidean", "preconditioned") + ("hybrid",) * (workers == 2)
        assert set(manifest["configs"]) == {f"{e}_{c}" for e in ("exact", "inexact") for c in laws}
        table = pd.read_csv(out / "data" / "erratum.csv")
        assert (table["exact_max_rel_err"] < 1e-9).all()
        assert not [p for p in out.rglob("*") if p.name.endswith(".tmp")]
    hybrid = {k for k in hashes[2] if "hybrid" in k}
    assert "data/exact_f10_u100_hybrid_errors_control.csv" in hybrid
    assert hashes[1] == {k: v for k, v in hashes[2].items() if k not in hybrid}
    assert "Hybrid law (docs/studies.md)" in (tmp_path / "w2" / "REPORT.md").read_text()
    damaged = tmp_path / "damaged"
    shutil.copytree(tmp_path / "w1", damaged)
    (damaged / "figures" / "exact_f10_u100.png").write_bytes(b"\x89PNG junk")
    assert "does not decode as an image" in runner.invoke(app, ["verify", str(damaged)]).stderr
    shutil.copy(tmp_path / "w1" / "figures" / "exact_f10_u100.png", damaged / "figures")
    (damaged / "manifest.json").write_text('{"csv_sha256": ["data/trajectory.csv"]}')
    refused = runner.invoke(app, ["verify", str(damaged)])
    assert refused.exit_code == 2 and "csv_sha256 must map file paths" in refused.stderr
    report = (tmp_path / "w1" / "REPORT.md").read_text()
    assert "lower position error: **" in report and "figures/exact_f10_u100.png" in report
    edited = tmp_path / "edited"  # W5: the report's numbers are hashed too
    shutil.copytree(tmp_path / "w1", edited)
    (edited / "REPORT.md").write_text(
        report.replace("lower position error: **", "lower position error: **99 % ", 1)
    )
    refused = runner.invoke(app, ["verify", str(edited)])
    assert refused.exit_code == 2 and "REPORT.md does not match its sha256" in refused.stderr, refused.output
    (edited / "REPORT.md").write_bytes(b"\xff\xfe\x00binary")
    assert runner.invoke(app, ["verify", str(edited)]).exit_code == 2


def assert_the_reports_claims_hold(out: Path) -> None:
    """Over REPORT.md's own tables: no sentence calls a measure unchanged, and no comparison is
    said to tie on every measure, whose difference exceeds its own numerical error (recomputed
    here from the difference at both rates: |d - d_fine| 4/3 + 1e-9 max(|a|, |b|)); and the
    issue's examples, measured by an independent simulator, read as clear changes."""
    from rmp.output import verdict as text

    report = (out / "REPORT.md").read_text()
    paired = pd.read_csv(out / "compare_paired.csv")
    verdicts = pd.read_csv(out / "compare_verdicts.csv")
    whole = paired[(paired["segment"] == "all") & (paired["tensor"] == "exact")].copy()
    error = (whole["diff"] - whole["diff_fine"]).abs() * 4 / 3
    error += 1e-9 * np.maximum(whole["base"].abs(), whole["value"].abs())
    whole["clear"] = (whole["diff"].abs() > error) & (np.sign(whole["diff"]) == np.sign(whole["diff_fine"]))
    kinds = {"tracking": ("pos_rms", "vel_rms", "pos_settled"), "effort": ("u2_l2", "u2_peak")}
    sentences = [line for line in report.splitlines() if line.startswith("  - At λ = ")]
    tied = [line for line in report.splitlines() if line.startswith("  - Every measure ties")]
    checked = 0
    for v in verdicts[verdicts["tensor"] == "exact"].itertuples():
        rows = whole[(whole["experiment"] == v.experiment) & (whole["gain_set"] == v.gain_set)]
        rows = rows[rows["lam"] == v.lam].set_index("measure")
        title = text.TITLES[v.experiment]
        where = f"At λ = {v.lam:g} on {title}, with {text.gains_text(v.gain_set)} "
        (said,) = [line for line in sentences if where in line] or [""]
        for kind, names in kinds.items():
            if f"unchanged {kind}" in said:
                assert not rows.loc[list(names), "clear"].any(), (said, rows.loc[list(names)])
        if not said:  # a comparison without a sentence ties on every measure
            assert v.outcome == "tie" and not rows["clear"].any(), (v, rows)
            assert any(f"λ = {v.lam:g}" in line for line in tied)
        elif v.outcome not in ("failed", "unresolved"):  # each clear difference is named
            for name in rows.index[rows["clear"]]:
                assert text.LABELS[name][0] in said, (name, said)
                checked += 1
    assert checked
    preconditioned = whole[(whole["experiment"] == "exact") & (whole["gain_set"] == "preconditioned")]
    effort = preconditioned[(preconditioned["lam"] == 1.0)].set_index("measure").loc["u2_l2"]
    assert effort["verdict"] == "worse" and 0.10 < effort["rel_diff"] < 0.16  # 663 -> 747 (+12.6 %)
    other = whole[(whole["experiment"] == "inexact") & (whole["lam"] == 2.0)]
    for label in ("euclidean", "preconditioned"):  # effort +15 %, peak +28 % / +32 %
        rows = other[other["gain_set"] == label].set_index("measure")
        assert rows.loc["u2_l2", "verdict"] == rows.loc["u2_peak", "verdict"] == "worse", rows
    assert "Every measure ties at λ = 0.5 with the paper's Euclidean gains and the paper's" not in report


def test_module_entry_point_matches_console_script(tmp_path):
    """``python -m rmp`` and the installed ``rmp`` script are the same program."""
    module = subprocess.run(
        RMP + ["config", "controller=hybrid"], capture_output=True, text=True, cwd=tmp_path
    )
    script = subprocess.run(
        [str(Path(sys.executable).with_name("rmp")), "config", "controller=hybrid"],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert module.returncode == script.returncode == 0, module.stderr + script.stderr
    assert module.stdout == script.stdout and "name: hybrid" in module.stdout
