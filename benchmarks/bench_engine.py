"""Cost per simulated flight: the batched engine at batch sizes 1, 25, 625 vs the scipy oracle.

Runs the default exact experiment for each controller, on one core (BLAS threads = 1),
and prints the throughput ratio and the agreement with the oracle, measured in this run.
Usage: python benchmarks/bench_engine.py [--oracle-runs N]
"""

from __future__ import annotations

import argparse
import os
import time
from dataclasses import replace

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from rmp.control.laws import Gains  # noqa: E402
from rmp.setup.build import build_controller, build_initial_state, build_maze, build_reference, build_sim  # noqa: E402
from rmp.setup.compose import compose  # noqa: E402
from rmp.sim.engine import simulate  # noqa: E402


def grid(n: int) -> Gains:
    """The first n points of the paper's 625-point gain grid (k_R, k_q, k_v, k_Omega)."""
    strong, soft = np.linspace(1, 20, 5), np.linspace(0.1, 10, 5)
    mesh = np.stack(np.meshgrid(strong, strong, soft, soft, indexing="ij"), -1).reshape(-1, 4)
    return Gains.of(*mesh[:n].T)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--oracle-runs", type=int, default=2)
    args = parser.parse_args()
    print(
        f"{'controller':>15} {'engine':>8} {'batch':>6} {'wall [s]':>9} {'per flight [ms]':>16} "
        f"{'vs oracle':>10}"
    )
    for controller in ("euclidean", "preconditioned"):
        cfg = compose([f"controller={controller}"])
        maze = build_maze(cfg)
        curve = build_reference(cfg, "field", maze)
        ctrl = build_controller(cfg, maze)
        opts = replace(build_sim(cfg, curve.t_f), record=False)
        paper = Gains.of(*(cfg.gains[k] for k in ("kR", "kq", "kv", "kOmega")))
        oracle_gains = Gains.of(
            *(np.repeat(getattr(paper, k), args.oracle_runs) for k in ("kR", "kq", "kv", "kOmega"))
        )
        x0 = build_initial_state(cfg, ctrl, curve, oracle_gains, maze)
        start = time.perf_counter()
        oracle = simulate(ctrl, curve, maze, oracle_gains, x0, replace(opts, engine="scipy", record=True))
        per_oracle = (time.perf_counter() - start) / args.oracle_runs
        check = simulate(ctrl, curve, maze, oracle_gains, x0, replace(opts, record=True))
        gap = np.abs(check.series.p - oracle.series.p).max()
        print(
            f"{controller:>15} {'scipy':>8} {1:>6} {per_oracle:>9.2f} {1e3 * per_oracle:>16.1f} {1.0:>9.1f}x"
        )
        for batch in (1, 25, 625):
            gains = grid(batch) if batch > 1 else paper
            x0 = build_initial_state(cfg, ctrl, curve, gains, maze)
            start = time.perf_counter()
            simulate(ctrl, curve, maze, gains, x0, opts)
            wall = time.perf_counter() - start
            print(
                f"{controller:>15} {'batched':>8} {batch:>6} {wall:>9.2f} {1e3 * wall / batch:>16.1f}"
                f" {per_oracle * batch / wall:>9.1f}x"
            )
        print(f"{controller:>15} batched vs oracle, max |p| difference over the flight: {gap:.1e}")


if __name__ == "__main__":
    main()
