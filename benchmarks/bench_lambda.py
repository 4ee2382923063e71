"""lambda as a batch axis: a curve of lambdas flown as one batched simulation against one
simulation per lambda, side by side in one run (both compiled and the reference built
beforehand), with the largest difference between them.

Usage: python benchmarks/bench_lambda.py [--experiment exact] [--count 11]
"""

from __future__ import annotations

import argparse
import os
import time

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

from rmp.config.compose import compose  # noqa: E402
from rmp.flights.experiment import fly  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--experiment", default="exact")
    parser.add_argument("--count", type=int, default=11)
    args = parser.parse_args()
    cfg = compose([f"experiment={args.experiment}", "controller=preconditioned"])
    lams = np.linspace(0.0, 5.0, args.count)
    gains = np.tile([[float(cfg.gains[k]) for k in ("kR", "kq", "kv", "kOmega")]], (len(lams), 1))
    fly(cfg, gains, lam=lams)  # compile both batch shapes and build the reference first:
    fly(cfg, gains[:1], lam=lams[:1])  # what is timed is the flying
    start = time.perf_counter()
    batch = fly(cfg, gains, lam=lams)
    batched = time.perf_counter() - start
    start = time.perf_counter()
    alone = [fly(cfg, gains[:1], lam=[lam]) for lam in lams]
    one_by_one = time.perf_counter() - start
    diff = max(abs(batch.metrics["pos_rms"][i] - a.metrics["pos_rms"][0]) for i, a in enumerate(alone))
    print(
        f"{len(lams)} lambdas, one core, {args.experiment}: batched {batched:.1f} s, one by one "
        f"{one_by_one:.1f} s, "
        f"{one_by_one / batched:.1f}x; largest difference of the RMS position error {diff:.1e} m"
    )


if __name__ == "__main__":
    main()
