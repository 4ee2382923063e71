"""Every file rmp writes: its name and columns, in one place, and its atomic write (a temporary
file in its folder, then a rename).

The paper's pgfplots figures read the run and reference CSVs by these names and columns
(data/{exact,inexact}_f10_u100_{law}_{trajectory,errors_control}.csv).
"""

from __future__ import annotations

import errno
import os
import tempfile
from contextlib import contextmanager
from pathlib import Path
from typing import TYPE_CHECKING, Iterator

from rmp.errors import UserError, one_line

if TYPE_CHECKING:  # numpy and pandas load with the first table read or written, not with the names
    import numpy as np
    import pandas as pd

_UMASK = os.umask(0)
os.umask(_UMASK)


_ROOT: list[Path] = []  # the folder the running command may write in (confine)


def confine(out: Path | None) -> None:
    """Confine every later write of this process to ``out`` (None: no confinement): a path
    that leaves it, through ``..`` or a symbolic link under it that points elsewhere, is
    refused before anything is written. The command line sets it to each command's folder."""
    _ROOT[:] = [] if out is None else [Path(out).resolve()]


def _confined(path: Path) -> Path:
    path = Path(path)
    if _ROOT and not path.parent.resolve().is_relative_to(_ROOT[0]):
        raise UserError(
            f"refusing to write {path}: it resolves to {path.parent.resolve()}, outside the output folder "
            f"{_ROOT[0]} (a symbolic link?)"
        )
    return path


def write_text(path: Path, text: str) -> Path:
    """Write ``text`` to ``path`` atomically (UTF-8)."""
    return write_bytes(path, text.encode("utf-8"))


