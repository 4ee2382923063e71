"""The paper's 625-point sweep per controller: wall time with 1 and 2 workers, the speedup,
and the throughput against the scipy oracle measured in the same run. Compiled flights are
warmed first (one untimed sweep), so the times are of flying, not compiling; the 1-worker
sweep runs in this process pinned to one core, the 2-worker one in two pinned workers.

Usage: python benchmarks/bench_sweep.py [--experiment exact] [--oracle-runs 2]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from dataclasses import replace

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from rmp.config.compose import compose  # noqa: E402
from rmp.control.laws import Gains  # noqa: E402
from rmp.flights.experiment import Experiment, build_sim  # noqa: E402
from rmp.infra.executors import connect  # noqa: E402
from rmp.infra.sweep import (
    plan,  # noqa: E402
    run,  # noqa: E402
)
from rmp.sim.engine import simulate  # noqa: E402


def oracle_seconds_per_flight(cfg, runs: int) -> float:
    exp = Experiment.build(cfg)
    maze, curve, ctrl, paper = exp.maze, exp.curve, exp.controller, exp.gains
    gains = Gains.of(*(np.repeat(getattr(paper, k), runs) for k in ("kR", "kq", "kv", "kOmega")))
    x0 = exp.start(gains)
    opts = replace(build_sim(cfg, curve.t_f), engine="scipy", record=False)
    start = time.perf_counter()
    simulate(ctrl, curve, maze, gains, x0, opts)
    return (time.perf_counter() - start) / runs


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--experiment", default="exact")
    parser.add_argument("--oracle-runs", type=int, default=2)
    args = parser.parse_args()
    print(
        f"{'controller':>15} {'1 worker [s]':>13} {'2 workers [s]':>14} {'speedup':>8} "
        f"{'oracle [s/flight]':>18} {'vs oracle (2 workers)':>22}"
    )
    for controller in ("euclidean", "preconditioned"):
        cfg = compose([f"experiment={args.experiment}", f"controller={controller}"])
        sweep = plan(cfg)
        walls = {}
        tables = {}
        cores = os.sched_getaffinity(0)
        with tempfile.TemporaryDirectory() as out:
            run(sweep, out, connect("local", 2))  # compiles (or loads the cache) in both workers
        for workers in (1, 2):
            os.sched_setaffinity(0, {min(cores)} if workers == 1 else cores)
            with tempfile.TemporaryDirectory() as out:
                start = time.perf_counter()
                tables[workers] = run(sweep, out, connect("local", workers))
                walls[workers] = time.perf_counter() - start
        os.sched_setaffinity(0, cores)
        same = tables[1].to_csv(index=False) == tables[2].to_csv(index=False)
        oracle = oracle_seconds_per_flight(cfg, args.oracle_runs)
        ratio = oracle * len(sweep.grid) / walls[2]
        print(
            f"{controller:>15} {walls[1]:>13.1f} {walls[2]:>14.1f} {walls[1] / walls[2]:>7.2f}x "
            f"{oracle:>18.2f} {ratio:>21.0f}x   identical tables: {same}"
        )


if __name__ == "__main__":
    main()
