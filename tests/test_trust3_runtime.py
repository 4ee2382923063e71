"""Trust, round 3 (issues 42 and 43): executors, signals, caches, locks. Each test failed on the
behaviour before it."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from rmp.config.compose import compose_node
from tests.conftest import assert_refused

# -- 3. a cache entry carries its key and its content's hash ---------------------------------


def test_a_composition_copied_over_another_key_is_ignored(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("RMP_JAX_CACHE", str(tmp_path))
    compose_node(["controller=euclidean", "gains.kq=9"])
    (nine,) = (tmp_path / "configs").glob("*")
    plain_kq = compose_node(["controller=euclidean"]).gains.kq
    (plain,) = set((tmp_path / "configs").glob("*")) - {nine}
    shutil.copyfile(nine, plain)
    capsys.readouterr()
    assert compose_node(["controller=euclidean"]).gains.kq == plain_kq != 9
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "does not match its key" in err[0] and plain.name in err[0]


def test_a_curve_copied_over_another_key_or_edited_is_integrated_again(tmp_path, monkeypatch, capsys):
    from rmp.world import reference
    from tests.test_programs import _maze_curve_inputs

    monkeypatch.setenv("RMP_JAX_CACHE", str(tmp_path))
    field, inputs = _maze_curve_inputs()
    made = reference.integral_curve(field, *inputs)
    (kept,) = (tmp_path / "curves").glob("*.npz")
    moved = (np.add(inputs[0], [0.0, 0.01, 0.0]), *inputs[1:])
    reference.integral_curve(field, *moved)
    (other,) = set((tmp_path / "curves").glob("*.npz")) - {kept}
    original = kept.read_bytes()
    shutil.copyfile(other, kept)
    capsys.readouterr()
    t = made.grid(0.01)
    assert np.array_equal(reference.integral_curve(field, *inputs).position(t), made.position(t))
    assert "does not match its key" in capsys.readouterr().err
    kept.write_bytes(original[:-1] + bytes([original[-1] ^ 1]))  # same key, edited content
    assert np.array_equal(reference.integral_curve(field, *inputs).position(t), made.position(t))
    assert "does not match its key" in capsys.readouterr().err


def test_a_kept_file_reads_back_only_under_its_own_name(tmp_path, capsys):
    from rmp.runtime import keep, read_kept

    keep(tmp_path / "a.jax", b"program a")
    assert read_kept(tmp_path / "a.jax") == b"program a" and read_kept(tmp_path / "b.jax") is None
    shutil.copyfile(tmp_path / "a.jax", tmp_path / "b.jax")
    assert read_kept(tmp_path / "b.jax") is None
    assert capsys.readouterr().err.count("\n") == 1


# -- 5. one writer per output folder ----------------------------------------------------------


def _refused_in(args, fragment):
    """``rmp ARGS`` exits 2 with one line on stderr holding ``fragment``, no traceback."""
    from typer.testing import CliRunner

    from rmp.cli import app

    result = CliRunner().invoke(app, [str(a) for a in args])
    assert result.exit_code == 2, (result.output, result.exception)
    assert fragment in result.stderr and len(result.stderr.strip().splitlines()) == 1, result.stderr
    assert "Traceback" not in result.output


def test_a_second_writer_of_an_output_folder_is_refused_naming_the_holder(tmp_path):
    import fcntl
    import os

    from rmp.output import files

    out = tmp_path / "D"
    out.mkdir()
    fd = os.open(out / ".rmp.lock", os.O_RDWR | os.O_CREAT)
    fcntl.flock(fd, fcntl.LOCK_EX)
    os.write(fd, b"pid 4242, rmp reproduce")
    try:
        for args in (["reproduce", "--out", out], ["simulate", "--out", out], ["plot", out]):
            _refused_in(args, f"--out {out} is being written by another rmp (pid 4242, rmp reproduce)")
        assert os.listdir(out) == [".rmp.lock"] and not files._HELD
        from typer.testing import CliRunner

        from rmp.cli import app

        read = CliRunner().invoke(app, ["verify", str(out)])  # a reader is not blocked
        assert "being written" not in read.output
    finally:
        os.close(fd)


def test_a_dead_holders_lock_is_ignored_and_a_released_folder_keeps_no_lock(tmp_path):
    from rmp.output import files

    out = tmp_path / "D"
    out.mkdir()
    (out / ".rmp.lock").write_text("pid 999999, rmp simulate")  # its process is gone: no flock
    assert files.output_folder(out, "simulate") == out
    assert (out / ".rmp.lock").read_text().startswith(f"pid {__import__('os').getpid()}, rmp simulate")
    files.release()
    files.confine(None)
    assert out.is_dir() and not list(out.iterdir())
    fresh = tmp_path / "E" / "F"
    files.output_folder(fresh, "simulate")
    files.output_folder(fresh, "simulate")  # the holder asks again: it holds it already
    files.release()
    files.confine(None)
    assert not (tmp_path / "E").exists()  # made for the command, left empty: removed


# -- 6. an incomplete rotorpy is the install hint ---------------------------------------------


class _Broken:
    """A meta-path finder whose module ``name`` raises as it imports."""

    def __init__(self, name):
        self.name = name

    def find_spec(self, fullname, path=None, target=None):
        import importlib.util

        return importlib.util.spec_from_loader(fullname, self) if fullname == self.name else None

    def create_module(self, spec):
        return None

    def exec_module(self, module):
        raise RuntimeError("no GPU found")


@pytest.mark.parametrize("broken", ["no vehicles", "no parameters", "raises"])
def test_an_incomplete_rotorpy_is_the_install_hint(broken, monkeypatch):
    import sys
    import types

    pytest.importorskip("rotorpy")
    from rmp.errors import UserError
    from rmp.sim.multirotor import vehicle_params

    if broken == "no vehicles":
        for name in [m for m in sys.modules if m.startswith("rotorpy.vehicles")] + ["rotorpy.vehicles"]:
            monkeypatch.setitem(sys.modules, name, None)
    elif broken == "no parameters":
        fake = types.ModuleType("rotorpy.vehicles.hummingbird_params")
        fake.quad_params = {"mass": 0.5}
        monkeypatch.setitem(sys.modules, fake.__name__, fake)
    else:
        monkeypatch.delitem(sys.modules, "rotorpy.simulate", raising=False)
        monkeypatch.setattr(sys, "meta_path", [_Broken("rotorpy.simulate"), *sys.meta_path])
    with pytest.raises(UserError, match=r"plant=rotorpy needs rotorpy .*pip install 'rmp\[rotorpy\]'"):
        vehicle_params.__wrapped__("hummingbird")


# -- 4. every file of the user's folder the field's module loads ------------------------------

IMPORTS = {
    "from a number": "from {h} import SPEED\ndef f(x, y, z):\n    return SPEED + 0 * x, 0 * y, 0 * z\n",
    "in the function": "def f(x, y, z):\n    from {h} import SPEED\n    return SPEED + 0 * x, 0 * y, 0 * z\n",
}


@pytest.mark.parametrize("style", sorted(IMPORTS))
def test_a_helper_imported_any_way_is_in_the_fingerprint_on_every_call(style, tmp_path, monkeypatch):
    import sys

    from rmp.config.compose import compose
    from rmp.flights.user import USER_FILES, user_field, user_modules
    from rmp.infra.sweep import fingerprint

    tag = f"t3{abs(hash((style, str(tmp_path)))) % 10**8}"
    field, helper = f"{tag}field", f"{tag}speed"
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "modules", dict(sys.modules))  # the user's modules go with the test
    (tmp_path / f"{helper}.py").write_text("SPEED = 0.5\n")
    (tmp_path / f"{field}.py").write_text(IMPORTS[style].format(h=helper))
    cfg = compose(["field=python", f"field._target_={field}.f", "sim.engine=numpy"])
    user_field(cfg.field, "field")  # a second call (the experiment's, after the config's check)
    assert [p.name for p in user_modules(cfg)] == [f"{field}.py", f"{helper}.py"]
    USER_FILES.clear()  # a helper loaded before the field's first call
    assert [p.name for p in user_modules(cfg)] == [f"{field}.py", f"{helper}.py"]
    before = fingerprint(cfg)
    (tmp_path / f"{helper}.py").write_text("SPEED = 0.25\n")
    assert fingerprint(cfg) != before


# -- 1. a Dask scheduler that is lost, not Dask, silent or without workers --------------------

TINY_SWEEP = ["sim.duration=0.3", "sweep.grid.kR=5.75", "sweep.grid.kq=5.75", "sweep.grid.kv=5.05"]
RELEASED = __import__("threading").Event()


def _held_task(task):
    """A task of the lost-scheduler test: the first finishes, the others wait for RELEASED."""
    if task["i"]:
        RELEASED.wait(20)
    return [task["i"]]


def test_a_lost_dask_scheduler_is_one_line_and_keeps_what_finished():
    distributed = pytest.importorskip("distributed")
    from rmp.errors import RunError
    from rmp.infra.executors import connect

    cluster = distributed.LocalCluster(
        n_workers=1, threads_per_worker=2, processes=False, dashboard_address=None
    )
    try:
        mapped = connect("dask", 2, cluster.scheduler_address)([{"i": i} for i in range(3)], _held_task)
        assert next(mapped) == (0, [0])
        cluster.sync(cluster.scheduler.close)
        with pytest.raises(RunError, match=r"the Dask scheduler was lost \(1 of 3 tasks finished and kept\)"):
            next(mapped)
    finally:
        RELEASED.set()
        with __import__("contextlib").suppress(TimeoutError):  # its scheduler is gone: do not wait 30 s
            cluster.close(timeout=2)


def _server(kind):
    """(address, stop) of a local server that is not Dask: an HTTP server, or one that accepts
    and never says a word."""
    import http.server
    import socket
    import threading

    if kind == "http":
        quiet = type("Quiet", (http.server.BaseHTTPRequestHandler,), {"log_message": lambda *_: None})
        server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), quiet)
        threading.Thread(target=server.serve_forever, daemon=True).start()
        return f"tcp://127.0.0.1:{server.server_address[1]}", lambda: (
            server.shutdown(),
            server.server_close(),
        )
    listener, held = socket.socket(), []
    listener.bind(("127.0.0.1", 0))
    listener.listen()

    def accept():
        while True:
            try:
                held.append(listener.accept()[0])
            except OSError:
                return

    threading.Thread(target=accept, daemon=True).start()
    return f"tcp://127.0.0.1:{listener.getsockname()[1]}", lambda: [s.close() for s in [listener, *held]]


@pytest.mark.parametrize("kind", ["http", "silent", "no workers"])
def test_an_address_that_is_not_a_working_dask_scheduler_is_one_line_within_seconds(
    kind, tmp_path, monkeypatch
):
    import time

    distributed = pytest.importorskip("distributed")
    from rmp.infra import executors

    monkeypatch.setattr(executors, "CONNECT_SECONDS", 1.0, raising=False)
    if kind == "no workers":
        cluster = distributed.LocalCluster(n_workers=0, processes=False, dashboard_address=None)
        address, stop = cluster.scheduler_address, cluster.close
    else:
        address, stop = _server(kind)
    out = tmp_path / "sw"
    started = time.monotonic()
    try:
        expected = "has no workers after 1 s" if kind == "no workers" else "cannot reach a Dask scheduler"
        assert_refused(
            ["sweep", *TINY_SWEEP, "--executor", "dask", "--address", address, "--out", out], expected, out
        )
    finally:
        stop()
    assert time.monotonic() - started < 15  # the command's start-up included (90 s and more before)


# -- 2. signals: SIGHUP, what the interrupt line says, nothing else on stderr -------------------

INTERRUPTED_COMMAND = """
import multiprocessing, os, signal, sys, time
import jax, numpy as np, typer
from rmp import cli
from rmp.output import files

