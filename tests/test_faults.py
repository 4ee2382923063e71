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
ENGINES = {  # on jax a chunk takes milliseconds: 400 plant steps per period leave seconds after the first
    "numpy": ["sim.engine=numpy"],
    "jax": ["sim.engine=jax", "sim.substeps=400"],
}

pytestmark = pytest.mark.slow  # processes started, signalled and killed: CI's make test-slow


def _popen(command):
    """The command as a child whose Ctrl-C is the default one: a child of a background job
    (nohup, &) inherits SIGINT ignored, and rmp keeps it so, as Unix programs do."""
    return subprocess.Popen(
        command,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )


def _start(out, engine="numpy"):
    """A 2-worker sweep: worker processes on the numpy engine, worker threads on jax's."""
    command = [sys.executable, "-m", "rmp", "sweep", "--workers", "2", "--quiet", "--out", str(out), *GRID]
    command += ENGINES[engine]
    return _popen(command)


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


def _resumes(out, engine="numpy"):
    done = subprocess.run(
        [sys.executable, "-m", "rmp", "sweep", "--workers", "2", "--quiet", "--out", str(out), *GRID]
        + ENGINES[engine],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    table = pd.read_csv(next(out.glob("sweep_*.csv")))
    assert len(table) == POINTS and list(table["index"]) == list(range(POINTS))


@pytest.mark.parametrize("engine", ["numpy", "jax"])
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_sigterm_or_sigint_to_the_parent_stops_promptly_and_keeps_finished_chunks(tmp_path, sig, engine):
    out = tmp_path / "sw"
    proc = _start(out, engine)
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
    _resumes(out, engine)


def test_sigkill_to_the_parent_leaves_no_worker_running(tmp_path):
    out = tmp_path / "sw"
    proc = _start(out)
    workers = _first_chunk(proc, out)
    proc.kill()
    proc.communicate(timeout=30)
    assert _gone(workers), "workers orphaned"


def test_a_killed_worker_is_one_line_and_the_sweep_resumes(tmp_path):
    """And the chunks the message says were kept are the ones on disk (T15)."""
    import re

    out = tmp_path / "sw"
    proc = _start(out)
    workers = [w for w in _first_chunk(proc, out) if "resource_tracker" not in " ".join(w.cmdline())]
    workers[0].kill()
    _, stderr = proc.communicate(timeout=60)
    assert (
        proc.returncode == 1 and "a worker process died" in stderr and len(stderr.strip().splitlines()) == 1
    ), stderr
    assert "Traceback" not in stderr
    kept = int(re.search(r"\((\d+) of \d+ tasks finished and kept\)", stderr).group(1))
    assert kept == len(list((out / ".sweep").glob("chunk_*.csv"))), stderr
    _resumes(out)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_a_signal_ends_an_in_process_flight_at_once_and_writes_nothing(tmp_path, sig):
    """F1: a long compiled flight in the command's own process ends within a second of the
    signal (it computes in a helper thread while the main thread waits in slices)."""
    out = tmp_path / "sim"
    command = [sys.executable, "-m", "rmp", "simulate", "controller=euclidean", "sim.substeps=20000"]
    proc = _popen(command + ["--out", str(out)])
    time.sleep(10)  # composing, building the references, tracing: the flight is under way
    assert proc.poll() is None
    sent = time.monotonic()
    proc.send_signal(sig)
    _, stderr = proc.communicate(timeout=30)
    assert time.monotonic() - sent < 2, "the flight was waited for"
    assert proc.returncode == 130 and stderr.strip().splitlines() == [
        "rmp: interrupted; nothing was written"
    ], stderr
    assert not out.exists()


def test_a_swallowed_interrupt_still_ends_the_run_with_130(tmp_path):
    """F2: a KeyboardInterrupt raised inside a finalizer is 'ignored' by Python; the signal's
    record still ends the command at its next check, exit 130, not 0."""
    script = tmp_path / "swallow.py"
    script.write_text(
        "import os, signal, sys\n"
        "import rmp.cli as cli\n"
        "import rmp.infra.runs as runs\n"
        "real = runs.references\n"
        "class Finalized:\n"
        "    def __del__(self):\n"
        "        os.kill(os.getpid(), signal.SIGTERM)  # the handler's KeyboardInterrupt is swallowed here\n"
        "def stage(cfg):\n"
        "    Finalized()\n"
        "    return real(cfg)\n"
        "runs.references = stage\n"
        "sys.argv = ['rmp', 'reference', '--out', sys.argv[1]]\n"
        "cli.main()\n"
    )
    out = tmp_path / "ref"
    done = subprocess.run(
        [sys.executable, str(script), str(out)], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 130, (done.returncode, done.stderr)
    assert "interrupted" in done.stderr.splitlines()[-1]


def test_workers_killed_with_their_parent_during_start_up_do_not_linger(tmp_path):
    """F5: PR_SET_PDEATHSIG is set before a worker imports anything heavy: a SIGKILL of the
    parent while its workers start leaves none behind."""
    out = tmp_path / "sw"
    proc = _start(out)
    start = time.monotonic()
    workers = []
    while time.monotonic() - start < 30 and len(workers) < 2:
        workers = [
            c
            for c in psutil.Process(proc.pid).children(recursive=True)
            if c.is_running() and "resource_tracker" not in " ".join(c.cmdline())
        ]
        time.sleep(0.02)
    assert workers, "no worker started"
    proc.kill()
    proc.communicate(timeout=30)
    assert _gone(workers, timeout=3.0), "workers outlived their parent by more than 3 s"


def test_an_interrupt_inside_an_ignored_callback_prints_nothing(capsys, monkeypatch):
    """A SIGTERM that lands in jax's garbage-collection callback raises KeyboardInterrupt where
    Python ignores it and prints "Exception ignored in ..." with a traceback (seen in CI); the
    hook keeps stderr to rmp's one line, and still reports any other unraisable exception."""
    import sys

    from rmp.cli import quiet_interrupts
    from rmp.errors import INTERRUPTED

    def unraisable(exc: BaseException):
        """Python's own report of ``exc`` raised in a finaliser, as the hook receives it."""
        caught = []
        monkeypatch.setattr(sys, "unraisablehook", caught.append)

        class Finaliser:
            def __del__(self):
                raise exc

        Finaliser()
        monkeypatch.undo()
        return caught[0]

    INTERRUPTED.set()
    try:
        quiet_interrupts(unraisable(KeyboardInterrupt()))
        assert capsys.readouterr().err == ""
        quiet_interrupts(unraisable(ValueError("boom")))
        assert "ValueError: boom" in capsys.readouterr().err
    finally:
        INTERRUPTED.clear()
