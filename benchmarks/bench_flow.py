"""How many of rmp's modules one ``rmp simulate controller=preconditioned`` calls into, how
often the upper floors (config, flights, studies, output, cli) return to a module and to a
layer they had left, and how often the maze and the fields are built. Prints the figures; run from
the checkout:

    .venv/bin/python benchmarks/bench_flow.py
"""

from __future__ import annotations

import sys
import tempfile
from collections import Counter
from pathlib import Path

import rmp
from rmp import cli

ROOT = Path(rmp.__file__).parent
UPPER = ("config", "setup", "flights", "studies", "output", "cli", "api")


def module_of(filename: str) -> str | None:
    path = Path(filename)
    if ROOT not in path.parents:
        return None
    return ".".join(path.relative_to(ROOT.parent).with_suffix("").parts)


def flow(overrides: list[str]) -> list[tuple[str, str]]:
    """(module, function) of every call into rmp's code while ``rmp simulate OVERRIDES`` runs."""
    calls: list[tuple[str, str]] = []

    def profile(frame, event, arg):
        if event == "call" and frame.f_code.co_name != "<module>":  # calls, not imports
            module = module_of(frame.f_code.co_filename)
            if module is not None:
                calls.append((module, frame.f_code.co_name))

    with tempfile.TemporaryDirectory() as out:
        sys.setprofile(profile)
        try:
            cli.app(["simulate", *overrides, "--quiet", "--out", f"{out}/sim"], standalone_mode=False)
        finally:
            sys.setprofile(None)
    return calls


def main() -> None:
    layer = lambda m: (m.split(".") + [""])[1]  # noqa: E731
    for overrides in (["controller=preconditioned", "sim.duration=1"], ["sim.duration=1"]):
        calls = flow(overrides)
        modules = sorted({m for m, _ in calls})
        upper = [m for m, _ in calls if layer(m) in UPPER]
        print(f"rmp simulate {' '.join(overrides)}:")
        names = ", ".join(sorted({*upper}))
        print(f"  modules called: {len(modules)}, of the upper floors {len({*upper})}: {names}")
        back = _returns([layer(m) for m in upper])
        print(f"  upper floors return to a module they left {_returns(upper)} times, to a layer {back}")
        counts = Counter(name for _, name in calls)
        print(
            f"  the maze built {counts['from_centre_line']} time(s), a field {counts['build_field']} time(s)"
        )


def _returns(sequence: list[str]) -> int:
    """How often ``sequence`` enters an item it had left before."""
    runs = [x for i, x in enumerate(sequence) if i == 0 or sequence[i - 1] != x]
    return sum(x in runs[:i] for i, x in enumerate(runs))


if __name__ == "__main__":
    main()
