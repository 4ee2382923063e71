"""The paper's figures from the CSVs in DIR/data (matplotlib), and sweep heatmaps."""

from __future__ import annotations

import io
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Mapping

import numpy as np
import pandas as pd
from matplotlib import colormaps
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Rectangle

from rmp.errors import UserError, check_interrupt
from rmp.output import files
from rmp.output.files import read_table

COLORS = {"euclidean": "red", "preconditioned": "blue", "hybrid": "green"}
LABELS = {"euclidean": "Euclidean", "preconditioned": "Precond.", "hybrid": "Hybrid"}
PANELS = (
    ("pos_err", r"Position error $\|p-p_d\|$"),
    ("vel_err", r"Velocity error $\|Rv-v_d\|$"),
    ("u_norm", r"Body torque $\|\tau\|$"),
    ("f", "Thrust $f$"),
)
UNITS = {  # the body is mass-normalised (Section IV-B): f is thrust per unit mass
    "pos_err": "[m]",
    "vel_err": "[m/s]",
    "u_norm": "[N m]",
    "f": "[m/s$^2$] (per unit mass)",
}
ERROR_PANELS = ("pos_err", "vel_err")


def subplots(nrows: int = 1, ncols: int = 1, *, squeeze: bool = True, width_ratios=None, **figure) -> tuple:
    """(figure, axes) as pyplot.subplots gives them, on a Figure of its own: rmp's figures never
    touch pyplot's global state (a notebook's current figure, a worker's memory)."""
    fig = Figure(**figure)
    return fig, fig.subplots(nrows, ncols, squeeze=squeeze, width_ratios=width_ratios)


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
    data: Path, stem: str, frames: Mapping[Path, pd.DataFrame] | None = None
) -> ExperimentData:
    """Read and check the CSVs of one experiment's figure, or take them from ``frames`` (a
    stage's outputs, by path) when given."""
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
    configs = {c: _config(data.parent, files.config_yaml(f"{experiment}_{c}"), frames) for c in runs}
    flown = {c: _gains_text(cfg) for c, cfg in configs.items() if cfg}
    torque = next((cfg.get("body", {}).get("torque_input") for cfg in configs.values() if cfg), None)
    return ExperimentData(
        stem,
        read(files.REFERENCE_BY_EXPERIMENT[experiment], ("q_ref_x", "q_ref_y")),
        runs,
        read(files.VECTOR_FIELD, files.VECTOR_FIELD_COLUMNS),
        read(files.WALLS, files.WALL_COLUMNS),
        flown,
        torque if torque in ("moment", "acceleration") else "moment",
    )


def _config(folder: Path, name: str, frames) -> dict:
    """A resolved config the folder holds (or the stage's outputs do), as plain data; {} if none
    or unreadable (the figure then names no gains)."""
    from rmp.config.compose import read_yaml

    try:
        if frames is not None:
            text = frames.get(Path(name))
            import yaml

            return yaml.safe_load(text) if isinstance(text, str) else {}
        return read_yaml(folder / name, "config") if (folder / name).is_file() else {}
    except (UserError, ValueError, TypeError):
        return {}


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


TORQUE_UNITS = {
    "moment": "[N m]",
    "acceleration": "[rad/s$^2$] (the torque input is an angular acceleration)",
}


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
    _trajectory_panel(axes[0], d, same, labels)
    units = UNITS | {"u_norm": TORQUE_UNITS[d.torque_input]}
    for i, (column, title) in enumerate(PANELS):
        axis = axes[1 + i]
        for c, (_, errors) in d.runs.items():
            ls = "--" if c in same else "-"
            axis.plot(errors.t, errors[column], color=COLORS[c], lw=1.2, ls=ls, label=labels[c])
            for t in switch_times(errors):
                axis.axvline(t, color=COLORS[c], lw=0.8, ls=":")
        axis.set_title(f"({'bcde'[i]}) {title}")
        axis.set_xlabel("t [s]")
        axis.set_ylabel(units[column], fontsize=8)
        if log_errors and column in ERROR_PANELS:
            axis.set_yscale("log")
        if i == 0:
            axis.legend(fontsize=8)
    exact = d.stem.startswith("exact")
    title = "Tracking an integral curve of X" if exact else "Tracking a curve that is not integral for X"
    gains = "; ".join(f"{LABELS[c]} {text}" for c, text in d.flown.items())
    lines = [title + (f": {subtitle}" if subtitle else "")]
    lines += [f"gains (k_R, k_q, k_v, k_Ω): {gains}"] if gains else []
    fig.suptitle("\n".join(lines), fontsize=11)
    return fig


def _trajectory_panel(ax, d: ExperimentData, same: dict, labels: dict) -> None:
    """Panel (a): the walls, the quiver of X, the desired curve, each law's flight and the start."""
    for w in d.walls.itertuples():
        ax.plot([w.x0, w.x1], [w.y0, w.y1], color="black", lw=2)
    q = d.quiver
    style = {"angles": "xy", "scale_units": "xy", "scale": 4.0, "width": 0.004}
    ax.quiver(q.x, q.y, q.u, q.v, color=(0.4, 0.4, 1.0, 0.6), **style)
    ax.plot(d.reference.q_ref_x, d.reference.q_ref_y, "k--", lw=2.5, label="Desired")
    for c, (traj, _) in d.runs.items():
        ax.plot(traj.q_x, traj.q_y, color=COLORS[c], lw=1.5, ls="--" if c in same else "-", label=labels[c])
    mark_ends(ax, d.reference, 7)
    starts = np.array([[traj.q_x.iloc[0], traj.q_y.iloc[0]] for traj, _ in d.runs.values()])
    if len(starts):
        ax.plot(*starts.T, "X", color="black", ms=8, ls="none", label="the body's start $q_0$")
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title("(a) Trajectory, xy projection")
    ax.legend(loc="upper right", fontsize=8)


AXIS_LABELS = {"kR": "$k_R$", "kq": "$k_q$", "kv": "$k_v$", "kOmega": r"$k_\Omega$", "lam": r"$\lambda$"}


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


PAIRS = [("gains.kR", "gains.kq"), ("gains.kv", "gains.kOmega"), ("controller.lam", "gains.kq")]


def sweep_axes(table: pd.DataFrame) -> list[str]:
    """The grid's axes that take more than one value (the columns between index and success)."""
    columns = list(table.columns)
    axes = columns[columns.index("index") + 1 : columns.index("success")]
    return [a for a in axes if table[a].nunique() > 1]


