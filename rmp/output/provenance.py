"""provenance.json: what made an output folder (rmp's version and own git commit, the command
line and its overrides, the platform and package versions), written by every command."""

from __future__ import annotations

import json
import platform
import shlex
import subprocess
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path
from typing import Optional, Sequence

from rmp import __version__
from rmp.output import files

PACKAGES = (
    "rmp",
    "numpy",
    "scipy",
    "jax",
    "jaxlib",
    "pandas",
    "matplotlib",
    "hydra-core",
    "omegaconf",
    "typer",
    "pillow",
)
PACKAGE_DIR = Path(__file__).resolve().parent.parent
TRACKED = ("rmp", "conf", "pyproject.toml", "constraints.txt")  # what makes rmp's results


def _git(*args: str, cwd: Path) -> Optional[str]:
    try:
        proc = subprocess.run(["git", *args], capture_output=True, text=True, check=False, cwd=cwd)
    except OSError:
        return None
    return proc.stdout.strip() if proc.returncode == 0 else None


def rmp_git(package_dir: Path = PACKAGE_DIR) -> dict:
    """The commit and dirty flag of the checkout rmp runs from; both null for an installed
    wheel, even one inside another project's repository (its top level must hold this package)."""
    top = _git("rev-parse", "--show-toplevel", cwd=package_dir)
    if top is None or Path(top).resolve() != package_dir.parent:
        return {"git_commit": None, "git_dirty": None}
    status = _git("status", "--porcelain", "--", *TRACKED, cwd=package_dir.parent)
    return {
        "git_commit": _git("rev-parse", "HEAD", cwd=package_dir),
        "git_dirty": None if status is None else bool(status),
    }


def versions() -> dict:
    """The installed version of each package rmp's results depend on (null if absent)."""
    found = {}
    for name in PACKAGES:
        try:
            found[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            found[name] = None
    return found


def record(command: Sequence[str], overrides: Sequence[str] = (), config_files: Sequence[str] = ()) -> dict:
    """The provenance of one command: its ``command`` line, the overrides it composed (a gains
    file's included) and the config files it wrote, beside versions, git and platform."""
    return {
        "rmp_version": __version__,
        **rmp_git(),
        "command": shlex.join(command),
        "overrides": list(overrides),
        "config_files": list(config_files),
        "created_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "platform": {
            "python": platform.python_version(),
            "system": platform.platform(),
            "machine": platform.machine(),
        },
        "packages": versions(),
    }


def output(outputs: dict, command: Sequence[str], overrides: Sequence[str] = ()) -> dict[Path, str]:
    """{provenance.json: the record} for a command that writes ``outputs`` (its config files named)."""
    config_files = sorted(str(p) for p in outputs if files.is_config(p))
    return {Path(files.PROVENANCE): json.dumps(record(command, overrides, config_files), indent=2) + "\n"}
