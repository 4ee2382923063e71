"""The fixture study's figure."""

from __future__ import annotations

from pathlib import Path

from rmp.output.files import read_table
from rmp.output.style import subplots


def figures(folder: Path):
    from tests.study_fixture import SPEEDS

    table = read_table(folder / SPEEDS, ("duration",))
    fig, ax = subplots(figsize=(4, 3), layout="constrained")
    ax.bar(table["experiment"], table["duration"])
    ax.set_ylabel("duration [s]")
    return [("speeds", fig)]