def sweep_pairs(axes: list[str]) -> list[tuple[str, str]]:
    """The heatmaps of a grid of three or more axes: the paper's pairs (k_R, k_q), (k_v, k_Ω)
    and (λ, k_q) where the grid has them, the other axes two by two in grid order (an odd
    one out with the first axis)."""
    pairs = [p for p in PAIRS if all(k in axes for k in p)]
    rest = [a for a in axes if not any(a in p for p in pairs)]
    pairs += list(zip(rest[::2], rest[1::2]))
    if len(rest) % 2:
        pairs.append((rest[-1], next(a for a in axes if a != rest[-1])))
    return pairs


def _label(axis: str) -> str:
    return AXIS_LABELS.get(axis.split(".")[-1], axis)


def sweep_figure(table: pd.DataFrame, name: str, paper: dict[str, float] | None = None) -> Figure:
    """The least objective over the sweep's other axes: against the one axis of a 1-D grid,
    as a heatmap over the two of a 2-D grid, as one heatmap per pair (:func:`sweep_pairs`)
    of a larger one; x: no success there, o: the selected point, ★: ``paper``'s point (the
    paper's gains) where it lies on the grid; on a λ axis, the successes per λ on top."""
    axes = sweep_axes(table)
    if not axes:
        raise UserError(f"{name}: the sweep has a single point; there is nothing to map")
    ok = table[table["success"]]
    chosen = ok.sort_values(["objective", "index"]).head(1)
    if len(axes) == 1:
        return _sweep_line(table, ok, chosen, axes[0], name)
    known = [p for p in PAIRS if set(p) == set(axes)]  # a 2-D grid of a known pair keeps its orientation
    pairs = (known or [(axes[0], axes[1])]) if len(axes) == 2 else sweep_pairs(axes)
    fig, grid = subplots(1, len(pairs), figsize=(5.5 * len(pairs), 4.8), layout="constrained", squeeze=False)
    for ax, (kx, ky) in zip(grid[0], pairs):
        xs, ys = np.sort(table[kx].unique()), np.sort(table[ky].unique())
        best = ok.groupby([ky, kx])["objective"].min().unstack().reindex(index=ys, columns=xs)
        values = best.to_numpy(dtype=float)
        image = ax.imshow(np.log10(values), origin="lower", cmap="viridis", aspect="auto")
        fig.colorbar(image, ax=ax, label="log10 least objective")
        none = np.argwhere(np.isnan(values))
        ax.plot(none[:, 1], none[:, 0], "x", color="red", ms=10, ls="none", label="none succeeds")
        if len(chosen):
            row = chosen.iloc[0]
            at = (list(xs).index(row[kx]), list(ys).index(row[ky]))
            ax.plot(*at, "o", mfc="none", mec="white", ms=18, mew=2, ls="none", label="selected")
        if paper and kx in paper and ky in paper and paper[kx] in xs and paper[ky] in ys:
            at = (list(xs).index(paper[kx]), list(ys).index(paper[ky]))
            ax.plot(*at, "*", color="orange", mec="black", ms=16, ls="none", label="the paper's gains")
        ax.set_xticks(range(len(xs)), [f"{v:g}" for v in xs])
        ax.set_yticks(range(len(ys)), [f"{v:g}" for v in ys])
        if kx == "controller.lam":  # the number of successful gain sets at each lambda, on top
            counts = ok.groupby(kx).size().reindex(xs, fill_value=0)
            top = ax.secondary_xaxis("top")
            top.set_xticks(range(len(xs)), [str(n) for n in counts], fontsize=7)
            top.set_xlabel("successful gain sets", fontsize=8)
        ax.set_xlabel(_label(kx))
        ax.set_ylabel(_label(ky))
        ax.legend(fontsize=7, loc="upper left", framealpha=0.6)
    fig.suptitle(f"{name}: least objective over the other axes")
    return fig


def _sweep_line(table: pd.DataFrame, ok: pd.DataFrame, chosen: pd.DataFrame, axis: str, name: str) -> Figure:
    """A 1-D grid: the least objective at each value of its axis; x where none succeeds."""
    fig, ax = subplots(figsize=(6.5, 4.2), layout="constrained")
    xs = np.sort(table[axis].unique())
    best = ok.groupby(axis)["objective"].min().reindex(xs)
    ax.plot(xs, best.to_numpy(), "o-", color="tab:blue", label="least objective")
    none = xs[best.isna().to_numpy()]
    ax.plot(
        none,
        np.full(len(none), 0.95),
        "x",
        color="red",
        ms=10,
        transform=ax.get_xaxis_transform(),
        label="none succeeds",
    )
    if len(chosen):
        ax.plot(
            chosen.iloc[0][axis],
            chosen.iloc[0]["objective"],
            "o",
            mfc="none",
            mec="black",
            ms=14,
            label="selected",
        )
    if best.notna().any():
        ax.set_yscale("log")
    ax.set_xlabel(_label(axis))
    ax.set_ylabel(r"$\|u\|^2_{L^2} + \frac{1}{4}\max\|u\|^2$")
    ax.legend(fontsize=8)
    fig.suptitle(f"{name}: the objective along {axis}")
    return fig


EXPERIMENT_STYLE = {"exact": ("black", "o", "integral curve of X"), "inexact": ("purple", "s", "other curve")}


def lambda_figure(curve: pd.DataFrame, joint_best: pd.DataFrame | None) -> Figure:
    """Tracking error and control effort against λ, one panel per experiment and measure, each
    with its own y-axis (so the λ effect shows): at fixed gains and, if run, at the best gains
    of the joint sweep (λ = 0 is the Euclidean law); x: fails the success test."""
    rows = [("fixed", e, part) for e, part in curve.groupby("experiment", sort=False)]
    if joint_best is not None:
        rows += [("joint", e, part) for e, part in joint_best.groupby("experiment", sort=False)]
    fig, axes = subplots(len(rows), 2, figsize=(10, 3.0 * len(rows)), layout="constrained", squeeze=False)
    measures = (
        ("pos_rms", r"RMS position error $\|e_q\|$ [m]"),
        ("effort_l2", r"$\|u\|^2_{L^2}$ [(f²+‖τ‖²)·s]"),
    )
    for (kind, e, part), row in zip(rows, axes):
        color, marker, name = EXPERIMENT_STYLE.get(e, ("gray", "x", e))
        part = part.sort_values("lam")
        where = "at the configured gains" if kind == "fixed" else "at the best gains of the joint sweep"
        for ax, (column, label) in zip(row, measures):
            ax.plot(part["lam"], pd.to_numeric(part[column], errors="coerce"), marker=marker, color=color)
            if kind == "fixed" and "success" in part.columns:
                failed = part[~part["success"].astype(bool)]
                ax.plot(
                    failed["lam"],
                    failed[column],
                    "x",
                    color="black",
                    ms=8,
                    ls="none",
                    label="fails the success test",
                )
                if len(failed):
                    ax.legend(fontsize=7)
            ax.set_xlabel(r"$\lambda$")
            ax.set_ylabel(label, fontsize=8)
            ax.set_title(f"{name}: {label.split(' [')[0]} {where}", fontsize=9)
    fig.suptitle(r"The $\lambda$ study: $\mu = \lambda X$")
    return fig


