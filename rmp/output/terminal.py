"""What a command prints: tables with their units (rich), and progress on stderr."""

from __future__ import annotations

import shutil
import sys
import threading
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
SHARES = ("share_", "_fraction", "success_rate", "_where_")  # columns that are fractions, printed as %
GAIN_SET_COLUMNS = ("gain_set", "precond_gains", "euclid_gains")  # labels printed in words
FRACTIONS = ("helps", "hurts", "slower", "faster", "precond_lower_error", "precond_gaining")  # so are these


def is_share(column: str) -> bool:
    """Whether ``column`` holds fractions, which the terminal prints in per cent."""
    name = column.split(".")[-1]
    return name in FRACTIONS or any(s in name for s in SHARES)


def header(column: str) -> str:
    """A column's header with its unit: 'pos_rms [m]', 'share_better [%]'."""
    if is_share(column):
        return f"{column} [%]"
    unit = UNITS.get(column.split(".")[-1])
    return f"{column} [{unit}]" if unit else column


def gain_set_words(label: str) -> str:
    """A gain set's label in short words: 'selected_preconditioned' -> "sweep's preconditioned",
    'euclidean+preconditioned' -> "paper's Euclidean = paper's preconditioned"."""
    from rmp.output.verdict import GAIN_WORDS

    words = (GAIN_WORDS.get(n, n).removeprefix("the ").removesuffix(" gains") for n in label.split("+"))
    return " = ".join(words)


def cell(value) -> str:
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return "" if pd.isna(value) else f"{value:.4g}"
    return str(value)


def terminal_width() -> int:
    """The terminal's columns: COLUMNS, else the terminal's size, else 100."""
    return shutil.get_terminal_size((100, 24)).columns


def table(frame: pd.DataFrame, title: Optional[str] = None, width: Optional[int] = None) -> str:
    """``frame`` as rich tables no wider than ``width`` (the terminal's), the units in the
    headers, fractions in per cent: columns that do not fit go to a next table, which repeats
    the leading text columns (what a row is), and a long text wraps."""
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    width = width or terminal_width()
    named = [c for c in frame.columns if str(c) in GAIN_SET_COLUMNS]
    frame = frame.assign(**{str(c): frame[c].map(gain_set_words) for c in named}) if named else frame
    headers = [header(str(c)).replace(" [", "\n[", 1) for c in frame.columns]  # the unit under the name
    cells = [
        [f"{100 * v:.0f}" if isinstance(v, float) and not pd.isna(v) and is_share(str(c)) else cell(v)
         for c, v in zip(frame.columns, row)]
        for row in frame.itertuples(index=False)
    ]  # fmt: skip
    numeric = [frame[c].dtype.kind in "fi" for c in frame.columns]
    console = Console(width=width, record=True, file=_Null())
    for n, part in enumerate(_parts(headers, cells, numeric, width)):
        if title or n:
            console.print(escape(title if n == 0 else f"{title or 'table'} (continued)"), highlight=False)
        shown = Table(header_style="bold")
        for k in part:
            shown.add_column(escape(headers[k]), justify="right" if numeric[k] else "left")
        for row in cells:
            shown.add_row(*(escape(row[k]) for k in part))
        console.print(shown)
    return "\n".join(line.rstrip() for line in console.export_text().rstrip().splitlines())


def _parts(headers: list[str], cells: list[list[str]], numeric: list[bool], width: int) -> list[list[int]]:
    """The columns of each table, in order: as many as fit in ``width``, each table led by the
    leading text columns (what a row is; at most half the width)."""
    size = [
        max([*map(len, h.splitlines())] + [len(row[k]) for row in cells]) + 3 for k, h in enumerate(headers)
    ]
    keys: list[int] = []
    for k, is_number in enumerate(numeric):
        if is_number or 1 + sum(size[j] for j in keys) + size[k] > width // 2:
            break
        keys.append(k)
    parts, current = [], list(keys)
    for k in range(len(keys), len(headers)):
        if len(current) > len(keys) and 1 + sum(size[j] for j in current) + size[k] > width:
            parts.append(current)
            current = list(keys)
        current.append(k)
    return parts + [current] if len(current) > len(keys) or not parts else parts


class _Null:
    def write(self, _text: str) -> int:
        return 0

    def flush(self) -> None:
        return None


HEARTBEAT = 10.0  # [s] without a tick, after which a log hears that the work goes on


@contextmanager
def _lines(label: str) -> Iterator[Callable[[int, int], None]]:
    """tick(done, total) printing a line each, and a line every HEARTBEAT seconds without one
    (a compilation, a stage whose first task is long), from a thread that ends with the block."""
    start, last, lock, stop = (
        time.perf_counter(),
        [time.perf_counter(), "started"],
        threading.Lock(),
        threading.Event(),
    )

    def say(what: str) -> None:
        print(f"rmp: {label}: {what} after {time.perf_counter() - start:.1f} s", file=sys.stderr, flush=True)

    def line(done: int, total: int) -> None:
        with lock:
            last[:] = [time.perf_counter(), f"{done}/{total}"]
            say(last[1])

    def beat() -> None:
        while not stop.wait(min(HEARTBEAT, 1.0)):
            with lock:
                if time.perf_counter() - last[0] >= HEARTBEAT:
                    last[0] = time.perf_counter()
                    say(f"{last[1]}, still working")

    thread = threading.Thread(target=beat, name="rmp-progress", daemon=True)
    thread.start()
    try:
        yield line
    finally:
        stop.set()
        thread.join()


@contextmanager
def progress(quiet: bool, label: str) -> Iterator[Optional[Callable[[int, int], None]]]:
    """A rich progress bar with ETA on stderr (its clock runs from the start), or a line per
    tick where stderr is not a terminal (a log file, CI), and one every HEARTBEAT seconds
    without a tick; yields tick(done, total), or None when ``quiet``."""
    if quiet:
        yield None
        return
    from rich.console import Console

    console = Console(stderr=True)
    if not console.is_terminal:
        with _lines(label) as line:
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