@cli.user_errors
def command():
    files.confine(sys.argv[1])
    multiprocessing.get_context("spawn").Value("i", 0)  # a pool's semaphore
    np.float64(1e308) * 10  # an overflow, as a diverging flight makes
    os.kill(os.getpid(), signal.SIGHUP)
    time.sleep(20)

def app():
    try:
        command()
    except typer.Exit as exc:
        return exc.exit_code

cli.app = app
cli.main()
"""


@pytest.mark.parametrize("checkpoints", [False, True])
def test_sighup_is_an_interrupt_of_one_line_that_says_what_is_kept(checkpoints, tmp_path):
    import subprocess
    import sys

    if checkpoints:
        (tmp_path / ".sweep").mkdir()
    done = subprocess.run(
        [sys.executable, "-c", INTERRUPTED_COMMAND, str(tmp_path)], capture_output=True, text=True, timeout=60
    )
    said = "what finished is kept (the same command resumes it)" if checkpoints else "nothing was written"
    assert done.returncode == 130 and done.stderr.strip().splitlines() == [f"rmp: interrupted; {said}"], (
        done.returncode,
        done.stderr,
    )


def _sleeping_task(task):
    """A task of the thread-pool test: a flight of ``task['s']`` seconds that Python cannot cut short."""
    __import__("time").sleep(task["s"])
    return [task["s"]]


def test_an_interrupt_does_not_wait_for_the_running_flights_of_worker_threads(monkeypatch):
    """The studies fly jax in worker threads: an interrupt ended them only once their running
    flights ended (2-6 s); the process does not wait for them now (the command exits at once)."""
    import signal
    import threading
    import time

    from rmp.infra import executors

    monkeypatch.setattr(executors, "_import_jax_engine", lambda: None)
    monkeypatch.setattr(executors, "on_jax", lambda tasks: True)  # worker threads, as for jax
    main = threading.main_thread().ident
    threading.Timer(0.5, lambda: signal.pthread_kill(main, signal.SIGINT)).start()
    started = time.monotonic()
    with pytest.raises(KeyboardInterrupt):
        list(executors.connect("local", 2)([{"s": 4}, {"s": 4}, {"s": 4}], _sleeping_task))
    assert time.monotonic() - started < 2