CATEGORY_COLOURS = {
    "both": "tab:green",
    "tracking": "tab:cyan",
    "effort": "tab:olive",
    "tie": "0.85",
    "trade-off": "tab:orange",
    "worse": "tab:purple",
    "failed": "black",
    "unresolved": "0.5",
}
CATEGORY_WORDS = {
    "both": "better in tracking and effort",
    "tracking": "better tracking, effort tied",
    "effort": "less effort, tracking tied",
    "tie": "tied on every measure",
    "trade-off": "trade-off (better and worse)",
    "worse": "worse",
    "failed": "a flight failed",
    "unresolved": "unresolved (ends otherwise at the finer rate)",
}


def lambda_map_figure(points: pd.DataFrame) -> Figure:
    """Where over (λ, gains) the preconditioner helps, per experiment: the share of gain sets in
    each category against λ, and the category of every gain set (rows, ordered by k_q, k_v, k_R,
    k_Ω) at every λ (columns)."""
    from matplotlib.colors import ListedColormap

    experiments = list(dict.fromkeys(points["experiment"]))
    names = list(CATEGORY_COLOURS)
    fig, axes = subplots(
        2, len(experiments), figsize=(5.5 * len(experiments), 9), layout="constrained", squeeze=False
    )
    for col, e in enumerate(experiments):
        part = points[points["experiment"] == e]
        lams = sorted(part["lam"].unique())
        counts = part.groupby("lam")["category"].value_counts().unstack(fill_value=0)
        counts = counts.reindex(index=lams, columns=names, fill_value=0)
        shares = counts.div(counts.sum(axis=1), axis=0)
        bottom = np.zeros(len(lams))
        for name in names:
            axes[0, col].bar(range(len(lams)), shares[name], bottom=bottom, color=CATEGORY_COLOURS[name])
            bottom = bottom + shares[name].to_numpy()
        axes[0, col].set_xticks(range(len(lams)), [f"{v:g}" for v in lams])
        axes[0, col].set_xlabel("λ")
        axes[0, col].set_ylabel("share of the gain sets")
        axes[0, col].set_title(f"{e}: the preconditioner at λ against λ = 0, same gains", fontsize=9)
        grid = part.pivot_table(
            index=["kq", "kv", "kR", "kOmega"], columns="lam", values="category", aggfunc="first"
        )
        codes = grid.apply(lambda c: c.map({n: i for i, n in enumerate(names)})).to_numpy(dtype=float)
        axes[1, col].imshow(
            codes,
            aspect="auto",
            interpolation="nearest",
            cmap=ListedColormap(list(CATEGORY_COLOURS.values())),
            vmin=-0.5,
            vmax=len(names) - 0.5,
        )
        axes[1, col].set_xticks(range(len(grid.columns)), [f"{v:g}" for v in grid.columns])
        axes[1, col].set_xlabel("λ")
        axes[1, col].set_ylabel(f"gain set ({len(grid)}, by k_q, k_v, k_R, k_Ω)")
        axes[1, col].set_yticks([])
    handles = [Rectangle((0, 0), 1, 1, color=CATEGORY_COLOURS[n]) for n in names]
    fig.legend(handles, [CATEGORY_WORDS[n] for n in names], loc="outside lower center", ncol=4, fontsize=8)
    fig.suptitle("Where the preconditioner helps: every measure, each with its band")
    return fig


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


