"""The paper's figures from the CSVs in DIR/data (matplotlib), the references', a folder's figure jobs."""

from __future__ import annotations

import io
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Mapping, Protocol, Sequence

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from rmp.errors import UserError, check_interrupt
from rmp.output import files
from rmp.output.files import read_table
from rmp.output.style import finish, quantity_units, subplots, units_of
from rmp.output.sweep_figures import paper_point, sweep_figure

COLORS = {"euclidean": "red", "preconditioned": "blue", "hybrid": "green"}
LABELS = {"euclidean": "Euclidean", "preconditioned": "Precond.", "hybrid": "Hybrid"}
PANELS = (
    ("pos_err", r"Position error $\|p-p_d\|$"),
    ("vel_err", r"Velocity error $\|Rv-v_d\|$"),
    ("u_norm", r"Body torque $\|\tau\|$"),
    ("f", "Thrust $f$"),
)
SAME_GAINS = {"euclidean": ("-", 2.8), "preconditioned": ("--", 1.3), "hybrid": ("-.", 1.3)}  # (line, width)
ERROR_PANELS = ("pos_err", "vel_err")


@dataclass(frozen=True)
class ExperimentData:
    """What one figure draws: the reference, the runs of every law the folder holds, the
    quiver and the walls; the gains (and λ) each law flew and the torque input, from the
    folder's resolved configs (empty where it has none)."""

    stem: str
    reference: pd.DataFrame
    runs: dict[str, tuple[pd.DataFrame, pd.DataFrame]]
    quiver: pd.DataFrame
    walls: pd.DataFrame
    flown: dict[str, str] = field(default_factory=dict)
    torque_input: str = "moment"
    plant: str = "ideal"
    gains: dict[str, tuple] = field(default_factory=dict)


def experiment_stems(data: Path) -> list[str]:
    """{experiment}_f{f}_u{u} stems with the CSVs of at least one law in ``data``."""
    stems = set()
    for law in COLORS:
        suffix = files.run_csv("", law, files.TRAJECTORY)
        for path in data.glob(f"*{suffix}"):
            stem = path.name[: -len(suffix)]
            if re.fullmatch(r"(exact|inexact)_f[^_]+_u[^_]+", stem):
                stems.add(stem)
    return sorted(stems)


def load_experiment(
    data: Path,
    stem: str,
    frames: Mapping[Path, pd.DataFrame] | None = None,
    configs: Mapping[str, dict] | None = None,
) -> ExperimentData:
    """Read and check the CSVs of one experiment's figure, or take them from ``frames`` (a
    stage's outputs, by path) when given; the runs' configs (as plain data, by law) from
    ``configs``, else from the folder's resolved configs."""
    experiment = stem.split("_")[0]

    def read(name: str, columns) -> pd.DataFrame:
        return read_table(data / name, columns) if frames is None else frames[data / name]

    def has(name: str) -> bool:
        return (data / name).is_file() if frames is None else data / name in frames

    runs = {
        c: (
            read(files.run_csv(stem, c, files.TRAJECTORY), ("t", "q_x", "q_y")),
            read(files.run_csv(stem, c, files.ERRORS), ("t",) + tuple(k for k, _ in PANELS)),
        )
        for c in COLORS
        if has(files.run_csv(stem, c, files.TRAJECTORY))
    }
    if configs is None:
        configs = {c: _config(data.parent / files.config_yaml(f"{experiment}_{c}")) for c in runs}
    configs = {c: configs[c] for c in runs if configs.get(c)}
    flown = {c: _gains_text(cfg) for c, cfg in configs.items()}
    first = next(iter(configs.values()), {})
    torque = (first.get("body") or {}).get("torque_input")
    return ExperimentData(
        stem,
        read(files.REFERENCE_BY_EXPERIMENT[experiment], ("q_ref_x", "q_ref_y")),
        runs,
        read(files.VECTOR_FIELD, files.VECTOR_FIELD_COLUMNS)
        if has(files.VECTOR_FIELD)
        else files.no_arrows(),
        read(files.WALLS, files.WALL_COLUMNS),
        flown,
        torque if torque in ("moment", "acceleration") else "moment",
        str((first.get("plant") or {}).get("kind", "ideal")),
        {c: _gains(cfg) for c, cfg in configs.items() if cfg},
    )


