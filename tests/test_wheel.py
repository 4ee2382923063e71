"""The built wheel carries the config tree: an installed rmp works outside the checkout."""

from __future__ import annotations

import subprocess
import sys
import sysconfig
import venv
import zipfile
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_wheel_installs_and_finds_its_configs(tmp_path, monkeypatch):
    dist = tmp_path / "dist"
    subprocess.run(
        [sys.executable, "-m", "build", "--wheel", "--no-isolation", "--outdir", str(dist), str(ROOT)],
        check=True,
        capture_output=True,
    )
    (wheel,) = dist.glob("rmp-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    assert "rmp/conf/config.yaml" in names and "rmp/geometry/metric.py" in names
    assert "rmp/examples/maze_follower.py" in names

    env_dir = tmp_path / "venv"
    venv.EnvBuilder(with_pip=True).create(env_dir)
    py = env_dir / "bin" / "python"
    subprocess.run(
        [str(py), "-m", "pip", "install", "--quiet", "--no-deps", "--no-index", str(wheel)],
        check=True,
        capture_output=True,
    )
    # The dependencies come from this test run's environment, not from the checkout.
    site = subprocess.run(
        [str(py), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        check=True,
        capture_output=True,
        text=True,
    ).stdout.strip()
    Path(site, "deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")

    outside = tmp_path / "elsewhere"
    outside.mkdir()
    rmp = env_dir / "bin" / "rmp"
    monkeypatch.delenv("PYTHONPATH", raising=False)  # the wheel alone: no checkout on the path
    where = subprocess.run(
        [str(py), "-c", "import rmp, rmp.config.compose as c; print(rmp.__file__); print(c.config_dir())"],
        cwd=outside,
        check=True,
        capture_output=True,
        text=True,
    ).stdout.split()
    assert all(Path(p).is_relative_to(env_dir) for p in where), where
    help_ = subprocess.run([str(rmp), "--help"], cwd=outside, capture_output=True, text=True)
    assert help_.returncode == 0 and "config" in help_.stdout
    cfg = subprocess.run(
        [str(rmp), "config", "controller=preconditioned", "controller.lam=3"],
        cwd=outside,
        capture_output=True,
        text=True,
    )
    assert cfg.returncode == 0, cfg.stderr
    assert yaml.safe_load(cfg.stdout)["controller"]["lam"] == 3
    mine = subprocess.run(  # the README's user-field example, outside any clone
        [str(rmp), "reference", "--quiet", "--out", "ref", "field=python"]
        + ["field._target_=rmp.examples.maze_follower.corridors", "sim.engine=numpy"],
        cwd=outside,
        capture_output=True,
        text=True,
    )
    assert mine.returncode == 0, mine.stderr
    assert (outside / "ref" / "data" / "trajectory.csv").is_file()


def test_an_editable_install_reads_the_checkouts_conf_and_holds_no_copy():
    """pip install -e (what make does) must not leave a stale rmp/conf in site-packages."""
    import json
    from importlib import metadata

    import rmp.config.compose as compose

    dist = metadata.distribution("rmp")
    direct = json.loads(dist.read_text("direct_url.json") or "{}")
    if not direct.get("dir_info", {}).get("editable"):
        pytest.skip("rmp is not installed in editable mode here")
    assert compose.config_dir() == ROOT / "conf"
    site = Path(dist.locate_file(""))
    assert not (site / "rmp" / "conf").exists(), f"a stale copy of conf/ in {site}"