def figure_jobs(
    folder: Path, log_errors: bool = False, view3d: bool = False, subtitle: str | None = None
) -> list[FigureJob]:
    """Every figure the CSVs under ``folder``/data and ``folder`` allow, into ``folder``/figures:
    the paper's figure per experiment (``subtitle`` says which gains; with ``log_errors`` also
    its error panels on a log scale, as {stem}_log; with ``view3d`` also in 3-D), the
    references of a reference folder, sweep heatmaps, the studies' figures. The runs' and
    sweeps' CSVs are read and checked here, before anything is drawn."""
    folder = Path(folder)
    data, figures = folder / "data", folder / files.FIGURES
    stems = experiment_stems(data)
    pattern = files.sweep_csv("*")
    sweeps = sorted(list(folder.glob(pattern)) + list((folder / files.SWEEPS).glob(f"*/{pattern}")))
    studies = [f for f in STUDY_FIGURES if (folder / f).is_file()]
    references = [n for n in files.REFERENCE_FILES.values() if (data / n).is_file()]
    if references and not ((data / files.VECTOR_FIELD).is_file() and (data / files.WALLS).is_file()):
        references = []
    if not stems and not sweeps and not studies and not references:
        raise UserError(
            f"{data} has no run CSVs (*_euclidean_trajectory.csv) or references, and {folder} no "
            f"sweep_*.csv or {', '.join(STUDY_FIGURES)}"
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
        quiver = read_table(data / files.VECTOR_FIELD, files.VECTOR_FIELD_COLUMNS)
        walls = read_table(data / files.WALLS, files.WALL_COLUMNS)
        jobs.append(FigureJob(reference_figure, (shown, quiver, walls), figures, "references"))
    for path in sweeps:
        table = read_table(path, ("index",), flags=("success",))
        if "success" not in table.columns:
            raise UserError(f"{path} has no column 'success'")
        jobs.append(FigureJob(sweep_figure, (table, path.stem, _paper_point(path.stem)), figures, path.stem))
    return jobs + [FigureJob(_study_figures, (name, folder), figures) for name in studies]


def draw(job: FigureJob) -> list[Path]:
    """Draw and save one job's figures; the files written."""
    made = job.make(*job.args)
    if job.stem is not None:
        return save(made, job.figures / job.stem)
    return [path for name, fig in made for path in save(fig, job.figures / name)]


def plot_folder(
    folder: Path, log_errors: bool = False, view3d: bool = False, subtitle: str | None = None
) -> list[Path]:
    """Draw every figure of :func:`figure_jobs`, one after the other; the files written."""
    return [path for job in figure_jobs(folder, log_errors, view3d, subtitle) for path in draw(job)]


def _study_figures(name: str, folder: Path) -> list[tuple[str, Figure]]:
    return STUDY_FIGURES[name](folder)


def _paper_point(name: str) -> dict[str, float] | None:
    """The paper's gains for a sweep named sweep_{experiment}_{law}, as grid axes."""
    from rmp.output.paper import PAPER_GAINS

    gains = PAPER_GAINS.get(tuple(name.removeprefix("sweep_").split("_", 1)))
    return None if gains is None else dict(zip(("gains.kR", "gains.kq", "gains.kv", "gains.kOmega"), gains))


def _lambda_from(folder: Path) -> Figure:
    joint = folder / files.LAMBDA_JOINT_BEST
    return lambda_figure(
        read_table(folder / files.LAMBDA_STUDY, ("lam", "pos_rms", "effort_l2")),
        read_table(joint, ("lam",)) if joint.is_file() else None,
    )


def diagnose_figure(table: pd.DataFrame, walls: pd.DataFrame | None, experiment: str, law: str) -> Figure:
    """The diagnostic of the preconditioned law's form ``law`` over the maze (damping added along
    the motion) and over time: spectral abscissae, added damping and stiffness, tracking errors."""
    fig = Figure(figsize=(12, 8.5), layout="constrained")
    grid = fig.add_gridspec(3, 2, width_ratios=(1, 1.6))
    ax = fig.add_subplot(grid[:, 0])
    if walls is not None:
        for w in walls.itertuples():
            ax.plot([w.x0, w.x1], [w.y0, w.y1], color="black", lw=2)
    column = f"{law}_damping_t"
    limit = max(float(np.abs(table[column]).max()), 1e-6)
    dots = ax.scatter(
        table["x"], table["y"], c=table[column], cmap="coolwarm_r", vmin=-limit, vmax=limit, s=6
    )
    fig.colorbar(dots, ax=ax, label="damping added along the motion [1/s] (blue: adds)", shrink=0.6)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title("(a) over the maze")
    t = table["t"]
    a1 = fig.add_subplot(grid[0, 1])
    forms = (("euclidean", "red", "Euclidean"), ("section5", "blue", "preconditioned, Section V's form"))
    for name, color, label in forms + (("full", "tab:cyan", "preconditioned, full form"),):
        a1.plot(t, table[f"{name}_abscissa"], color=color, lw=1.2, label=label)
    a1.set_ylabel("max Re(eig A) [1/s]")
    a1.set_title("(b) spectral abscissa of the 6x6 error matrix (below 0: decaying)")
    a1.legend(fontsize=8)
    a2 = fig.add_subplot(grid[1, 1], sharex=a1)
    for column, color, label in (
        ("section5_damping_t", "blue", "damping added, Section V's form [1/s]"),
        ("full_damping_t", "tab:cyan", "damping added, full form [1/s]"),
        ("full_stiffness_t", "purple", "stiffness added, full form [1/s²]"),
    ):
        a2.plot(t, table[column], color=color, lw=1.2, label=label)
    a2.axhline(0, color="gray", lw=0.8)
    a2.set_ylabel("[1/s], [1/s²]")
    a2.set_title("(c) what the preconditioner adds along the motion, t'ΔD t and t'ΔK t")
    a2.legend(fontsize=8)
    a3 = fig.add_subplot(grid[2, 1], sharex=a1)
    if "pos_err_euclidean" in table.columns:
        for name, color, label in (
            ("euclidean", "red", "Euclidean law"),
            ("preconditioned", "blue", "preconditioned law"),
        ):
            a3.plot(t, table[f"pos_err_{name}"], color=color, lw=1.2, label=label)
        a3.set_yscale("log")
    top = a3.get_ylim()[1] if a3.lines else 1
    a3.fill_between(
        t,
        0,
        top,
        where=table["helps"] == 1,
        color="blue",
        alpha=0.08,
        step="mid",
        label="the Remark says it helps",
    )
    a3.legend(fontsize=8)
    a3.set_ylabel("‖e_q‖ [m]")
    a3.set_title("(d) simulated position error, same gains; shaded: the preconditioner helps", fontsize=10)
    a3.set_xlabel("t [s]")
    fig.suptitle(f"Frozen-time diagnostic, {experiment} experiment")
    return fig


def _diagnose_from(folder: Path) -> list[tuple[str, Figure]]:
    walls = folder / files.DATA / files.WALLS
    summary = read_table(folder / files.DIAGNOSE_SUMMARY, ("share_of_time",))
    figures = []
    for experiment, law in summary.groupby("experiment", sort=False)["law"].first().items():
        table = read_table(
            folder / files.DATA / files.diagnose_csv(experiment), ("t", "x", "y", "helps", f"{law}_damping_t")
        )
        figures.append(
            (
                f"diagnose_{experiment}",
                diagnose_figure(
                    table, read_table(walls, files.WALL_COLUMNS) if walls.is_file() else None, experiment, law
                ),
            )
        )
    return figures


def own_gains_figure(table: pd.DataFrame) -> Figure:
    """The own-gains protocol, per experiment: the distribution (empirical CDF) of the RMS
    position error and of the effort over the Monte-Carlo samples, one curve per law and
    Omega_d method (autodiff dashed); failed runs end the curve early."""
    experiments = list(dict.fromkeys(table["experiment"]))
    fig, axes = subplots(
        len(experiments), 2, figsize=(10, 3.6 * len(experiments)), layout="constrained", squeeze=False
    )
    for e, row in zip(experiments, axes):
        for (c, o), part in table[table["experiment"] == e].groupby(["controller", "omega_d"], sort=False):
            n = len(part)
            method = r", autodiff $\Omega_d$" if o == "autodiff" else ""
            for ax, column in zip(row, ("pos_rms", "u2_l2")):
                values = np.sort(part.loc[part["status"] == "ok", column].to_numpy())
                ax.step(
                    values,
                    np.arange(1, len(values) + 1) / n,
                    where="post",
                    color=COLORS.get(c, "gray"),
                    linestyle="--" if o == "autodiff" else "-",
                    label=f"{LABELS.get(c, c)}{method} ({part['success'].mean():.0%} succeed)",
                )
        row[0].set_xlabel(r"RMS position error [m]")
        row[1].set_xlabel(r"$\|u\|^2_{L^2}$")
        for ax in row:
            ax.set_ylabel("share of samples")
            ax.set_title(f"{e}", fontsize=10)
            ax.legend(fontsize=8)
    fig.suptitle(
        "Robustness, each law at its own gains (mixes the gains and the preconditioner): start offsets, "
        "mass and inertia errors, a constant force, measurement noise",
        fontsize=10,
    )
    return fig


OUTCOME_COLOURS = {
    "better": "tab:green",
    "trade-off": "tab:olive",
    "tie": "lightgray",
    "worse": "tab:purple",
    "failed": "black",
    "unresolved": "tab:brown",
}


def robustness_figure(paired: pd.DataFrame, summary: pd.DataFrame) -> Figure:
    """The paired protocol, per experiment: the share of samples with each outcome per gain set
    and lambda; per sample the difference of the RMS position error and of the effort against
    the same draw at lambda = 0, with its band and verdict; each side's failure rate with its
    95 % interval."""
    from rmp.output.verdict import gains_text

    groups = list(dict.fromkeys(zip(summary["experiment"], summary["omega_d"])))
    fig, axes = subplots(len(groups), 4, figsize=(17, 3.8 * len(groups)), layout="constrained", squeeze=False)
    sets = list(dict.fromkeys(summary["gain_set"]))
    for (e, o), row in zip(groups, axes):
        part = summary[(summary["experiment"] == e) & (summary["omega_d"] == o)]
        labels = [f"{gains_text(g)}, λ = {lam:g}" for g, lam in zip(part["gain_set"], part["lam"])]
        left = np.zeros(len(part))
        for outcome, colour in OUTCOME_COLOURS.items():
            share = part[f"share_{outcome.replace('-', '_')}"].to_numpy()
            first = (e, o) == groups[0]
            row[0].barh(labels, share, left=left, color=colour, label=outcome if first else None)
            left += share
        row[0].set_xlabel("share of samples (outcome over every measure)")
        row[0].invert_yaxis()
        for ax, (measure, ylabel, scale) in zip(row[1:3], ROBUSTNESS_ROWS):
            lines = paired[
                (paired["experiment"] == e) & (paired["omega_d"] == o) & (paired["measure"] == measure)
            ]
            for k, g in enumerate(sets):
                mine = lines[lines["gain_set"] == g]
                jitter = (k - (len(sets) - 1) / 2) * 0.12 + 0.05 * np.sin(mine["sample"].to_numpy())
                x = mine["lam"].to_numpy() + jitter
                _ablation_points(ax, mine, SET_COLOURS[k % len(SET_COLOURS)], scale, x, 4)
            ax.axhline(0, color="black", lw=0.6)
            ax.set_xlabel("λ (each against the same draw at λ = 0)")
            ax.set_ylabel(ylabel + " (below 0: λ better)")
        for k, g in enumerate(sets):
            mine = part[part["gain_set"] == g]
            x = np.concatenate([[0.0], mine["lam"].to_numpy()]) + 0.1 * k
            rate = np.concatenate([mine["lambda_0_failed"].to_numpy()[:1], mine["lambda_failed"].to_numpy()])
            lo = np.concatenate(
                [mine["lambda_0_failed_lo"].to_numpy()[:1], mine["lambda_failed_lo"].to_numpy()]
            )
            hi = np.concatenate(
                [mine["lambda_0_failed_hi"].to_numpy()[:1], mine["lambda_failed_hi"].to_numpy()]
            )
            share = rate / mine["samples"].to_numpy()[0]
            colour = SET_COLOURS[k % len(SET_COLOURS)]
            row[3].errorbar(
                x, share, yerr=np.maximum([share - lo, hi - share], 0), fmt="o-", color=colour, capsize=3
            )
        row[3].set_ylim(-0.02, 1.02)
        row[3].set_xlabel("λ")
        row[3].set_ylabel("failed (collided, left, diverged)\nshare of samples, 95 % interval")
        for ax in row:
            ax.set_title(f"{e}, Ω_d by {o.replace('_', ' ')}", fontsize=10)
    _compare_legend(fig, sets, set(), "a side failed (collided, left the maze, diverged)", ncol=4)
    axes[0][0].legend(fontsize=7, loc="lower right", title="outcome", title_fontsize=7)
    fig.suptitle(
        "Robustness, paired: each perturbation draw flown at λ = 0 and at λ with the same gains "
        "(start offsets, mass and inertia errors, a constant force, measurement noise)",
        fontsize=10,
    )
    return fig


ROBUSTNESS_ROWS = (
    ("pos_rms", "ΔRMS position error [mm]", "mm"),
    ("u2_l2", r"Δ effort $\|u\|^2_{L^2}$ [% of λ = 0]", "percent"),
)


def _scaled(lines: pd.DataFrame, scale: str) -> tuple[np.ndarray, np.ndarray]:
    """The differences and their bands in mm, or in % of the baseline."""
    unit = 1000.0 if scale == "mm" else 100.0 / np.maximum(np.abs(lines["base"].to_numpy()), 1e-300)
    return lines["diff"].to_numpy() * unit, lines["band"].to_numpy() * unit


def _ablation_points(ax, lines: pd.DataFrame, colour, scale: str, x: np.ndarray, size: float) -> None:
    """Differences at ``x``: the bands as error bars, the verdicts as markers, a failed
    comparison as × at the top edge."""
    y, band = _scaled(lines, scale)
    verdicts = lines["verdict"].to_numpy()
    flown = verdicts != "failed"
    ax.errorbar(x[flown], y[flown], yerr=band[flown], fmt="none", ecolor=colour, capsize=size / 3, lw=0.7)
    for verdict, (marker, filled) in VERDICT_MARKERS.items():
        at = flown & (verdicts == verdict)
        ax.plot(x[at], y[at], marker, ls="none", ms=size, mec=colour, mfc=colour if filled else "white")
    if (~flown).any():
        top = np.full((~flown).sum(), 0.97)
        ax.plot(x[~flown], top, "x", ms=size + 2, mew=2, color=colour, transform=ax.get_xaxis_transform())


EFFORT_LINEAR = 10.0  # [%]: effort changes and bands within it are drawn on a linear axis, beyond it symlog
COMPARE_ROWS = (  # measure, y label, scale of the difference (mm, or % of the baseline)
    ("pos_rms", "ΔRMS position error [mm]", "mm"),
    ("pos_settled", "Δ settled position error [mm]", "mm"),
    ("u2_l2", r"Δ effort $\|u\|^2_{L^2}$ [% of λ = 0]", "percent"),
)
VERDICT_MARKERS = {
    "better": ("v", True),
    "tie": ("o", False),
    "worse": ("^", True),
    "unresolved": ("D", False),
}
VERDICT_LEGEND = {
    "better": "clearly better",
    "tie": "tied (within the band, the bar)",
    "worse": "clearly worse",
    "unresolved": "unresolved (ends otherwise at the finer rate)",
}
SET_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:purple", "tab:brown", "tab:olive")  # no red
TENSOR_WORDS = {"exact": "corrected Lemma", "as_printed": "Lemma as printed"}


def compare_figure(paired: pd.DataFrame) -> Figure:
    """The paired ablation against λ, whole flight: per experiment the change of the RMS and of
    the settled position error and of the effort, per gain set (colour) and tensor (line); the
    bar on each point is the band its verdict used, and the marker is the verdict (▼ better,
    ○ tied, ▲ worse, × failed at the top edge). Below zero the preconditioner is better."""
    whole = paired[paired["segment"] == "all"]
    experiments = list(dict.fromkeys(whole["experiment"]))
    fig, axes = subplots(
        len(COMPARE_ROWS),
        len(experiments),
        figsize=(max(5.8 * len(experiments), 9.0), 10.5),
        layout="constrained",
        squeeze=False,
    )
    sets = list(dict.fromkeys(whole["gain_set"]))
    for col, e in enumerate(experiments):
        for row, (measure, label, scale) in enumerate(COMPARE_ROWS):
            ax = axes[row, col]
            ax.axhline(0, color="black", lw=0.8)
            part = whole[(whole["experiment"] == e) & (whole["measure"] == measure)]
            for k, name in enumerate(sets):
                for tensor, lines in part[part["gain_set"] == name].groupby("tensor", sort=False):
                    spread = 1.04 ** (k - (len(sets) - 1) / 2)  # the gain sets side by side
                    _ablation_line(
                        ax, lines.sort_values("lam"), SET_COLOURS[k % len(SET_COLOURS)], tensor, scale, spread
                    )
            ax.set_xscale("log")
            if scale == "percent" and np.abs(ax.dataLim.intervaly).max() > EFFORT_LINEAR:
                ax.set_yscale("symlog", linthresh=EFFORT_LINEAR)  # changes from 1 % to thousands of %
            lams = sorted(part["lam"].unique())
            ax.set_xticks(lams, [f"{v:g}" for v in lams])
            ax.minorticks_off()
            ax.set_xlabel("λ")
            ax.set_ylabel(label)
            ax.set_title(f"{e}: preconditioned − λ = 0, same gains (below 0: better)", fontsize=9)
    _compare_legend(fig, sets, set(whole["tensor"]))
    fig.suptitle("Paired ablation: what the preconditioner changes at equal gains")
    return fig


TENSOR_STYLES = {"exact": "-", "as_printed": "--"}


def _ablation_line(ax, lines: pd.DataFrame, colour, tensor: str, scale: str, spread: float) -> None:
    """One gain set's and tensor's differences against λ: the line, then :func:`_ablation_points`."""
    x = lines["lam"].to_numpy() * spread
    y, _ = _scaled(lines, scale)
    flown = lines["verdict"].to_numpy() != "failed"
    ax.plot(x[flown], y[flown], TENSOR_STYLES.get(tensor, ":"), color=colour, lw=1)
    _ablation_points(ax, lines, colour, scale, x, 6)


def _compare_legend(
    fig: Figure,
    sets: list[str],
    tensors: set[str],
    failed: str = "a flight failed (collided, left the maze, diverged)",
    ncol: int = 2,
) -> None:
    """The gain sets' colours, the tensors' line styles, the verdicts' markers."""
    from rmp.output.verdict import gains_text

    handles = [Line2D([], [], color=SET_COLOURS[k % len(SET_COLOURS)], lw=2) for k in range(len(sets))]
    labels = [gains_text(name) for name in sets]
    for tensor, style in TENSOR_STYLES.items():
        if tensor in tensors:
            handles.append(Line2D([], [], color="gray", ls=style))
            labels.append(TENSOR_WORDS[tensor])
    for verdict, (marker, filled) in VERDICT_MARKERS.items():
        handles.append(
            Line2D([], [], marker=marker, ls="none", mec="gray", mfc="gray" if filled else "white")
        )
        labels.append(VERDICT_LEGEND[verdict])
    handles.append(Line2D([], [], marker="x", ls="none", color="gray", mew=2))
    labels.append(failed)
    fig.legend(handles, labels, loc="outside lower center", ncol=ncol, fontsize=8)


def tune_figure(path: pd.DataFrame) -> Figure:
    """rmp tune: the objective at each iterate, smooth (what L-BFGS-B minimises) and strict (the
    sweep's), beside the start's; x: the effort of an iterate that fails the strict test (it
    has no strict objective)."""
    fig, ax = subplots(figsize=(7, 4), layout="constrained")
    ax.plot(path["iteration"], path["smooth_objective"], "o-", color="gray", ms=3, label="smooth objective")
    ax.plot(path["iteration"], path["objective"], "o-", color="blue", ms=4, label="strict objective")
    failed = path[~path["success"].astype(bool)]
    if len(failed):
        effort = failed["effort_l2"] + failed["effort_peak_quarter"]
        ax.plot(
            failed["iteration"],
            effort,
            "x",
            color="red",
            ms=9,
            mew=2,
            label="fails the strict test (its effort)",
        )
    start = path["objective"].iloc[0]
    if np.isfinite(start):
        ax.axhline(start, color="black", ls="--", lw=1, label="start")
    ax.set_xlabel("L-BFGS-B iteration")
    ax.set_ylabel(r"$\|u\|^2_{L^2} + \frac{1}{4}\max\|u\|^2$")
    ax.legend(fontsize=8)
    fig.suptitle("rmp tune: the objective along the optimiser's path")
    return fig


VERDICT_COLOURS = {"better": "tab:green", "tie": "0.8", "worse": "tab:purple", "failed": "black"}
MEASURE_WORDS = {
    "pos_rms": "RMS position",
    "vel_rms": "RMS velocity",
    "pos_settled": "settled position",
    "u2_l2": "effort",
    "u2_peak": "peak effort",
    "success": "success test",
}


def sensitivity_figure(summary: pd.DataFrame, drivers: pd.DataFrame) -> Figure:
    """rmp study sensitivity: per claim (experiment, gain set, λ, measure) the shares of the
    design's samples in which the preconditioner is clearly better, tied, clearly worse or
    failed; beside it Spearman's ρ of each parameter with the claim's difference, * where
    Holm's corrected p < 0.05, blank where the pair is null by construction or untestable."""
    keys = ["experiment", "gain_set", "lam", "measure"]
    claims = summary[keys].drop_duplicates()
    labels = [
        f"{e} · {g} · λ={lam:g} · {MEASURE_WORDS.get(m, m)}"
        for e, g, lam, m in claims.itertuples(index=False)
    ]
    parameters = list(dict.fromkeys(drivers["parameter"])) if len(drivers) else []
    height = 1.2 + 0.22 * len(claims)
    fig, (left, right) = subplots(
        1, 2, figsize=(8 + 0.6 * max(len(parameters), 1), height), layout="constrained", width_ratios=(1.1, 1)
    )
    y = np.arange(len(claims))[::-1]
    start = np.zeros(len(claims))
    for verdict, colour in VERDICT_COLOURS.items():
        share = summary[f"share_{verdict}"].to_numpy()
        left.barh(y, share, left=start, color=colour, label=verdict, height=0.8)
        start = start + share
    left.set_yticks(y, labels, fontsize=7)
    left.set_xlim(0, 1)
    left.set_xlabel("share of the design's samples")
    left.set_title("the preconditioner against λ = 0, per claim", fontsize=9)
    left.legend(fontsize=7, ncol=4, loc="lower center", bbox_to_anchor=(0.5, 1.02))
    grid = np.full((len(claims), max(len(parameters), 1)), np.nan)
    marks = np.zeros_like(grid, dtype=bool)
    index = {tuple(k): i for i, k in enumerate(claims.itertuples(index=False))}
    for r in drivers.itertuples():
        i, j = index[(r.experiment, r.gain_set, r.lam, r.measure)], parameters.index(r.parameter)
        grid[i, j], marks[i, j] = r.spearman, r.p_holm < 0.05
    image = right.imshow(grid, cmap="coolwarm", vmin=-1, vmax=1, aspect="auto")
    for i, j in zip(*np.nonzero(marks)):
        right.text(j, i, "*", ha="center", va="center", fontsize=12, weight="bold")
    right.set_yticks([])
    right.set_xticks(range(len(parameters)), parameters, rotation=60, ha="right", fontsize=7)
    fig.colorbar(image, ax=right, label="Spearman ρ with the difference", shrink=0.5)
    right.set_title("drivers (* Holm-corrected p < 0.05; blank: null by construction)", fontsize=9)
    fig.suptitle("The paired ablation under the paper's unreported parameters")
    return fig


def geodesics_figure(
    paths: pd.DataFrame, curves: pd.DataFrame, summary: pd.DataFrame, walls: pd.DataFrame
) -> Figure:
    """rmp study geodesics: (a) from the first start, the geodesics at the smallest, a middle and
    the largest lambda, along X and at the largest angle, over the maze and the integral curve
    of X; (b) their distance to that curve along the arc length (along X); (c) the median final
    distance and (d) the share ending against X, per angle, against lambda."""
    fig, axes = subplots(2, 2, figsize=(11, 9), layout="constrained")
    (a, b), (c, d) = axes
    lams = sorted(summary["lam"].unique())
    shown = sorted({lams[0], lams[len(lams) // 2], lams[-1]})
    angles = sorted(summary["angle_deg"].unique())
    colour = dict(zip(shown, colormaps["viridis"](np.linspace(0.0, 0.85, len(shown)))))
    first = paths[paths["start"] == paths["start"].min()]
    for w in walls.itertuples():
        a.plot([w.x0, w.x1], [w.y0, w.y1], color="black", lw=2)
    curve = curves[curves["start"] == paths["start"].min()]
    a.plot(curve.x, curve.y, color="gray", lw=3, alpha=0.5, label="integral curve of X through the start")
    for lam in shown:
        for angle, style in ((angles[0], "-"), (angles[-1], "--")):
            part = first[(first["lam"] == lam) & (first["angle_deg"] == angle)]
            a.plot(part.x, part.y, style, color=colour[lam], label=f"λ = {lam:g}, {angle:g}° to X")
    a.plot(first.x.iloc[0], first.y.iloc[0], "ko", label="start")
    a.set_aspect("equal")
    a.set_xlabel("x [m]")
    a.set_ylabel("y [m]")
    a.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    a.set_title("(a) geodesics from the first start (xy projection)", fontsize=10)
    for lam in lams:
        part = first[(first["lam"] == lam) & (first["angle_deg"] == angles[0]) & (first["s"] > 0)]
        b.plot(part.s, part.distance, label=f"λ = {lam:g}")
    b.set_yscale("log")
    b.set_xlabel("Euclidean arc length s [m]")
    b.set_ylabel("distance to the integral curve [m]")
    b.set_title(f"(b) from the first start, {angles[0]:g}° to X (s > 0)", fontsize=10)
    b.legend(fontsize=7)
    for angle in angles:
        part = summary[summary["angle_deg"] == angle]
        c.plot(part["lam"], part["dist_final_median"], "o-", label=f"{angle:g}° to X")
        d.plot(part["lam"], 100 * part["share_against_X"], "o-", label=f"{angle:g}° to X")
    for ax in (c, d):
        ax.set_xscale("symlog", linthresh=1.0)
        ax.set_xlabel("λ (symmetric log scale)")
        ax.legend(fontsize=7)
    c.set_yscale("log")
    c.set_ylabel("median final distance [m]")
    c.set_title("(c) distance to the integral curve at the end, median over the starts", fontsize=10)
    d.set_ylabel("ending against X [% of starts]")
    d.set_ylim(-5, 105)
    d.set_title("(d) geodesics whose final velocity points against X", fontsize=10)
    fig.suptitle(
        "Where g_λ-geodesics go as λ grows (unit Euclidean start speed; the remark after eq. g-lambda)"
    )
    return fig


def stability_figure(table: pd.DataFrame) -> Figure:
    """rmp study stability, a panel per experiment and gain set: the finite-time exponent of the
    tracking error per window at lambda = 0 (the Euclidean law, red) and each lambda (blues),
    the frozen-time diagnostic's abscissa for the same flights (dashed), the slow root of
    s^2 + k_v s + k_q (dotted) and the windows with saturated samples (grey)."""
    experiments = list(dict.fromkeys(table["experiment"]))
    sets = list(dict.fromkeys(table["gain_set"]))
    fig, axes = subplots(
        len(experiments),
        len(sets),
        figsize=(6 * len(sets), 3.8 * len(experiments)),
        squeeze=False,
        layout="constrained",
    )
    lams = sorted(table["lam"].unique())
    blues = dict(zip(lams[1:], colormaps["Blues"](np.linspace(0.45, 0.95, max(1, len(lams) - 1)))))
    for row, e in zip(axes, experiments):
        for ax, g in zip(row, sets):
            part = table[(table["experiment"] == e) & (table["gain_set"] == g)]
            for lam, run in part.groupby("lam", sort=True):
                mid = 0.5 * (run["t_start"] + run["t_end"])
                colour = COLORS["euclidean"] if lam == 0 else blues[lam]
                name = "λ = 0 (Euclidean law)" if lam == 0 else f"λ = {lam:g}"
                z = 3 if lam == 0 else 2  # the Euclidean law on top: where the lines coincide, it shows
                ax.plot(
                    mid, run["ftle_tracking"], "o-", ms=3, color=colour, zorder=z, label=f"{name}: flight"
                )
                ax.plot(mid, run["frozen_abscissa"], "--", lw=1, color=colour, label=f"{name}: frozen-time")
                for w in run[run["saturated"] > 0].itertuples():
                    ax.axvspan(w.t_start, w.t_end, color="0.85", zorder=0)
            ax.axhline(
                part["slow_root"].iloc[0], color="black", ls=":", label="slow root of s² + k_v s + k_q"
            )
            ax.axhline(
                part["attitude_root"].iloc[0], color="green", ls=":", label="slow root of J s² + k_Ω s + k_R"
            )
            ax.axhline(0.0, color="0.5", lw=0.5)
            ax.set_title(f"{e}, {g} gains", fontsize=10)
            ax.set_ylabel("exponent of ‖∂(e_q, e_v)/∂x₀‖ [1/s]")
            ax.set_xlabel("window centre t [s]")
    axes[0][-1].legend(fontsize=7, loc="upper right")
    fig.suptitle(
        "Finite-time exponents along the flight (below 0: perturbations of the start shrink); "
        "grey: windows with saturated thrust or torque",
        fontsize=10,
    )
    return fig


def peer_figure(traces: pd.DataFrame) -> Figure:
    """rmp study peer, a panel per experiment: the position error of rmp's Euclidean law and of
    rotorpy's SE3Control (matched gains, its gains) on rotorpy's vehicle, log scale."""
    experiments = list(dict.fromkeys(traces["experiment"]))
    fig, axes = subplots(
        1, len(experiments), figsize=(6 * len(experiments), 3.8), squeeze=False, layout="constrained"
    )
    styles = {"rmp euclidean": (COLORS["euclidean"], "-"), "SE3Control, matched gains": ("black", "--")}
    for ax, e in zip(axes[0], experiments):
        for name, run in traces[traces["experiment"] == e].groupby("controller", sort=False):
            colour, line = styles.get(name, ("0.5", ":"))
            ax.semilogy(run["t"], np.maximum(run["pos_err"], 1e-6), line, color=colour, label=name)
        ax.set_title(e, fontsize=10)
        ax.set_xlabel("t [s]")
        ax.set_ylabel("‖e_q‖ [m]")
    axes[0][-1].legend(fontsize=8)
    fig.suptitle("Lee et al.'s law on rotorpy's vehicle: rmp's and rotorpy's SE3Control", fontsize=10)
    return fig


def _geodesics_from(folder: Path) -> list[tuple[str, Figure]]:
    walls = read_table(folder / files.DATA / files.WALLS, files.WALL_COLUMNS)
    paths = read_table(
        folder / files.GEODESIC_PATHS, ("start", "angle_deg", "lam", "s", "x", "y", "distance")
    )
    curves = read_table(folder / files.GEODESIC_CURVES, ("start", "x", "y"))
    summary = read_table(folder / files.GEODESICS_SUMMARY, ("angle_deg", "lam", "dist_final_median"))
    return [("geodesics", geodesics_figure(paths, curves, summary, walls))]


def _robustness_from(folder: Path) -> Figure:
    """The paired protocol's figure when the folder has its tables, else the own-gains one."""
    paired = folder / files.ROBUSTNESS_FILES["paired"]
    if paired.is_file():
        return robustness_figure(
            read_table(paired, ("lam", "diff", "band")),
            read_table(folder / files.ROBUSTNESS_SUMMARY, ("lam", "lambda_failed", "lambda_0_failed")),
        )
    return own_gains_figure(read_table(folder / files.ROBUSTNESS, ("pos_rms", "u2_l2")))


STUDY_FIGURES = {
    files.SENSITIVITY_SUMMARY: lambda folder: [
        (
            "sensitivity",
            sensitivity_figure(
                read_table(folder / files.SENSITIVITY_SUMMARY, ("lam", "share_better", "share_failed")),
                read_table(folder / files.SENSITIVITY_DRIVERS),
            ),
        )
    ],
    files.TUNE_PATH: lambda folder: [
        (
            "tune",
            tune_figure(read_table(folder / files.TUNE_PATH, ("iteration", "smooth_objective", "effort_l2"))),
        )
    ],
    files.ROBUSTNESS: lambda folder: [("robustness", _robustness_from(folder))],
    files.LAMBDA_STUDY: lambda folder: [("lambda_study", _lambda_from(folder))],
    files.LAMBDA_MAP_POINTS: lambda folder: [
        ("lambda_map", lambda_map_figure(read_table(folder / files.LAMBDA_MAP_POINTS, ("lam", "kq", "kv"))))
    ],
    files.DIAGNOSE_SUMMARY: _diagnose_from,
    files.GEODESICS_SUMMARY: _geodesics_from,
    files.PEER_TRACES: lambda folder: [
        ("peer", peer_figure(read_table(folder / files.PEER_TRACES, ("t", "pos_err"))))
    ],
    files.STABILITY: lambda folder: [
        (
            "stability",
            stability_figure(
                read_table(folder / files.STABILITY, ("lam", "t_start", "ftle_tracking", "frozen_abscissa"))
            ),
        )
    ],
    files.COMPARE_FILES["paired"]: lambda folder: [
        (
            "compare_lambda",
            compare_figure(read_table(folder / files.COMPARE_FILES["paired"], ("lam", "diff", "band"))),
        )
    ],
}
