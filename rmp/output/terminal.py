"""What a command prints: tables with their units (rich), and progress on stderr."""

from __future__ import annotations

import sys
import time
from contextlib import contextmanager
from typing import Callable, Iterator, Optional

import pandas as pd

UNITS = {  # column -> unit, as docs/outputs.md gives them
    "pos_rms": "m",
    "pos_max": "m",
    "pos_final": "m",
    "pos_max_settled": "m",
    "min_clearance": "m",
    "vel_rms": "m/s",
    "vel_max": "m/s",
    "stop_time": "s",
    "t": "s",
    "u2_l2": "(f²+‖τ‖²)·s",
    "u2_peak": "f²+‖τ‖²",
    "effort_l2": "(f²+‖τ‖²)·s",
    "effort_peak_quarter": "f²+‖τ‖²",
    "objective": "(f²+‖τ‖²)·s",
    "kq": "1/s²",
    "kv": "1/s",
    "kR": "N·m",
    "kOmega": "N·m·s",
    "diff_median": "measure's",
}
SHARES = ("share_", "_fraction", "success_rate")  # columns that are fractions, printed as %


def header(column: str) -> str:
    """A column's header with its unit: 'pos_rms [m]', 'share_better [%]'."""
    name = column.split(".")[-1]
    if any(s in name for s in SHARES):
        return f"{column} [%]"
    unit = UNITS.get(name)
    return f"{column} [{unit}]" if unit else column


def cell(value) -> str:
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return "" if pd.isna(value) else f"{value:.4g}"
    return str(value)


def table(frame: pd.DataFrame, title: Optional[str] = None) -> str:
    """``frame`` as a rich table, the units in the headers, fractions in per cent."""
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    shown = Table(title=title and escape(title), title_justify="left", header_style="bold")
    for column in frame.columns:
        shown.add_column(
            escape(header(str(column))), justify="right" if frame[column].dtype.kind in "fi" else "left"
        )
    for row in frame.itertuples(index=False):
        shown.add_row(
            *(
                f"{100 * v:.0f}"
                if isinstance(v, float) and any(s in str(c) for s in SHARES)
                else escape(cell(v))
                for c, v in zip(frame.columns, row)
            )
        )
    console = Console(width=400, record=True, file=_Null())
    console.print(shown)
    return console.export_text().rstrip()


class _Null:
    def write(self, _text: str) -> int:
        return 0

    def flush(self) -> None:
        return None


@contextmanager
def progress(quiet: bool, label: str) -> Iterator[Optional[Callable[[int, int], None]]]:
    """A rich progress bar with ETA on stderr, or a line per tick where stderr is not a
    terminal (a log file, CI); yields tick(done, total), or None when ``quiet``."""
    if quiet:
        yield None
        return
    from rich.console import Console

    console = Console(stderr=True)
    if not console.is_terminal:
        start = time.perf_counter()

        def line(done: int, total: int) -> None:
            print(f"rmp: {label}: {done}/{total} after {time.perf_counter() - start:.1f} s", file=sys.stderr)

        yield line
        return
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
        TimeRemainingColumn,
    )

    columns = (TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn())
    with Progress(*columns, TextColumn("eta"), TimeRemainingColumn(), console=console) as bar:
        task = bar.add_task(label, total=None)
        yield lambda done, total: bar.update(task, completed=done, total=total)
