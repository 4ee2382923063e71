"""Where many runs are computed: worker processes on this machine or a Dask cluster.

A task is a plain dict; a worker function maps it to a result. Every study hands its tasks
to a Mapper from :func:`connect` (or :func:`pool_mapper` on a pool it keeps open), which
yields (task position, result) as they finish. Local workers for the jax engine are threads
of this process: a compiled flight computes outside the GIL, so imports, tracing and
compiling are paid once (docs/engine.md). Otherwise they are spawned processes with one BLAS
thread each, each that flies pinned to one core (XLA's own thread flags do not keep it on one).
"""

from __future__ import annotations

import os
import signal
import sys
from concurrent.futures import Executor
from contextlib import contextmanager
from typing import Any, Callable, Iterator, Optional

from rmp.errors import RunError, UserError, one_line
from rmp.runtime import collect_less, quiet_numpy

EXECUTORS = ("local", "dask")
CONNECT_SECONDS = 10.0  # how long a Dask scheduler (and its first worker) may take to answer
BLAS_THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
Mapper = Callable[..., Iterator[tuple[int, Any]]]  # (tasks, worker) -> (position, result)
Progress = Optional[Callable[[int, int], None]]  # (runs done, runs in all)


def cores() -> int:
    """The cores this process may run on: the most local workers that run at once."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def connect(executor: str, workers: int = 2, address: Optional[str] = None) -> Mapper:
    """A function mapping chunk tasks to (position, rows) as they finish, on ``executor``.

    ``local`` runs ``workers`` spawned processes (one BLAS thread each; at most :func:`cores`,
    as more would only wait for a core); ``dask`` connects
    now to the scheduler at ``address``, so an unreachable one fails before anything runs.
    """
    if workers < 1:
        raise UserError(f"--workers must be >= 1; got {workers}")
    workers = min(workers, cores())
    if executor not in EXECUTORS:
        raise UserError(f"--executor must be one of {', '.join(EXECUTORS)}; got {executor!r}")
    if executor == "dask" and not address:
        raise UserError("--executor dask needs --address tcp://HOST:PORT")
    if executor == "local":
        return lambda tasks, worker: _local_map(tasks, workers, worker)
    client = _dask_client(address)
    return lambda tasks, worker: _dask_map(tasks, client, worker, address)


def _dask_client(address: str):
    """A Client of the Dask scheduler at ``address`` with at least one worker, or a one-line
    UserError within about CONNECT_SECONDS (a server that is not Dask may never answer: the
    connection is made in a helper thread that is given up on)."""
    import threading

    seconds = CONNECT_SECONDS

    try:
        from distributed import Client
    except ImportError:
        raise UserError("--executor dask needs dask.distributed: pip install 'rmp[dask]'") from None
    import logging

    for name in ["distributed", *logging.root.manager.loggerDict]:  # rmp says in one line what went wrong
        if name.split(".")[0] == "distributed":
            logging.getLogger(name).setLevel(logging.CRITICAL)
    made: dict = {}

    def attempt() -> None:
        try:
            made["client"] = Client(address, timeout=seconds)
        except Exception as exc:  # noqa: BLE001 - whatever answers there is not a scheduler rmp can use
            made["error"] = exc

    thread = threading.Thread(target=attempt, name="rmp-dask-connect", daemon=True)
    thread.start()
    thread.join(seconds + 2)
    if "error" in made:
        exc = made["error"]  # a server that is not Dask may announce an absurd length: MemoryError
        raise UserError(
            f"--address {address}: cannot reach a Dask scheduler "
            f"({type(exc).__name__}: {one_line(exc)[:200]})"
        )
    if "client" not in made:
        raise UserError(
            f"--address {address}: cannot reach a Dask scheduler: no answer within {seconds:g} s "
            "(a server there that is not Dask?)"
        )
    client = made["client"]
    try:
        client.wait_for_workers(1, timeout=seconds)
    except Exception:  # noqa: BLE001 - a timeout, or the scheduler gone meanwhile
        client.close()
        raise UserError(
            f"--address {address}: the Dask scheduler has no workers after {seconds:g} s; start one "
            f"(dask worker {address}) and run the command again"
        ) from None
    return client


def in_order(
    mapper: Mapper, tasks: list[dict], worker: Callable, progress: Optional[Callable] = None
) -> list:
    """Each task's result in the tasks' order, however ``mapper`` hands them back (so a table
    does not depend on the workers); ``progress(done, total)`` after each task."""
    found = {}
    for i, result in mapper(tasks, worker):
        found[i] = result
        if progress:
            progress(len(found), len(tasks))
    return [found[i] for i in sorted(found)]


def on_jax(tasks: list[dict]) -> bool:
    """Whether every task flies its config (or each of its ``configs``) on the jax engine, not
    through rotorpy (then threads serve as workers: XLA releases the GIL, rotorpy's Python
    does not)."""

    from rmp.config.values import select

    def compiled(cfg) -> bool:  # a config, or one as plain data
        engine, plant = select(cfg, "sim.engine"), select(cfg, "plant.kind", "ideal")
        return str(engine) == "jax" and str(plant) != "rotorpy"

    return all(compiled(c) for t in tasks for c in t.get("configs", [t.get("config")]))


@contextmanager
def process_pool(workers: int, threads: bool = False, engine: bool = True) -> Iterator[Optional[Executor]]:
    """``workers`` threads of this process (``threads``), or spawned processes with one BLAS
    thread each, each importing the jax engine as it starts and on its own core where the
    system allows, unless not ``engine`` (None for a single worker)."""
    if workers == 1:
        yield None
        return
    if threads:
        from concurrent.futures import ThreadPoolExecutor

        _import_jax_engine()
        pool = ThreadPoolExecutor(workers, thread_name_prefix="rmp-worker")
        try:
            yield pool
        except BaseException:  # an interrupt or an error: the running flights are not waited for
            pool.shutdown(wait=False, cancel_futures=True)
            raise
        pool.shutdown()
        return
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    saved = {v: os.environ.get(v) for v in BLAS_THREAD_VARIABLES}
    os.environ.update({v: "1" for v in BLAS_THREAD_VARIABLES})
    try:
        context = multiprocessing.get_context("spawn")
        counter = context.Value("i", 0)
        with ProcessPoolExecutor(
            workers, mp_context=context, initializer=_worker_started, initargs=(counter, engine)
        ) as pool:
            try:
                yield pool
            except BaseException:  # an interrupt or an error: what the workers still run is not waited for
                _stop(pool)
                raise
    finally:
        for v, old in saved.items():
            if old is None:
                os.environ.pop(v, None)
            else:
                os.environ[v] = old


def _import_jax_engine() -> None:
    """Import jax and rmp's compiled engine in this thread, before worker threads start: two
    threads importing jax at once can see it half-initialised ("no attribute 'Array'")."""
    from jax import export  # noqa: F401 - imported for its side effect

    from rmp.geometry.arrays import jax_numpy
    from rmp.sim import compiled

    jax_numpy()
    compiled._flight_function()  # registers the pytrees once (a second registration raises)


def _worker_started(counter, engine: bool = True) -> None:
    """In each worker: first die with the parent (Linux: the kernel sends SIGTERM when the parent
    exits, even by SIGKILL), so that no worker is orphaned, even one still starting; leave
    Ctrl-C to the parent. Then, when ``engine``, take the next of the parent's cores (worker
    i: core i mod n) for this process alone; collect cycles less often
    (rmp.runtime.collect_less) and import the jax engine (when ``engine``). A worker that
    does not fly is left to the scheduler: a drawer whose import waits at idle priority
    (rmp.output.drawers) can then take whichever core is idle."""
    if sys.platform.startswith("linux"):  # first: a parent killed during start-up takes us along
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
        if os.getppid() == 1:  # the parent died before the request took effect
            os._exit(1)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if engine and hasattr(os, "sched_setaffinity"):
        with counter.get_lock():
            index, counter.value = counter.value, counter.value + 1
        cores = sorted(os.sched_getaffinity(0))
        os.sched_setaffinity(0, {cores[index % len(cores)]})
    collect_less()
    quiet_numpy()
    if engine:
        _import_jax_engine()  # now, while the parent plans, not when the first chunk arrives


def _stop(pool: Executor) -> None:
    """Cancel what has not started and end the workers now (not after their running tasks)."""
    processes = list((getattr(pool, "_processes", None) or {}).values())  # the executor's own handles
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        process.terminate()


def pool_mapper(pool: Optional[Executor]) -> Mapper:
    """A Mapper on an existing pool (in this process when ``pool`` is None)."""
    return lambda tasks, worker: _pool_map(tasks, pool, worker)


def _pool_map(
    tasks: list[dict], pool: Optional[Executor], worker: Callable
) -> Iterator[tuple[int, list[dict]]]:
    if pool is None:
        for i, task in enumerate(tasks):
            yield i, worker(task)
        return
    from concurrent.futures import as_completed
    from concurrent.futures.process import BrokenProcessPool

    futures = {pool.submit(worker, task): i for i, task in enumerate(tasks)}
    given = set()
    try:
        for future in as_completed(futures):
            result = future.result()  # a dead worker's task raises here: not finished, not kept
            given.add(future)
            yield futures[future], result
    except GeneratorExit:  # the caller stopped reading (its own interrupt): end the workers now
        _stop(pool)
        raise
    except (KeyboardInterrupt, BrokenProcessPool) as exc:
        finished = [
            f for f in futures if f not in given and f.done() and not f.cancelled() and f.exception() is None
        ]
        _stop(pool)
        for future in finished:  # finished before the interrupt: the caller keeps them
            yield futures[future], future.result()
        if isinstance(exc, BrokenProcessPool):
            raise RunError(
                f"a worker process died ({len(given) + len(finished)} of {len(tasks)} tasks finished "
                "and kept); run the same command again to resume"
            ) from None
        raise


def _local_map(tasks: list[dict], workers: int, worker: Callable) -> Iterator[tuple[int, list[dict]]]:
    with process_pool(min(workers, len(tasks)), on_jax(tasks)) as pool:
        yield from _pool_map(tasks, pool, worker)


def _dask_map(
    tasks: list[dict], client, worker: Callable, address: str = "the scheduler"
) -> Iterator[tuple[int, list[dict]]]:
    from distributed import as_completed

    given = 0
    with client:
        futures = {client.submit(worker, task, pure=False): i for i, task in enumerate(tasks)}
        try:
            for future in as_completed(futures):
                result = future.result()
                given += 1
                yield futures[future], result
        except (GeneratorExit, KeyboardInterrupt):
            raise
        except Exception as exc:  # noqa: BLE001 - the scheduler or its workers lost: what finished is kept
            if client.status == "running" and not _lost(exc):
                raise
            raise RunError(
                f"--address {address}: the Dask scheduler was lost ({given} of {len(tasks)} tasks "
                "finished and kept); run the same command again to resume"
            ) from None


def _lost(exc: BaseException) -> bool:
    """Whether ``exc`` says that the connection to the scheduler or a worker was lost."""
    from concurrent.futures import CancelledError

    from distributed.comm.core import CommClosedError

    return isinstance(exc, (CommClosedError, CancelledError, OSError, TimeoutError))
