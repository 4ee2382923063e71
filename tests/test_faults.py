"""Faults (docs/reliability.md): signals to the parent, a killed worker. Real processes: the
contract is about exit codes, what is kept and what is left running."""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import pandas as pd
import psutil
import pytest

GRID = [
    "sim.duration=4",
    "sweep.chunk_size=2",
    "sweep.grid.kR=5.75",
    "sweep.grid.kq=5.75,10.5",
    "sweep.grid.kv=5.05,7.525,10",
    "sweep.grid.kOmega=2.575,5.05,7.525,10",
]  # 24 points, 12 chunks: several rounds of work remain when the first chunk is in
POINTS = 24

pytestmark = pytest.mark.slow  # processes started, signalled and killed: CI's make test-slow


def _start(out):
    command = [sys.executable, "-m", "rmp", "sweep", "--workers", "2", "--quiet", "--out", str(out), *GRID]
    return subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _first_chunk(proc, out, timeout=120.0):
    """Wait until a chunk is checkpointed while the sweep still runs; its worker processes."""
    start = time.monotonic()
    while not list((out / ".sweep").glob("chunk_*.csv")):
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() - start < timeout, "no chunk finished"
        time.sleep(0.1)
    return [c for c in psutil.Process(proc.pid).children(recursive=True) if c.is_running()]


def _gone(processes, timeout=15.0):
    _, alive = psutil.wait_procs(processes, timeout=timeout)
    return not alive


def _resumes(out):
    done = subprocess.run(
        [sys.executable, "-m", "rmp", "sweep", "--workers", "2", "--quiet", "--out", str(out), *GRID],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    table = pd.read_csv(next(out.glob("sweep_*.csv")))
    assert len(table) == POINTS and list(table["index"]) == list(range(POINTS))


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_sigterm_or_sigint_to_the_parent_stops_promptly_and_keeps_finished_chunks(tmp_path, sig):
    out = tmp_path / "sw"
    proc = _start(out)
    workers = _first_chunk(proc, out)
    kept = {p.name for p in (out / ".sweep").glob("chunk_*.csv")}
    sent = time.monotonic()
    proc.send_signal(sig)
    _, stderr = proc.communicate(timeout=30)
    assert time.monotonic() - sent < 10, "did not stop promptly"
    assert proc.returncode == 130 and "interrupted" in stderr and len(stderr.strip().splitlines()) == 1, (
        stderr
    )
    assert _gone(workers), "workers left running"
    assert kept <= {p.name for p in (out / ".sweep").glob("chunk_*.csv")}
    _resumes(out)


def test_sigkill_to_the_parent_leaves_no_worker_running(tmp_path):
    out = tmp_path / "sw"
    proc = _start(out)
    workers = _first_chunk(proc, out)
    proc.kill()
    proc.communicate(timeout=30)
    assert _gone(workers), "workers orphaned"


def test_a_killed_worker_is_one_line_and_the_sweep_resumes(tmp_path):
    out = tmp_path / "sw"
    proc = _start(out)
    workers = [w for w in _first_chunk(proc, out) if "resource_tracker" not in " ".join(w.cmdline())]
    workers[0].kill()
    _, stderr = proc.communicate(timeout=60)
    assert (
        proc.returncode == 1 and "a worker process died" in stderr and len(stderr.strip().splitlines()) == 1
    ), stderr
    assert "Traceback" not in stderr
    _resumes(out)