def _config(path: Path) -> dict:
    """A resolved config the folder holds, as plain data; {} if none or unreadable (the figure
    then names no gains)."""
    from rmp.config.yaml_files import read_yaml

    try:
        return read_yaml(path, "config") if path.is_file() else {}
    except (UserError, ValueError, TypeError):
        return {}


def _gains(cfg: dict) -> tuple:
    """(k_R, k_q, k_v, k_Ω) of a plain config."""
    gains = cfg.get("gains") or {}
    return tuple(gains.get(k) for k in ("kR", "kq", "kv", "kOmega"))


def _gains_text(cfg: dict) -> str:
    """'(5.75, 5.75, 5.05, 5.05), λ = 1' of a plain config."""
    gains = cfg.get("gains") or {}
    values = ", ".join(f"{gains.get(k, float('nan')):g}" for k in ("kR", "kq", "kv", "kOmega"))
    lam = (cfg.get("controller") or {}).get("lam")
    return f"({values})" + (f", λ = {lam:g}" if isinstance(lam, (int, float)) else "")


def mark_ends(ax, reference: pd.DataFrame, size: float) -> None:
    """The reference's start p_d(0) (orange) and end p_d(t_f) (green), in the xy plane."""
    start, end = reference.iloc[0], reference.iloc[-1]
    ax.plot(start.q_ref_x, start.q_ref_y, "o", color="orange", ms=size, label="start $p_d(0)$")
    ax.plot(end.q_ref_x, end.q_ref_y, "o", color="green", ms=size, label="end $p_d(t_f)$")


def switch_times(errors: pd.DataFrame) -> np.ndarray:
    """When the hybrid law's preconditioner turned on or off (column precond_on); none else."""
    if "precond_on" not in errors:
        return np.array([])
    on = errors["precond_on"].to_numpy()
    return errors["t"].to_numpy()[1:][on[1:] != on[:-1]]


def coinciding(d: ExperimentData) -> dict[str, str]:
    """law -> the earlier law whose errors and inputs it repeats to 1e-9 (say, a hybrid law that
    never switched): the figure says so, since one curve hides the other."""
    same, laws = {}, list(d.runs)
    for i, c in enumerate(laws):
        for other in laws[:i]:
            a, b = d.runs[c][1], d.runs[other][1]
            columns = [k for k, _ in PANELS]
            if len(a) == len(b) and np.allclose(
                a[columns].to_numpy(), b[columns].to_numpy(), rtol=0, atol=1e-9
            ):
                same[c] = other
                break
    return same


