"""What a command costs around its flights, side by side in one run: start-up (--version,
--help, config), one flight with an empty cache, with compiled programs but tracing again,
and with everything kept; a 625-run sweep on 1 and 2 workers; a 3750-run sweep (625 gains x
6 lambdas) on 1 and 2 workers. Each in its own process, as a user runs it, with a cache
folder of its own (RMP_JAX_CACHE). With ``--baseline DIR`` (another checkout of rmp, set up
by its own ``make setup``), each measurement alternates between this tree and DIR, so that
both columns see the same machine. With ``--sensitivity N``, also ``rmp study sensitivity``
of N samples on the jax engine (warm) and on numpy, each tree, and numpy / jax. With
``--reproduce``, also ``rmp reproduce`` with everything kept (best of --repeat, after one run
that fills the caches) and with an empty cache (one run). Prints seconds and the ratios.
Usage: python benchmarks/bench_startup.py [--repeat 2] [--baseline DIR] [--sensitivity 4] [--reproduce]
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

HERE = Path(__file__).resolve().parent.parent


class Tree:
    """One checkout of rmp, run with its own environment and a cache folder of its own."""

    def __init__(self, root: Path, work: Path, python: str) -> None:
        self.root, self.cache, self.out = root, work / "cache", work / "out"
        self.command = [python, "-m", "rmp"]
        self.env = os.environ | {"RMP_JAX_CACHE": str(self.cache)}
        self.env.pop("PYTHONDONTWRITEBYTECODE", None)  # as make runs it (Makefile): bytecode is kept

    def run(self, args: list[str], fresh: str = "out") -> float:
        """Wall seconds of ``rmp ARGS`` after clearing ``fresh`` (out, kept or all)."""
        shutil.rmtree(self.out, ignore_errors=True)
        if fresh == "all":
            shutil.rmtree(self.cache, ignore_errors=True)
        if fresh == "traced":  # jax's compiled programs stay; what rmp keeps beside them goes
            for kept in ("exported", "curves", "configs"):
                shutil.rmtree(self.cache / kept, ignore_errors=True)
        start = time.perf_counter()
        done = subprocess.run(
            self.command + [a.replace("OUT", str(self.out)) for a in args],
            env=self.env,
            cwd=self.root,
            capture_output=True,
            text=True,
        )
        elapsed = time.perf_counter() - start
        if done.returncode != 0:
            raise SystemExit(f"{self.root}: rmp {' '.join(args)} failed: {done.stderr[-500:]}")
        return elapsed


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeat", type=int, default=2)
    parser.add_argument("--baseline", type=Path, help="another checkout of rmp with its own .venv")
    parser.add_argument(
        "--sensitivity", type=int, default=0, help="samples of rmp study sensitivity (0: none)"
    )
    parser.add_argument("--reproduce", action="store_true", help="also rmp reproduce, warm and cold")
    options = parser.parse_args()
    work = Path(tempfile.mkdtemp(prefix="rmp-bench-startup-"))
    trees = [Tree(HERE, work / "this", sys.executable)]
    if options.baseline:
        root = options.baseline.resolve()
        trees.append(Tree(root, work / "baseline", str(root / ".venv" / "bin" / "python")))

    def best(args: list[str], fresh: str = "out", repeat: int = options.repeat) -> list[float]:
        times = [[] for _ in trees]
        for _ in range(repeat):
            for tree, seen in zip(trees, times):
                seen.append(tree.run(args, fresh))
        return [min(seen) for seen in times]

    rows = []
    for args in (["--version"], ["--help"], ["config"]):
        rows.append((f"rmp {' '.join(args)}", best(args)))
    flight = ["simulate", "controller=euclidean", "--quiet", "--out", "OUT"]
    rows.append(("rmp simulate, one flight: empty cache", best(flight, "all", 1)))
    rows.append(("  compiled programs cached, traced again", best(flight, "traced")))
    rows.append(("  everything kept (the default once warm)", best(flight)))
    for name, grid in (("625", []), ("3750", ["sweep.grid.lam=0,1,2,3,4,5", "controller=preconditioned"])):
        for workers in (1, 2):
            args = ["sweep", "--quiet", "--workers", str(workers), "--out", "OUT", *grid]
            best(args, repeat=1)  # warm the caches for this grid
            rows.append((f"rmp sweep, {name} runs, {workers} worker(s)", best(args)))
    if options.sensitivity:
        study = [
            "study",
            "sensitivity",
            "--quiet",
            "--out",
            "OUT",
            f"study.sensitivity.samples={options.sensitivity}",
        ]
        jax = study + ["study.sensitivity.engine=jax"]
        best(jax, repeat=1)  # warm the caches
        rows.append((f"rmp study sensitivity, {options.sensitivity} samples, jax", best(jax, repeat=1)))
        numpy = study + ["study.sensitivity.engine=numpy"]
        rows.append((f"rmp study sensitivity, {options.sensitivity} samples, numpy", best(numpy, repeat=1)))
    if options.reproduce:
        reproduce = ["reproduce", "--quiet", "--out", "OUT"]
        best(reproduce, repeat=1)  # fill the caches
        rows.append(("rmp reproduce, everything kept", best(reproduce)))
        rows.append(("rmp reproduce, empty cache", best(reproduce, "all", 1)))
    width = max(len(name) for name, _ in rows)
    header = "this tree" + ("   baseline   ratio" if len(trees) > 1 else "")
    print(f"{'':<{width}}  {header}")
    for name, seconds in rows:
        line = f"{name:<{width}}  {seconds[0]:7.2f} s"
        if len(seconds) > 1:
            line += f"  {seconds[1]:7.2f} s  {seconds[1] / seconds[0]:5.2f}x"
        print(line)
    found = dict(rows)
    which = " (this tree / baseline)" if len(trees) > 1 else ""
    for name in ("625", "3750"):
        one, two = (found[f"rmp sweep, {name} runs, {w} worker(s)"] for w in (1, 2))
        ratios = " / ".join(f"{a / b:.2f}" for a, b in zip(one, two))
        print(f"sweep {name}: 1 worker / 2 workers = {ratios}{which}")
    if options.sensitivity:
        jax, numpy = (
            found[f"rmp study sensitivity, {options.sensitivity} samples, {e}"] for e in ("jax", "numpy")
        )
        ratios = " / ".join(f"{n / j:.2f}" for n, j in zip(numpy, jax))
        print(f"study sensitivity: numpy / jax = {ratios}{which}")
    shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
