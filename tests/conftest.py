"""Shared fixtures: the default config and its maze and references, built once per session."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import numpy as np
import pytest

# Compiled flights of the tests go to a cache of their own (shared by the xdist workers and the
# processes the tests start), not to the user's.
os.environ.setdefault("RMP_JAX_CACHE", str(Path(tempfile.gettempdir()) / "rmp-tests-jax-cache"))

from rmp.config.compose import compose
from rmp.flights.experiment import build_field, build_maze, build_reference

FD8 = ((1, 4 / 5), (2, -1 / 5), (3, 4 / 105), (4, -1 / 280))


def central_difference(f, t, h):
    """8th-order central difference of f at t (f maps arrays of t to arrays)."""
    return sum(c * (f(t + k * h) - f(t - k * h)) for k, c in FD8) / h


@pytest.fixture(scope="session")
def cfg():
    return compose([])


@pytest.fixture(scope="session")
def maze(cfg):
    return build_maze(cfg)


@pytest.fixture(scope="session")
def X(cfg, maze):
    return build_field(cfg, "field", maze)


@pytest.fixture(scope="session")
def curves(cfg, maze):
    return {name: build_reference(cfg, name, maze) for name in ("field", "alt_field")}


@pytest.fixture(scope="session")
def rng():
    return np.random.default_rng(2026)


def assert_refused(args, fragment, out):
    """``rmp ARGS`` fails as a user error: exit 2, one line naming ``fragment`` on stderr, no
    traceback, and nothing written to ``out``. Run in this process (fast); the contract of a
    real process, exit code and stderr, is tests/test_cli.py's."""
    from typer.testing import CliRunner

    from rmp.cli import app

    result = CliRunner().invoke(app, [str(a) for a in args])
    assert result.exit_code == 2, (result.output, result.exception)
    assert fragment in result.stderr and len(result.stderr.strip().splitlines()) == 1, result.stderr
    assert "Traceback" not in result.output
    assert not out.exists()


def run_rmp(args):
    """Run ``rmp ARGS`` in this process; it must succeed. Returns its output."""
    from typer.testing import CliRunner

    from rmp.cli import app

    result = CliRunner().invoke(app, args, catch_exceptions=False)
    assert result.exit_code == 0, result.output
    return result.output


def run_python(code, timeout=300, **options):
    """Run ``code`` in a fresh interpreter (``options``: subprocess's cwd, env); it must
    succeed. Returns what it printed."""
    import subprocess
    import sys

    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=timeout, **options
    )
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout.strip()


def assert_provenance(out, command):
    """``out/provenance.json`` names the command, rmp's version and the packages, and each
    config file it lists is there and is one config that ``rmp simulate --config`` can load."""
    import json

    from rmp.config.saved import load

    record = json.loads((out / "provenance.json").read_text())
    assert record["command"].startswith(f"rmp {command}"), record["command"]
    assert record["rmp_version"] and record["packages"]["numpy"] and record["platform"]["python"]
    assert {"git_commit", "git_dirty", "overrides", "created_utc"} <= set(record)
    for name in record["config_files"]:
        load(out / name)
    return record
