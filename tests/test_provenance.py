"""Provenance: rmp's own git commit (not the current folder's), one resolved config per law,
and `rmp simulate --config` re-running a saved run exactly."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import pytest
import yaml

from rmp.output.provenance import rmp_git
from tests.conftest import assert_provenance, assert_refused, run_rmp

needs_git = pytest.mark.skipif(shutil.which("git") is None, reason="git is not installed")


def _git(*args, cwd):
    return subprocess.run(["git", *args], cwd=cwd, check=True, capture_output=True, text=True).stdout.strip()


def _repo(path: Path) -> Path:
    path.mkdir(parents=True)
    _git("init", "-q", cwd=path)
    for key, value in (("user.email", "t@example.org"), ("user.name", "t")):
        _git("config", key, value, cwd=path)
    return path


@needs_git
def test_the_commit_is_that_of_the_checkout_holding_the_package(tmp_path):
    repo = _repo(tmp_path / "rmp-checkout")
    (repo / "rmp").mkdir()
    (repo / "rmp" / "a.py").write_text("x = 1\n")
    _git("add", ".", cwd=repo)
    _git("commit", "-qm", "one", cwd=repo)
    assert rmp_git(repo / "rmp") == {"git_commit": _git("rev-parse", "HEAD", cwd=repo), "git_dirty": False}
    (repo / "rmp" / "a.py").write_text("x = 2\n")
    assert rmp_git(repo / "rmp")["git_dirty"] is True
    (repo / "notes.txt").write_text("not rmp's\n")  # outside the package: not dirty by it
    _git("checkout", "-q", "rmp/a.py", cwd=repo)
    assert rmp_git(repo / "rmp")["git_dirty"] is False


@needs_git
def test_a_package_installed_inside_another_repository_has_no_commit(tmp_path):
    project = _repo(tmp_path / "someone-elses-project")
    installed = project / ".venv" / "lib" / "site-packages" / "rmp"
    installed.mkdir(parents=True)
    (project / "README").write_text("x\n")
    _git("add", "README", cwd=project)
    _git("commit", "-qm", "theirs", cwd=project)
    assert rmp_git(installed) == {"git_commit": None, "git_dirty": None}
    outside = tmp_path / "plain" / "rmp"
    outside.mkdir(parents=True)
    assert rmp_git(outside) == {"git_commit": None, "git_dirty": None}


def test_a_saved_config_reruns_the_run_exactly(tmp_path):
    first, again, one = tmp_path / "first", tmp_path / "again", tmp_path / "one"
    run_rmp(
        ["simulate", "--quiet", "--out", str(first), "experiment=inexact", "gains.kq=7", "sim.duration=1"]
    )
    record = assert_provenance(first, "simulate")
    assert record["overrides"] == ["experiment=inexact", "gains.kq=7", "sim.duration=1"]
    laws = ("euclidean", "preconditioned")
    assert record["config_files"] == [f"config_inexact_{c}.yaml" for c in laws]
    for c in laws:  # one YAML document each, as the run flew it
        saved = yaml.safe_load((first / f"config_inexact_{c}.yaml").read_text())
        assert saved["controller"]["name"] == c and saved["gains"]["kq"] == 7.0
    run_rmp(["simulate", "--quiet", "--out", str(again), "--config", str(first)])
    written = sorted(p.relative_to(first) for p in (first / "data").glob("*.csv"))
    assert written and written == sorted(p.relative_to(again) for p in (again / "data").glob("*.csv"))
    for rel in written:
        assert (again / rel).read_bytes() == (first / rel).read_bytes(), rel
    run_rmp(
        ["simulate", "--quiet", "--out", str(one), "--config", str(first / "config_inexact_euclidean.yaml")]
        + ["sim.duration=0.5"]
    )
    runs = sorted(p.name for p in (one / "data").glob("inexact_f*_errors_control.csv"))
    assert runs == ["inexact_f10_u100_euclidean_errors_control.csv"]
    assert yaml.safe_load((one / "config_inexact_euclidean.yaml").read_text())["sim"]["duration"] == 0.5


@pytest.mark.parametrize(
    "extra, fragment",
    [
        (["controller=hybrid"], "would choose a config group"),
        (["gains.kx=3"], "unknown key 'gains.kx'; keys under 'gains': kR, kq, kv, kOmega"),
        (["gains.kq=fast"], "gains.kq: Value 'fast'"),
        (["--gains", "g.yaml"], "--config and --gains: choose one"),
        (["experiment.name=inexact"], "experiment.name cannot change: it names the config group"),
    ],
)
def test_overrides_on_a_saved_config_are_refused_clearly(tmp_path, extra, fragment):
    saved = tmp_path / "config_exact_euclidean.yaml"
    from rmp.config.compose import compose, to_yaml

    saved.write_text(to_yaml(compose(["controller=euclidean"])))
    out = tmp_path / "out"
    assert_refused(["simulate", "--config", saved, "--out", out, *extra], fragment, out)


def test_an_older_config_takes_the_defaults_of_the_keys_it_lacks_and_folders_fly_one_experiment(tmp_path):
    from rmp.config.compose import compose, to_yaml
    from rmp.config.saved import simulate_configs

    full = yaml.safe_load(to_yaml(compose(["controller=euclidean", "gains.kq=7"])))
    older = {k: v for k, v in full.items() if k != "tune"}  # as written before rmp tune existed
    (tmp_path / "config_exact_euclidean.yaml").write_text(yaml.safe_dump(older))
    (cfg,), _, notes = simulate_configs([], config=tmp_path)
    assert cfg.gains.kq == 7 and cfg.tune.iterations == compose().tune.iterations
    assert notes and "take the defaults: tune." in notes[0]
    other = yaml.safe_load(to_yaml(compose(["experiment=inexact", "controller=euclidean"])))
    (tmp_path / "config_inexact_euclidean.yaml").write_text(yaml.safe_dump(other))
    out = tmp_path / "out"
    assert_refused(
        ["simulate", "--config", tmp_path, "--out", out], "holds configs of several experiments", out
    )


@pytest.mark.parametrize(
    "text, fragment",
    [
        ("foo: 1\n", "unknown key 'foo'; keys at the top level: maze, field"),
        ("gains:\n  kq: abc\n", "gains.kq: Value 'abc'"),
        ("maze:\n  z_min: 0\n", "missing key"),
        ("- 1\n- 2\n", "not a config"),
        ("a: [\n", "--config"),
    ],
)
def test_a_damaged_saved_config_is_refused_with_its_key(tmp_path, text, fragment):
    saved = tmp_path / "config.yaml"
    saved.write_text(text)
    out = tmp_path / "out"
    assert_refused(["simulate", "--config", saved, "--out", out], fragment, out)
    assert_refused(["simulate", "--config", tmp_path / "none", "--out", out], "no such file or folder", out)
