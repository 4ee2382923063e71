"""Cost per simulated flight, the real engine (wall checks and metrics on): jax, numpy and the
scipy oracle at batch sizes 1, 64 and 625, both laws, the exact experiment, on one core.

Prints per engine and batch: ms per flight, the ratio to numpy and to the oracle, CPU/wall;
for jax also the compile time with an empty persistent cache and with a warm one (a second
process), and the agreement with numpy. Ends with the process's peak memory.
Usage: python benchmarks/bench_engine.py [--oracle-runs 2] [--numpy-batches 1,64,625]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from dataclasses import replace

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from rmp.config.compose import compose  # noqa: E402
from rmp.control.laws import Gains  # noqa: E402
from rmp.flights.experiment import Experiment, build_sim  # noqa: E402
from rmp.sim.engine import simulate  # noqa: E402

BATCHES = (1, 64, 625)


def grid(n: int) -> Gains:
    """The first n points of the paper's 625-point gain grid (k_R, k_q, k_v, k_Omega)."""
    strong, soft = np.linspace(1, 20, 5), np.linspace(0.1, 10, 5)
    mesh = np.stack(np.meshgrid(strong, strong, soft, soft, indexing="ij"), -1).reshape(-1, 4)
    return Gains.of(*mesh[:n].T)


def setup(controller: str, engine: str):
    exp = Experiment.build(compose([f"controller={controller}", f"sim.engine={engine}"]))
    return exp, exp.maze, exp.curve, exp.controller, replace(build_sim(exp.cfg, exp.curve.t_f), record=False)


def timed(fn):
    """(result, wall seconds, CPU seconds over wall)."""
    cpu, wall = time.process_time(), time.perf_counter()
    out = fn()
    wall = time.perf_counter() - wall
    return out, wall, (time.process_time() - cpu) / wall


def flights(controller: str, engine: str, batch: int):
    exp, maze, curve, ctrl, opts = setup(controller, engine)
    gains = grid(batch)
    x0 = exp.start(gains)
    return lambda: simulate(ctrl, curve, maze, gains, x0, opts)


def compile_seconds(controller: str) -> float:
    """First call minus a steady call of jax at batch 64: tracing plus compiling (cache as set)."""
    run = flights(controller, "jax", 64)
    first = timed(run)[1]
    return first - timed(run)[1]


def child() -> None:
    """In a second process with the same cache: the warm-cache compile times, as JSON."""
    print(json.dumps({c: compile_seconds(c) for c in ("euclidean", "preconditioned")}))


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--oracle-runs", type=int, default=2)
    parser.add_argument("--numpy-batches", default="1,64,625")
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    if args.child:
        return child()
    cache = tempfile.mkdtemp(prefix="rmp-bench-cache-")
    os.environ["RMP_JAX_CACHE"] = cache
    numpy_batches = tuple(int(b) for b in args.numpy_batches.split(","))
    cold = {c: compile_seconds(c) for c in ("euclidean", "preconditioned")}
    warm = json.loads(
        subprocess.run(
            [sys.executable, __file__, "--child"], capture_output=True, text=True, check=True, env=os.environ
        ).stdout.splitlines()[-1]
    )
    print("one core; the exact experiment; real engine (wall checks and metrics on, no time series)")
    print(
        f"{'law':>15} {'engine':>6} {'batch':>6} {'ms/flight':>10} {'vs numpy':>9} {'vs scipy':>9} "
        f"{'CPU/wall':>9}"
    )
    for controller in ("euclidean", "preconditioned"):
        oracle_run = flights(controller, "scipy", args.oracle_runs)
        oracle, wall, load = timed(oracle_run)
        per_oracle = wall / args.oracle_runs
        print(
            f"{controller:>15} {'scipy':>6} {1:>6} {1e3 * per_oracle:>10.1f} {'':>9} {1.0:>8.1f}x "
            f"{load:>9.2f}"
        )
        per_numpy = {}
        for batch in numpy_batches:
            result, wall, load = timed(flights(controller, "numpy", batch))
            per_numpy[batch] = wall / batch
            print(
                f"{controller:>15} {'numpy':>6} {batch:>6} {1e3 * wall / batch:>10.1f} {1.0:>8.1f}x "
                f"{per_oracle * batch / wall:>8.1f}x {load:>9.2f}"
            )
        for batch in BATCHES:
            run = flights(controller, "jax", batch)
            run()  # compiled (cache) before timing
            result, wall, load = timed(run)
            ratio = f"{per_numpy[batch] * batch / wall:>8.1f}x" if batch in per_numpy else f"{'':>9}"
            print(
                f"{controller:>15} {'jax':>6} {batch:>6} {1e3 * wall / batch:>10.1f} {ratio} "
                f"{per_oracle * batch / wall:>8.1f}x {load:>9.2f}"
            )
        numpy_result = flights(controller, "numpy", 1)()
        jax_result = flights(controller, "jax", 1)()
        gap = max(abs(numpy_result.metrics[k] - jax_result.metrics[k]).max() for k in ("pos_rms", "pos_max"))
        print(
            f"{controller:>15} jax compile at batch 64: {cold[controller]:.2f} s with an empty cache, "
            f"{warm[controller]:.2f} s warm; jax vs numpy position metrics differ by {gap:.1e} m"
        )
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6
    print(f"peak memory of this process: {peak:.2f} GB")


if __name__ == "__main__":
    main()
