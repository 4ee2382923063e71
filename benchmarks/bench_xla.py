"""XLA's CPU emitters side by side: rmp's setting (--xla_cpu_use_fusion_emitters=false, set by
rmp.runtime) against jax's default (the flag =true), both laws, a batch of 64, one core.

Each measurement is a fresh process with its own empty compile cache, alternating between the
two settings: the first call (trace, compile, flight), a steady flight, and the largest
difference of the two settings' metrics. Usage: python benchmarks/bench_xla.py [--rounds 3]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

SETTINGS = {"rmp": "--xla_cpu_use_fusion_emitters=false", "jax default": "--xla_cpu_use_fusion_emitters=true"}


def child(controller: str) -> None:
    """One process: first call and steady time of a batch of 64, and its metrics, as JSON."""
    sys.path.insert(0, os.path.dirname(__file__))
    from bench_engine import flights

    run = flights(controller, "jax", 64)
    start = time.perf_counter()
    run()
    first = time.perf_counter() - start
    steady = []
    for _ in range(2):
        start = time.perf_counter()
        result = run()
        steady.append(time.perf_counter() - start)
    metrics = {k: v.tolist() for k, v in result.metrics.items()}
    print(json.dumps({"first": first, "flight_ms": 1e3 * min(steady) / 64, "metrics": metrics}))


def measure(controller: str, flags: str) -> dict:
    with tempfile.TemporaryDirectory(prefix="rmp-bench-xla-") as cache:
        env = os.environ | {"XLA_FLAGS": flags, "RMP_JAX_CACHE": cache}
        command = [sys.executable, __file__, "--child", controller]
        out = subprocess.run(command, capture_output=True, text=True, check=True, env=env)
    return json.loads(out.stdout.splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--child", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})
    if args.child:
        return child(args.child)
    print("one core; the exact experiment; a batch of 64; each run a new process, empty cache")
    print(f"{'law':>15} {'setting':>12} {'first call s':>22} {'ms/flight':>20}")
    for controller in ("euclidean", "preconditioned"):
        runs = {name: [] for name in SETTINGS}
        for _ in range(args.rounds):
            for name, flags in SETTINGS.items():
                runs[name].append(measure(controller, flags))
        for name, done in runs.items():
            first = sorted(r["first"] for r in done)
            flight = sorted(r["flight_ms"] for r in done)
            print(
                f"{controller:>15} {name:>12} {first[0]:>10.2f} … {first[-1]:<9.2f} "
                f"{flight[0]:>8.2f} … {flight[-1]:<9.2f}"
            )
        best = {key: [min(r[key] for r in runs[name]) for name in SETTINGS] for key in ("first", "flight_ms")}
        ours, theirs = (runs[name][0]["metrics"] for name in SETTINGS)
        gap = max(abs(x - y) for k in ("pos_rms", "pos_max", "pos_final") for x, y in zip(ours[k], theirs[k]))
        first, flight = (best[key][0] / best[key][1] for key in ("first", "flight_ms"))
        print(
            f"{controller:>15} rmp / default, best of each: first call {first:.2f}, flight {flight:.2f}; "
            f"position metrics differ by up to {gap:.1e} m"
        )


if __name__ == "__main__":
    main()
