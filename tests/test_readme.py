"""Every command of the README runs as written, in order, from a clone's root: the shell lines
through rmp's own entry point (shlex splits them as the shell would), shortened by overrides
appended at the end; the Python blocks as they stand. `make reproduce` and `rmp verify
outputs/paper` are what CI itself runs (.ci/run), so they are checked to be there, not run."""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import pytest

from tests.conftest import run_rmp

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()
BLOCKS = re.findall(r"```(sh|python)\n(.*?)```", README, re.S)
GUIDE = re.findall(
    r"```python\n(.*?)```", (ROOT / "docs" / "api.md").read_text(), re.S
)  # README points at it
PREFIX = ".venv/bin/rmp"
SHELL = [line for lang, block in BLOCKS if lang == "sh" for line in block.splitlines() if line.strip()]
CI_RUNS = ("make reproduce", "make test", f"{PREFIX} reproduce --out outputs/paper --workers 2")
CI_RUNS += (f"{PREFIX} verify outputs/paper",)

FLY = ["sim.duration=0.5"]
EASY = ["sweep.success.final_tol=1", "sweep.success.settle_time=0.2", "sweep.success.settle_tol=1"]
EASY += ["sweep.success.settle_att_tol=2"]
SHORTER = {  # appended to each command (a later override wins), so that it runs in seconds
    "simulate": FLY,
    "sweep": FLY + EASY,
    "compare": ["sim.duration=1", "compare.gain_sets=[euclidean]", "compare.tensors=[exact]"],
    "diagnose": ["sim.duration=1", "diagnose.dt=0.1"],
    "study": FLY
    + ["study.robustness.samples=2", "study.sensitivity.samples=2", "study.stability.lams=[1]"]
    + ["study.stability.window=0.25", "study.geodesics.starts=1", "study.geodesics.lams=[0,10]"]
    + ["study.geodesics.angles=[0]", "study.geodesics.length=0.3"]
    + ["study.tasks.count=3", "study.tasks.families=[maze]", "study.tasks.duration=1"],
    "tune": FLY + EASY + ["tune.iterations=2"],
}
GRID = {"kR": "5.75", "kq": "5.75", "kv": "2.575", "kOmega": "2.575", "lam": "0,2"}


def _argv(line: str) -> list[str]:
    words = shlex.split(line, comments=True)
    assert words[0] == PREFIX, line
    argv = words[1:]
    command = argv[0] if argv else ""
    if "--help" in argv or command not in SHORTER or "--config" in argv and command == "simulate":
        return argv + (["sim.duration=0.5"] if "--config" in argv else [])
    extra = list(SHORTER[command])
    if command == "sweep":  # one or two values on each axis the line does not set
        given = {w.split("=")[0].removeprefix("sweep.grid.") for w in argv if w.startswith("sweep.grid.")}
        extra += [f"sweep.grid.{k}={v}" for k, v in GRID.items() if k not in given and k != "lam"]
        extra += ["sweep.grid.lam=0,2"] if "lam" in given else []
    return argv + extra


def test_the_readme_names_only_commands_this_test_or_ci_runs():
    ci = (ROOT / ".ci" / "run").read_text()
    assert "make test" in ci and "make reproduce" in ci and "rmp verify outputs/paper" in ci
    for line in SHELL:
        command = line.split("#")[0].strip()
        assert command.startswith(f"{PREFIX} ") or command in CI_RUNS, line


@pytest.mark.slow
def test_every_readme_command_runs_in_order(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # outputs/... under a fresh folder, as in a fresh clone
    ran = 0
    for line in SHELL:
        if line.split("#")[0].strip() in CI_RUNS or not line.startswith(PREFIX):
            continue
        argv = _argv(line)
        if argv[0] in ("sweep", "compare", "study"):  # in this process: workers are test_sweep.py's
            argv = [w for i, w in enumerate(argv) if "--workers" not in argv[i - 1 : i + 1]] + [
                "--workers",
                "1",
            ]
        run_rmp(argv)
        ran += 1
    assert ran >= 20
    assert (tmp_path / "outputs" / "again" / "provenance.json").is_file()
    assert (tmp_path / "outputs" / "swl" / "figures" / "sweep_exact_preconditioned.png").is_file()


def test_the_readme_is_an_entry_point_not_a_manual():
    assert len(README.splitlines()) <= 250


@pytest.mark.slow
def test_every_readme_and_api_guide_python_block_runs(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    blocks = [block for lang, block in BLOCKS if lang == "python" and "(abridged)" not in block]
    blocks += GUIDE
    assert len(blocks) >= 6
    for block in blocks:
        exec(
            compile(block.replace('"gains.kq=5")', '"gains.kq=5", "sim.duration=0.5")'), "README", "exec"), {}
        )