def write_bytes(path: Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (temporary file, fsync, rename)."""
    return write_all([(Path(path), data)])[0]


def write_all(items: list[tuple[Path, bytes]]) -> list[Path]:
    """Write every (path, data) or none: each to a temporary file beside it (fsynced), and only
    when all are written are they renamed into place. On any failure (a full disk, say) the
    temporary files and the folders made for them are removed before the error goes on."""
    made, temps = [], []
    try:
        for path, data in items:
            path = _confined(path)
            missing = [d for d in (path.parent, *path.parent.parents) if not d.exists()]
            for d in reversed(missing):
                try:
                    d.mkdir()
                    made.append(d)
                except FileExistsError:  # made at once by another process (drawers): not ours to remove
                    pass
            fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
            temps.append((Path(tmp), path))
            os.chmod(tmp, 0o666 & ~_UMASK)
            with os.fdopen(fd, "wb") as fh:
                fh.write(data)
                fh.flush()
                os.fsync(fh.fileno())
        for tmp, path in temps:
            os.replace(tmp, path)
    except BaseException:
        for tmp, _ in temps:
            tmp.unlink(missing_ok=True)
        for d in reversed(made):
            if d.exists() and not any(d.iterdir()):
                d.rmdir()
        raise
    return [path for _, path in temps]


@contextmanager
def atomic_path(path: Path) -> Iterator[Path]:
    """A temporary path beside ``path`` for a writer that wants a file name; renamed on success."""
    path = _confined(Path(path))
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=path.suffix)
    os.close(fd)
    try:
        yield Path(tmp)
        os.chmod(tmp, 0o666 & ~_UMASK)
        os.replace(tmp, path)
    finally:
        Path(tmp).unlink(missing_ok=True)


def under(out: Path, rel: Path) -> Path:
    """``out / rel``, refused unless it stays inside ``out`` (no absolute or ``..`` escape)."""
    base = Path(out).resolve()
    path = (base / rel).resolve()
    if not path.is_relative_to(base):
        raise UserError(f"refusing to write {path}: it is outside the output folder {base}")
    return path


API_COMMAND = "rmp.api.fly"  # provenance's command of Flights.save: what rmp simulate writes
REUSABLE = {  # a command's folder that the same command may write into again (resume, redraw)
    "sweep": (".sweep",),
    "study lambda": ("sweeps",),
    "study sensitivity": (".sensitivity",),
    "study tasks": (".tasks",),
    "reproduce": ("sweeps", "manifest.json"),
}


def resumable() -> bool:
    """Whether the running command's folder holds checkpoints (REUSABLE's folders) that the same
    command resumes from."""
    return bool(_ROOT) and any((_ROOT[0] / m).is_dir() for marks in REUSABLE.values() for m in marks)


def output_folder(out: Path | str | None, command: str, force: bool = False) -> Path:
    """The folder a command writes in: ``--out`` (never '', a folder that can be written, and
    empty unless it is this command's own — to resume or redraw — or ``force``), else a new
    outputs/{date}_{time}_{command}; every later write of the process is confined to it."""
    from datetime import datetime

    if out is None:
        stamp = datetime.now().strftime("%Y-%m-%d_%H-%M-%S")
        base = Path("outputs") / f"{stamp}_{command.replace(' ', '_')}"
        folder, n = base, 1
        while folder.exists():
            folder, n = base.with_name(f"{base.name}_{n}"), n + 1
        hold(folder, command)
    else:
        if not str(out).strip():
            raise UserError(
                f"--out {str(out)!r:.20} names no folder; give one, e.g. --out outputs/run "
                "(or leave --out out)"
            )
        folder = ensure_folder(Path(out))
        hold(folder, command)
        if any(p.name != LOCK for p in folder.iterdir()) and not force and not made_by(folder, command):
            raise UserError(
                f"--out {folder} already holds files that rmp {command} did not write; choose an empty or "
                "new folder, or add --force to write among them"
            )
    confine(folder)
    return folder


LOCK = ".rmp.lock"  # inside an output folder while a command writes it (hold)
_HELD: list = []  # (the lock file's descriptor, its path, the folders made for it)


def hold(folder: Path, command: str) -> None:
    """Lock ``folder`` for this process's ``command`` (flock on ``folder/.rmp.lock``, which
    holds the pid; a dead holder's lock is free) until :func:`release`; refused in one line
    naming the folder and the holder while another process writes there."""
    import fcntl

    folder = Path(folder)
    if any(held.parent.resolve() == folder.resolve() for _, held, _ in _HELD):
        return  # this process holds it already
    made = [f for f in [folder, *folder.parents] if not f.exists()]  # deepest first
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / LOCK
    while True:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.read(fd, 200).decode(errors="replace").strip() or "pid unknown"
            os.close(fd)
            raise UserError(
                f"--out {folder} is being written by another rmp ({holder}); wait for it to end or "
                "choose another folder"
            ) from None
        if os.path.exists(path) and os.stat(path).st_ino == os.fstat(fd).st_ino:
            break
        os.close(fd)  # its holder removed it as we opened it: lock the new one
    os.ftruncate(fd, 0)
    os.write(fd, f"pid {os.getpid()}, rmp {command}".encode())
    _HELD.append((fd, path, made))


def release() -> None:
    """Unlock what :func:`hold` locked: remove the lock file, and the folders made for the
    command that are still empty."""
    while _HELD:
        fd, path, made = _HELD.pop()
        path.unlink(missing_ok=True)
        os.close(fd)
        for folder in made:
            try:
                folder.rmdir()
            except OSError:
                break


def made_by(folder: Path, command: str) -> bool:
    """Whether ``folder`` is a folder of ``command`` (its provenance.json says so, or it holds
    that command's checkpoints)."""
    import json

    if any((folder / marker).exists() for marker in REUSABLE.get(command, ())):
        return True
    record = folder / PROVENANCE
    try:
        if record.stat().st_size > 1 << 20:
            return False
        words = str(json.loads(record.read_text(encoding="utf-8"))["command"]).split()
    except (OSError, UnicodeDecodeError, ValueError, KeyError, TypeError, RecursionError):
        return False
    words = ["rmp", "simulate"] if words[:1] == [API_COMMAND] else words
    return words[1 : 1 + len(command.split())] == command.split()


def ensure_folder(out: Path, option: str = "--out") -> Path:
    """``out`` as an output folder: refused at once if it exists and is not a folder, cannot
    be written (so that no run is flown in vain), or goes through a symbolic link that loops
    or points at nothing (writing would create the link's target, wherever it points)."""
    out = Path(out)
    for link in (out, *out.parents):
        if link.is_symlink() and not link.exists():
            try:
                link.resolve(strict=True)
            except RuntimeError:
                raise UserError(f"{option} {out}: {link} is a symbolic link that loops") from None
            except OSError as exc:
                loops = exc.errno == errno.ELOOP
                kind = "loops" if loops else f"points at {os.readlink(link)}, which does not exist"
                raise UserError(f"{option} {out}: {link} is a symbolic link that {kind}") from None
    if out.exists() and not out.is_dir():
        raise UserError(f"{option} {out} exists and is not a folder")
    probe = out
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir() or not os.access(probe, os.W_OK | os.X_OK):
        raise UserError(f"{option} {out}: cannot write in {probe}")
    return out


FIGURE_DIGITS, FIGURE_ZERO = 10, 1e-12  # docs/outputs.md: the float format of the figures' CSVs


def write_csv(path: Path, frame: pd.DataFrame) -> Path:
    """Write ``frame`` as CSV atomically (:func:`csv_bytes`)."""
    return write_bytes(path, csv_bytes(path, frame))


def csv_bytes(path: Path, frame: pd.DataFrame) -> bytes:
    """``frame`` as CSV (header row, no index). The figures' CSVs (:func:`is_figure_data`) hold
    floats to FIGURE_DIGITS significant digits, with magnitudes below FIGURE_ZERO (SI units)
    written as 0; every other table keeps each float's shortest exact repr, since it is read
    back for decisions (resumed sweeps, tie-breaks)."""
    if not is_figure_data(path):
        return frame.to_csv(index=False, lineterminator="\n").encode("utf-8")
    import numpy as np

    floats = [c for c in frame.columns if frame[c].dtype.kind == "f"]
    tidy = frame.assign(**{c: _figure_text(frame[c].to_numpy(dtype=float, na_value=np.nan)) for c in floats})
    return tidy.to_csv(index=False, lineterminator="\n").encode("utf-8")


def _figure_text(values: np.ndarray) -> list[str]:
    """Floats as the figures' CSVs write them: %.{FIGURE_DIGITS}g, 0 below FIGURE_ZERO, NaN (and
    a missing value) as an empty field: the text pandas' float_format writes, in half its time."""
    import numpy as np

    form = f"%.{FIGURE_DIGITS}g"
    tidy = np.where(np.abs(values) < FIGURE_ZERO, 0.0, values)
    return [form % x if x == x else "" for x in tidy.tolist()]


# ---- names and columns (README: Outputs) ----


def experiment_summary(experiment: str) -> str:
    """rmp reproduce's summary.json of one experiment's runs."""
    return f"summary_{experiment}.json"


def manifested(out: Path) -> list[Path]:
    """The files of rmp reproduce's folder ``out`` that its manifest lists: all but the
    manifest itself, the checkpoints and hidden files."""
    return sorted(
        p
        for p in Path(out).rglob("*")
        if p.is_file() and p.name != MANIFEST and CHECKPOINTS not in p.parts and not p.name.startswith(".")
    )


DATA, FIGURES, SWEEPS, PAPER_GAINS = Path("data"), Path("figures"), Path("sweeps"), Path("paper_gains")
SUMMARY, REPORT, MANIFEST, PROVENANCE = "summary.json", "REPORT.md", "manifest.json", "provenance.json"


def config_yaml(label: str = "") -> str:
    """A resolved config: config.yaml, or config_{label}.yaml where a folder holds several."""
    return f"config_{label}.yaml" if label else "config.yaml"


def is_config(path: Path) -> bool:
    return Path(path).name.startswith("config") and Path(path).suffix == ".yaml"


# references (rmp reference), by the field whose integral curve they are, and by experiment
REFERENCE_FILES = {"field": "trajectory.csv", "alt_field": "inexact_trajectory.csv"}
REFERENCE_BY_EXPERIMENT = {"exact": "trajectory.csv", "inexact": "inexact_trajectory.csv"}
REFERENCE_COLUMNS = ("q_ref_x", "q_ref_y")
VECTOR_FIELD, WALLS, REFERENCE_COMPARISON, ERRATUM = (
    "vector_field.csv",
    "maze_walls.csv",
    "reference_comparison.csv",
    "erratum.csv",
)
VECTOR_FIELD_COLUMNS, WALL_COLUMNS = ("x", "y", "u", "v"), ("x0", "y0", "x1", "y1")

# runs (rmp simulate): {experiment}_f{f_max}_u{tau_max}_{law}_{trajectory,errors_control}.csv
TRAJECTORY_COLUMNS = ["t", "q_x", "q_y", "q_z"] + [f"r{i}{j}" for i in (1, 2, 3) for j in (1, 2, 3)]
ERROR_COLUMNS = ["t", "pos_err", "vel_err", "u_norm", "f"]
TRAJECTORY, ERRORS = "trajectory", "errors_control"


def run_stem(experiment: str, f_max: float, tau_max: float) -> str:
    """{experiment}_f{f_max:g}_u{tau_max:g}, the paper's file stem of one experiment's runs."""
    return f"{experiment}_f{f_max:g}_u{tau_max:g}"


def run_csv(stem: str, law: str, kind: str) -> str:
    """The CSV of one law's run: ``kind`` is TRAJECTORY or ERRORS."""
    return f"{stem}_{law}_{kind}.csv"


def is_figure_data(path: Path) -> bool:
    """Whether ``path`` is one of the CSVs the paper's figures read: references, quiver,
    walls, runs."""
    name = Path(path).name
    fixed = (*REFERENCE_FILES.values(), VECTOR_FIELD, WALLS)
    return name in fixed or name.endswith((f"_{TRAJECTORY}.csv", f"_{ERRORS}.csv"))


PAPER_STEMS = tuple(run_stem(e, 10, 100) for e in ("exact", "inexact"))  # Section V's saturation

# sweeps (rmp sweep): the table, the best gains, checkpoints
CHECKPOINTS, FINGERPRINT = ".sweep", "fingerprint"


def sweep_csv(name: str) -> str:
    return f"sweep_{name}.csv"


def best_gains(name: str) -> str:
    return f"best_{name}.yaml"


CHUNKS = "chunk_*.csv"  # every chunk_csv


def chunk_csv(i: int) -> str:
    return f"chunk_{i:05d}.csv"


# studies
LAMBDA_STUDY, LAMBDA_JOINT, LAMBDA_JOINT_BEST = (
    "lambda_study.csv",
    "lambda_joint.csv",
    "lambda_joint_best.csv",
)
LAMBDA_MAP, LAMBDA_MAP_POINTS, LAMBDA_MAP_SUMMARY = (
    "lambda_map.csv",
    "lambda_map_points.csv",
    "lambda_map_summary.csv",
)
ROBUSTNESS, ROBUSTNESS_SUMMARY = "robustness.csv", "robustness_summary.csv"
ROBUSTNESS_FILES = {  # the paired protocol's tables (the own-gains protocol writes the first and the summary)
    "runs": ROBUSTNESS,
    "paired": "robustness_paired.csv",
    "verdicts": "robustness_verdicts.csv",
    "summary": ROBUSTNESS_SUMMARY,
    "measures": "robustness_measures.csv",
    "drivers": "robustness_drivers.csv",
}
GEODESICS, GEODESIC_PATHS, GEODESIC_CURVES, GEODESICS_SUMMARY = (
    "geodesics.csv",
    "geodesic_paths.csv",
    "geodesic_curves.csv",
    "geodesics_summary.csv",
)
STABILITY, STABILITY_SUMMARY = "stability.csv", "stability_summary.csv"
PEER, PEER_TRACES = "peer.csv", "peer_traces.csv"
DIAGNOSE_SUMMARY = "diagnose_summary.csv"
TUNE_PATH, TUNE_COMPARISON = "tune_path.csv", "tune_comparison.csv"
SENSITIVITY, SENSITIVITY_SAMPLES, SENSITIVITY_SUMMARY, SENSITIVITY_DRIVERS = (
    "sensitivity.csv",
    "sensitivity_samples.csv",
    "sensitivity_summary.csv",
    "sensitivity_drivers.csv",
)


def diagnose_csv(experiment: str) -> str:
    return f"diagnose_{experiment}.csv"


COMPARE_FILES = {
    "runs": "compare_runs.csv",
    "paired": "compare_paired.csv",
    "verdicts": "compare_verdicts.csv",
    "protocol": "compare_protocol.csv",
    "why": "compare_why.csv",
}
COMPARE_MD = "COMPARE.md"


MAY_BE_EMPTY = (WALLS,)  # a world without walls (docs/trajectories.md)


def read_table(path: Path, columns=(), flags=(), texts=()) -> pd.DataFrame:
    """The CSV at ``path`` with at least ``columns``, all finite, ``flags``, all true or false,
    and ``texts``, and rows unless it may be empty; else a UserError naming them."""
    import numpy as np
    import pandas as pd

    if not path.is_file():
        raise UserError(f"missing {path}")
    try:
        frame = pd.read_csv(path)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError, OSError) as exc:
        raise UserError(f"{path} is not a CSV table: {one_line(exc)}") from None
    for column in flags:
        if column not in frame.columns or frame[column].dtype != bool:
            raise UserError(f"{path}: column '{column}' must hold True or False")
    for column in (*texts, *columns):
        if column not in frame.columns:
            held = ", ".join(c if c.isprintable() else repr(c) for c in map(str, frame.columns))
            raise UserError(f"{path} has no column '{column}' (columns: {held})")
    for column in columns:
        values = pd.to_numeric(frame[column], errors="coerce")
        empty = len(values) == 0 and path.name not in MAY_BE_EMPTY
        if values.isna().any() or not np.isfinite(values).all() or empty:
            raise UserError(f"{path}: column '{column}' must hold finite numbers")
    return frame


def no_arrows():
    """vector_field.csv's columns without rows: where rmp wrote none (no point of its grid is in
    the maze, or the field is finite at none), the figures draw no arrows."""
    import pandas as pd

    return pd.DataFrame({c: pd.Series(dtype=float) for c in VECTOR_FIELD_COLUMNS})


def read_quiver(data: Path):
    """``data``/vector_field.csv, checked, or :func:`no_arrows` where there is none."""
    path = Path(data) / VECTOR_FIELD
    return read_table(path, VECTOR_FIELD_COLUMNS) if path.is_file() else no_arrows()