def paper_figure(
    d: ExperimentData, log_errors: bool = False, subtitle: str | None = None, fig=None, axes=None
) -> Figure:
    """Figures 1-2 of the paper: (a) xy projection, (b)-(e) errors and inputs against time, for
    every law the folder holds (the hybrid law's switches dotted), the body's start q₀ marked,
    the gains each law flew in the title; ``log_errors``: the error panels on a log scale.
    Drawn into ``axes`` (five: trajectory, position, velocity, torque, thrust) or ``fig`` when
    given, else a new Figure."""
    if axes is None:
        fig = fig if fig is not None else Figure(figsize=(11, 8.5), layout="constrained")
        grid = fig.add_gridspec(2, 3, width_ratios=(1.15, 1, 1))
        axes = [fig.add_subplot(grid[:, 0])] + [fig.add_subplot(grid[i // 2, 1 + i % 2]) for i in range(4)]
    fig, same = axes[0].figure, coinciding(d)
    labels = {
        c: LABELS[c] + (f" (= {LABELS[same[c]]}: the curves coincide)" if c in same else "") for c in d.runs
    }
    styles = {c: ("--" if c in same else "-", 1.2) for c in d.runs}
    styles = {c: SAME_GAINS[c] for c in d.runs} if same_gains(d) else styles
    _trajectory_panel(axes[0], d, styles, labels)
    units = quantity_units(d.plant, d.torque_input)
    for i, (column, title) in enumerate(PANELS):
        axis = axes[1 + i]
        for c, (_, errors) in d.runs.items():
            ls, lw = styles[c]
            axis.plot(errors.t, errors[column], color=COLORS[c], lw=lw, ls=ls, label=labels[c])
            for t in switch_times(errors):
                axis.axvline(t, color=COLORS[c], lw=0.8, ls=":")
        axis.set_title(f"({'bcde'[i]}) {title}")
        axis.set_xlabel("t [s]")
        axis.set_ylabel(units[column], fontsize=8)
        if log_errors and column in ERROR_PANELS:
            axis.set_yscale("log")
        if i == 0:
            axis.legend(fontsize=8)
    fig.suptitle("\n".join(_title_lines(d, subtitle)), fontsize=11)
    return fig


def _title_lines(d: ExperimentData, subtitle: str | None) -> list[str]:
    """The experiment, the gains each law flew and, when every law flew the same, that its
    curves may lie on each other and how each is drawn."""
    exact = d.stem.startswith("exact")
    title = "Tracking an integral curve of X" if exact else "Tracking a curve that is not integral for X"
    gains = "; ".join(f"{LABELS[c]} {text}" for c, text in d.flown.items())
    lines = [title + (f": {subtitle}" if subtitle else "")]
    lines += [f"gains (k_R, k_q, k_v, k_Ω): {gains}"] if gains else []
    if same_gains(d):
        drawn = ", ".join(f"{LABELS[c]} {WORDS[SAME_GAINS[c][0]]}" for c in d.runs)
        lines.append(f"every law flies the same gains, so the curves may lie on each other: {drawn}")
    return lines


WORDS = {"-": "wide solid", "--": "dashed", "-.": "dash-dotted"}


def same_gains(d: ExperimentData) -> bool:
    """Whether two or more laws flew, all with the same gains (their configs say)."""
    return len(d.runs) > 1 and len(d.gains) == len(d.runs) and len(set(d.gains.values())) == 1


def _trajectory_panel(ax, d: ExperimentData, styles: dict, labels: dict) -> None:
    """Panel (a): the walls, the quiver of X, the desired curve, each law's flight and the start."""
    for w in d.walls.itertuples():
        ax.plot([w.x0, w.x1], [w.y0, w.y1], color="black", lw=2)
    q = d.quiver
    style = {"angles": "xy", "scale_units": "xy", "scale": 4.0, "width": 0.004}
    ax.quiver(q.x, q.y, q.u, q.v, color=(0.4, 0.4, 1.0, 0.6), **style)
    ax.plot(d.reference.q_ref_x, d.reference.q_ref_y, "k--", lw=2.5, label="Desired")
    for c, (traj, _) in d.runs.items():
        ls, lw = styles[c]
        ax.plot(traj.q_x, traj.q_y, color=COLORS[c], lw=lw * 1.25, ls=ls, label=labels[c])
    mark_ends(ax, d.reference, 7)
    starts = np.array([[traj.q_x.iloc[0], traj.q_y.iloc[0]] for traj, _ in d.runs.values()])
    if len(starts):
        ax.plot(*starts.T, "X", color="black", ms=8, ls="none", label="the body's start $q_0$")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title("(a) Trajectory, xy projection")
    ax.legend(loc="upper right", fontsize=8)


def view3d_figure(d: ExperimentData) -> Figure:
    """The flights in 3-D: the reference and every law's p(t) over the maze's walls, drawn on
    its floor z = 0, at equal scale on all three axes."""
    lacking = [c for c, (traj, _) in d.runs.items() if "q_z" not in traj] + (
        ["reference"] if "q_ref_z" not in d.reference else []
    )
    if lacking:
        raise UserError(f"--3d needs heights (q_z, q_ref_z); the CSVs of {', '.join(lacking)} have none")
    fig = Figure(figsize=(7, 7), layout="constrained")
    ax = fig.add_subplot(projection="3d")
    for w in d.walls.itertuples():
        ax.plot([w.x0, w.x1], [w.y0, w.y1], [0.0, 0.0], color="black", lw=1.5)
    ref = d.reference
    ax.plot(ref.q_ref_x, ref.q_ref_y, ref.q_ref_z, "k--", lw=2, label="Desired")
    for c, (traj, _) in d.runs.items():
        ax.plot(traj.q_x, traj.q_y, traj.q_z, color=COLORS[c], lw=1.5, label=LABELS[c])
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.legend(fontsize=8)
    ax.set_title(f"{d.stem}: the flights in 3-D, equal scales (walls on the floor z = 0)")
    return fig


def reference_figure(
    references: dict[str, pd.DataFrame], quiver: pd.DataFrame, walls: pd.DataFrame
) -> Figure:
    """A reference folder (rmp reference): both references over the maze and the field X."""
    fig, ax = subplots(figsize=(6, 7.5), layout="constrained")
    for w in walls.itertuples():
        ax.plot([w.x0, w.x1], [w.y0, w.y1], color="black", lw=2)
    ax.quiver(
        quiver.x,
        quiver.y,
        quiver.u,
        quiver.v,
        color=(0.4, 0.4, 1.0, 0.6),
        angles="xy",
        scale_units="xy",
        scale=4.0,
        width=0.004,
        label="X",
    )
    styles = {
        "trajectory.csv": ("k--", "the integral curve of X (exact)"),
        "inexact_trajectory.csv": ("m-.", "the other curve (inexact)"),
    }
    for name, ref in references.items():
        style, label = styles[name]
        ax.plot(ref.q_ref_x, ref.q_ref_y, style, lw=2, label=label)
    mark_ends(ax, next(iter(references.values())), 7)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.legend(fontsize=8, loc="upper right")
    fig.suptitle("The references and the maze field X (xy projection)")
    return fig


def folder_units(folder: Path) -> dict[str, str]:
    """:func:`units_of` the config a study's folder holds (config.yaml, else its first
    config_*.yaml)."""
    names = [files.config_yaml()] + sorted(p.name for p in Path(folder).glob(files.config_yaml("*")))
    name = next((n for n in names if (Path(folder) / n).is_file()), files.config_yaml())
    return units_of(_config(Path(folder) / name))


def save(fig: Figure, stem: Path) -> list[Path]:
    """Write ``stem``.png (150 dpi) and ``stem``.pdf, atomically; the layout the PNG computes
    serves the PDF too."""
    from rmp.output.files import write_bytes

    check_interrupt()

    paths = []
    for ext, kwargs in ((".png", {"dpi": 150}), (".pdf", {"metadata": {"CreationDate": None}})):
        buffer = io.BytesIO()
        fig.savefig(buffer, format=ext[1:], **kwargs)
        fig.set_layout_engine("none")  # the axes stay where the layout put them
        paths.append(write_bytes(stem.with_suffix(ext), buffer.getvalue()))
    return paths


@dataclass(frozen=True)
class FigureJob:
    """One drawing of a folder's figures: ``make(*args)`` is the Figure saved as ``stem``, or
    (``stem`` None) a list of (name, Figure) saved in ``figures``. Picklable: workers draw
    jobs side by side."""

    make: Callable
    args: tuple
    figures: Path
    stem: str | None = None


class Drawing(Protocol):
    """What draws a study's figures (rmp.infra.study.Drawn): whether a folder holds its
    tables, and its (stem, Figure) pairs from them."""

    def draws(self, folder: Path) -> bool: ...

    def figures(self, folder: Path) -> list[tuple[str, Figure]]: ...


def figure_jobs(
    folder: Path,
    log_errors: bool = False,
    view3d: bool = False,
    subtitle: str | None = None,
    studies: Sequence[Drawing] = (),
) -> list[FigureJob]:
    """Every figure the CSVs under ``folder``/data and ``folder`` allow, into ``folder``/figures:
    the paper's figure per experiment (``subtitle`` says which gains; with ``log_errors`` also
    its error panels on a log scale, as {stem}_log; with ``view3d`` also in 3-D), the
    references of a reference folder, sweep heatmaps, the figures of each of ``studies`` that
    draws from the folder. The runs' and
    sweeps' CSVs are read and checked here, before anything is drawn."""
    folder = Path(folder)
    data, figures = folder / "data", folder / files.FIGURES
    stems = experiment_stems(data)
    pattern = files.sweep_csv("*")
    sweeps = sorted(list(folder.glob(pattern)) + list((folder / files.SWEEPS).glob(f"*/{pattern}")))
    studies = [s for s in studies if s.draws(folder)]
    references = [n for n in files.REFERENCE_FILES.values() if (data / n).is_file()]
    if references and not (data / files.WALLS).is_file():
        references = []
    if folder.exists() and not folder.is_dir():
        raise UserError(
            f"{folder} is a file, not a folder: rmp plot draws a folder's CSVs, e.g. rmp plot outputs/run"
        )
    if not stems and not sweeps and not studies and not references:
        found = [*folder.glob("*"), *data.glob("*")]
        held = sorted(str(p.relative_to(folder)) for p in found if p.is_file() and not p.name.startswith("."))
        unread = f"; none of its files ({', '.join(held[:3])}{', …' * (len(held) > 3)}) is one it draws from"
        raise UserError(
            f"{data} has no run CSVs (*_euclidean_trajectory.csv) or references, and {folder} no "
            "sweep_*.csv or a study's tables" + unread * bool(held)
        )
    if figures.exists() and not figures.is_dir():
        raise UserError(f"{figures} exists and is not a folder: nowhere to draw")
    jobs = []
    for d in [load_experiment(data, stem) for stem in stems]:
        jobs.append(FigureJob(paper_figure, (d, False, subtitle), figures, d.stem))
        if log_errors:
            jobs.append(FigureJob(paper_figure, (d, True, subtitle), figures, f"{d.stem}_log"))
        if view3d:
            jobs.append(FigureJob(view3d_figure, (d,), figures, f"{d.stem}_3d"))
    if not stems and references:
        shown = {name: read_table(data / name, files.REFERENCE_COLUMNS) for name in references}
        quiver = files.read_quiver(data)
        walls = read_table(data / files.WALLS, files.WALL_COLUMNS)
        jobs.append(FigureJob(reference_figure, (shown, quiver, walls), figures, "references"))
    for path in sweeps:
        table = read_table(path, ("index",), flags=("success",))
        if "success" not in table.columns:
            raise UserError(f"{path} has no column 'success'")
        units = units_of(_config(path.parent / files.config_yaml()))
        jobs.append(
            FigureJob(sweep_figure, (table, path.stem, paper_point(path.stem), units), figures, path.stem)
        )
    return jobs + [FigureJob(study.figures, (folder,), figures) for study in studies]


def made(job: FigureJob) -> list[tuple[str, Figure]]:
    """One job's (stem, Figure) pairs, finished (:func:`finish`): what :func:`draw` saves."""
    drawn = job.make(*job.args)
    pairs = [(job.stem, drawn)] if job.stem is not None else drawn
    return [(name, finish(fig)) for name, fig in pairs]


def draw(job: FigureJob) -> list[Path]:
    """Draw and save one job's figures; the files written."""
    return [path for name, fig in made(job) for path in save(fig, job.figures / name)]


def plot_folder(
    folder: Path,
    log_errors: bool = False,
    view3d: bool = False,
    subtitle: str | None = None,
    studies: Sequence[Drawing] = (),
) -> list[Path]:
    """Draw every figure of :func:`figure_jobs`, one after the other; the files written."""
    jobs = figure_jobs(folder, log_errors, view3d, subtitle, studies)
    return [path for job in jobs for path in draw(job)]
