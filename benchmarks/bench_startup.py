"""What a command costs around its flights, side by side in one run: start-up (--version,
--help, config), one flight with an empty cache, with compiled programs but tracing again,
and with the exported programs; a 625-run sweep on 1 and 2 workers; a 3750-run sweep (625
gains x 6 lambdas) on 1 and 2 workers. Each in its own process, as a user runs it, with a
cache folder of its own (RMP_JAX_CACHE). Prints seconds and the ratios.
Usage: python benchmarks/bench_startup.py [--repeat 2]
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

RMP = [sys.executable, "-m", "rmp"]


def timed(args: list[str], env: dict, repeat: int, fresh=None) -> float:
    """The best wall time of ``repeat`` runs of ``rmp ARGS`` (``fresh()`` before each)."""
    best = float("inf")
    for _ in range(repeat):
        if fresh:
            fresh()
        start = time.perf_counter()
        done = subprocess.run(RMP + args, env=env, capture_output=True, text=True)
        elapsed = time.perf_counter() - start
        if done.returncode != 0:
            raise SystemExit(f"rmp {' '.join(args)} failed: {done.stderr[-500:]}")
        best = min(best, elapsed)
    return best


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeat", type=int, default=2)
    repeat = parser.parse_args().repeat
    work = Path(tempfile.mkdtemp(prefix="rmp-bench-startup-"))
    cache = work / "cache"
    env = os.environ | {"RMP_JAX_CACHE": str(cache)}
    out = work / "out"

    def clean_out():
        shutil.rmtree(out, ignore_errors=True)

    def empty_cache():
        clean_out()
        shutil.rmtree(cache, ignore_errors=True)

    def no_exports():
        clean_out()
        shutil.rmtree(cache / "exported", ignore_errors=True)

    rows = []
    for args in (["--version"], ["--help"], ["config"]):
        rows.append((f"rmp {' '.join(args)}", timed(args, env, repeat)))
    flight = ["simulate", "controller=euclidean", "--quiet", "--out", str(out)]
    cold = timed(flight, env, 1, empty_cache)
    traced = timed(flight, env, repeat, no_exports)
    exported = timed(flight, env, repeat, clean_out)
    rows += [
        ("rmp simulate, one flight: empty cache", cold),
        ("  compiled programs cached, traced again", traced),
        ("  exported programs (the default once warm)", exported),
    ]
    sweeps = {}
    for name, grid in (("625", []), ("3750", ["sweep.grid.lam=0,1,2,3,4,5", "controller=preconditioned"])):
        for workers in (1, 2):
            args = ["sweep", "--quiet", "--workers", str(workers), "--out", str(out), *grid]
            timed(args, env, 1, clean_out)  # warm the caches for this grid
            sweeps[name, workers] = timed(args, env, repeat, clean_out)
            rows.append((f"rmp sweep, {name} runs, {workers} worker(s)", sweeps[name, workers]))
    width = max(len(name) for name, _ in rows)
    for name, seconds in rows:
        print(f"{name:<{width}}  {seconds:7.2f} s")
    print(f"one flight: traced / exported = {traced / exported:.2f}", end=", ")
    print(f"empty cache / exported = {cold / exported:.2f}")
    for name in ("625", "3750"):
        print(f"sweep {name}: 1 worker / 2 workers = {sweeps[name, 1] / sweeps[name, 2]:.2f}")
    shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
