"""The paper's figures from the CSVs in DIR/data (matplotlib), and sweep heatmaps."""

from __future__ import annotations

import io
import re
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402

from rmp.errors import UserError, one_line  # noqa: E402
from rmp.output import files  # noqa: E402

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
    "u_norm": "[N m] (rad/s$^2$ if body.torque_input=acceleration)",
    "f": "[m/s$^2$] (per unit mass)",
}
ERROR_PANELS = ("pos_err", "vel_err")


def read_table(path: Path, columns) -> pd.DataFrame:
    """The CSV at ``path`` with at least ``columns``, all finite; else a UserError naming them."""
    if not path.is_file():
        raise UserError(f"missing {path}")
    try:
        frame = pd.read_csv(path)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise UserError(f"{path} is not a CSV table: {one_line(exc)}") from None
    for column in columns:
        if column not in frame.columns:
            raise UserError(
                f"{path} has no column '{column}' (columns: {', '.join(map(str, frame.columns))})"
            )
        values = pd.to_numeric(frame[column], errors="coerce")
        if values.isna().any() or not np.isfinite(values).all() or len(values) == 0:
            raise UserError(f"{path}: column '{column}' must hold finite numbers")
    return frame


@dataclass(frozen=True)
class ExperimentData:
    """What one figure draws: the reference, the runs of every law the folder holds, the
    quiver and the walls."""

    stem: str
    reference: pd.DataFrame
    runs: dict[str, tuple[pd.DataFrame, pd.DataFrame]]
    quiver: pd.DataFrame
    walls: pd.DataFrame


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
    return ExperimentData(
        stem,
        read(files.REFERENCE_BY_EXPERIMENT[experiment], ("q_ref_x", "q_ref_y")),
        runs,
        read(files.VECTOR_FIELD, files.VECTOR_FIELD_COLUMNS),
        read(files.WALLS, files.WALL_COLUMNS),
    )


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


def paper_figure(d: ExperimentData, log_errors: bool = False) -> plt.Figure:
    """Figures 1-2 of the paper: (a) xy projection, (b)-(e) errors and inputs against time, for
    every law the folder holds (the hybrid law's switches dotted); ``log_errors``: the error
    panels on a log scale, where the convergence tail shows."""
    fig = plt.figure(figsize=(11, 8.5), constrained_layout=True)
    grid = fig.add_gridspec(2, 3, width_ratios=(1.15, 1, 1))
    ax = fig.add_subplot(grid[:, 0])
    for w in d.walls.itertuples():
        ax.plot([w.x0, w.x1], [w.y0, w.y1], color="black", lw=2)
    ax.quiver(
        d.quiver.x,
        d.quiver.y,
        d.quiver.u,
        d.quiver.v,
        color=(0.4, 0.4, 1.0, 0.6),
        angles="xy",
        scale_units="xy",
        scale=4.0,
        width=0.004,
    )
    ax.plot(d.reference.q_ref_x, d.reference.q_ref_y, "k--", lw=2.5, label="Desired")
    for c, (traj, _) in d.runs.items():
        ax.plot(traj.q_x, traj.q_y, color=COLORS[c], lw=1.5, label=LABELS[c])
    mark_ends(ax, d.reference, 7)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title("(a) Trajectory, xy projection")
    ax.legend(loc="upper right", fontsize=8)
    for i, (column, title) in enumerate(PANELS):
        axis = fig.add_subplot(grid[i // 2, 1 + i % 2])
        for c, (_, errors) in d.runs.items():
            axis.plot(errors.t, errors[column], color=COLORS[c], lw=1.2, label=LABELS[c])
            for t in switch_times(errors):
                axis.axvline(t, color=COLORS[c], lw=0.8, ls=":")
        axis.set_title(f"({'bcde'[i]}) {title}")
        axis.set_xlabel("t [s]")
        axis.set_ylabel(UNITS[column], fontsize=8)
        if log_errors and column in ERROR_PANELS:
            axis.set_yscale("log")
        if i == 0:
            axis.legend(fontsize=8)
    exact = d.stem.startswith("exact")
    title = "Tracking an integral curve of X" if exact else "Tracking a curve that is not integral for X"
    fig.suptitle(f"{title} ({d.stem})")
    return fig


AXIS_LABELS = {"kR": "$k_R$", "kq": "$k_q$", "kv": "$k_v$", "kOmega": r"$k_\Omega$", "lam": r"$\lambda$"}


def view3d_figure(d: ExperimentData) -> plt.Figure:
    """The flights in 3-D: the reference and every law's p(t), over the maze's walls drawn on
    the floor of the figure (the lowest height flown)."""
    lacking = [c for c, (traj, _) in d.runs.items() if "q_z" not in traj] + (
        ["reference"] if "q_ref_z" not in d.reference else []
    )
    if lacking:
        raise UserError(f"--3d needs heights (q_z, q_ref_z); the CSVs of {', '.join(lacking)} have none")
    fig = plt.figure(figsize=(7, 6), constrained_layout=True)
    ax = fig.add_subplot(projection="3d")
    heights = [d.reference.q_ref_z] + [traj.q_z for traj, _ in d.runs.values()]
    floor = float(min(h.min() for h in heights))
    for w in d.walls.itertuples():
        ax.plot([w.x0, w.x1], [w.y0, w.y1], [floor, floor], color="black", lw=1.5)
    ref = d.reference
    ax.plot(ref.q_ref_x, ref.q_ref_y, ref.q_ref_z, "k--", lw=2, label="Desired")
    for c, (traj, _) in d.runs.items():
        ax.plot(traj.q_x, traj.q_y, traj.q_z, color=COLORS[c], lw=1.5, label=LABELS[c])
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.legend(fontsize=8)
    ax.set_title(f"{d.stem}: the flights in 3-D (walls on the floor)")
    return fig


def sweep_figure(table: pd.DataFrame, name: str) -> plt.Figure:
    """Heatmaps of the least objective over (k_R, k_q), (k_v, k_Omega) and, for a sweep with
    a lambda axis, (lambda, k_q) with the successes per lambda; x: no success."""
    pairs = [("gains.kR", "gains.kq"), ("gains.kv", "gains.kOmega"), ("controller.lam", "gains.kq")]
    pairs = [p for p in pairs if all(k in table.columns for k in p)]
    pairs = [p for p in pairs if p[0] != "controller.lam" or table[p[0]].nunique() > 1]
    fig, axes = plt.subplots(
        1, max(len(pairs), 1), figsize=(5.5 * max(len(pairs), 1), 4.5), constrained_layout=True, squeeze=False
    )
    ok = table[table["success"]]
    chosen = ok.sort_values(["objective", "index"]).head(1)
    for ax, (kx, ky) in zip(axes[0], pairs):
        xs, ys = np.sort(table[kx].unique()), np.sort(table[ky].unique())
        best = ok.groupby([ky, kx])["objective"].min().unstack().reindex(index=ys, columns=xs)
        image = ax.imshow(np.log10(best.to_numpy()), origin="lower", cmap="viridis", aspect="auto")
        fig.colorbar(image, ax=ax, label="log10 least objective")
        for iy, y in enumerate(ys):
            for ix, x in enumerate(xs):
                if np.isnan(best.iloc[iy, ix]):
                    ax.plot(ix, iy, "x", color="red", ms=10)
        if len(chosen):
            row = chosen.iloc[0]
            ax.plot(
                list(xs).index(row[kx]), list(ys).index(row[ky]), "o", mfc="none", mec="white", ms=18, mew=2
            )
        ticks = [f"{v:g}" for v in xs]
        if kx == "controller.lam":  # with the number of successful gain sets at each lambda
            counts = ok.groupby(kx).size().reindex(xs, fill_value=0)
            ticks = [f"{t}\n{n} ok" for t, n in zip(ticks, counts)]
        ax.set_xticks(range(len(xs)), ticks)
        ax.set_yticks(range(len(ys)), [f"{v:g}" for v in ys])
        ax.set_xlabel(AXIS_LABELS.get(kx.split(".")[-1], kx))
        ax.set_ylabel(AXIS_LABELS.get(ky.split(".")[-1], ky))
    fig.suptitle(f"{name}: least objective over the other gains (x: none succeeds, o: selected)")
    return fig


EXPERIMENT_STYLE = {"exact": ("black", "o", "integral curve of X"), "inexact": ("purple", "s", "other curve")}


def lambda_figure(curve: pd.DataFrame, joint_best: pd.DataFrame | None) -> plt.Figure:
    """Tracking error and control effort against lambda: at fixed gains and, if run, at the
    best gains of the joint sweep (lambda = 0 is the Euclidean law)."""
    rows = [("fixed", curve)] + ([("joint", joint_best)] if joint_best is not None else [])
    fig, axes = plt.subplots(
        len(rows), 2, figsize=(10, 3.8 * len(rows)), constrained_layout=True, squeeze=False
    )
    for (kind, table), row in zip(rows, axes):
        for e, part in table.groupby("experiment", sort=False):
            color, marker, label = EXPERIMENT_STYLE.get(e, ("gray", "x", e))
            part = part.sort_values("lam")
            for ax, column in zip(row, ("pos_rms", "effort_l2")):
                ax.plot(
                    part["lam"],
                    pd.to_numeric(part[column], errors="coerce"),
                    marker=marker,
                    color=color,
                    label=label,
                )
                if kind == "fixed" and "success" in part.columns:
                    failed = part[~part["success"].astype(bool)]
                    ax.plot(failed["lam"], failed[column], "x", color="red", ms=8)
        what = (
            "at the configured gains (x: fails the success test)"
            if kind == "fixed"
            else "at the best gains of the joint sweep"
        )
        row[0].set_ylabel(r"RMS position error $\|e_q\|$ [m]")
        row[1].set_ylabel(r"$\|u\|^2_{L^2}$")
        for ax in row:
            ax.set_xlabel(r"$\lambda$")
            ax.set_title(what, fontsize=9)
            ax.legend(fontsize=8)
    fig.suptitle(r"The $\lambda$ study: $\mu = \lambda X$")
    return fig


def save(fig: plt.Figure, stem: Path) -> list[Path]:
    """Write ``stem``.png (150 dpi) and ``stem``.pdf, atomically."""
    from rmp.output.files import write_bytes

    paths = []
    for ext, kwargs in ((".png", {"dpi": 150}), (".pdf", {"metadata": {"CreationDate": None}})):
        buffer = io.BytesIO()
        fig.savefig(buffer, format=ext[1:], **kwargs)
        paths.append(write_bytes(stem.with_suffix(ext), buffer.getvalue()))
    plt.close(fig)
    return paths


def plot_folder(folder: Path, log_errors: bool = False, view3d: bool = False) -> list[Path]:
    """Every figure the CSVs under ``folder``/data and ``folder`` allow, into ``folder``/figures
    (the run figures' error panels on a log scale when ``log_errors``; each experiment's
    flights in 3-D too when ``view3d``)."""
    folder = Path(folder)
    data = folder / "data"
    stems = experiment_stems(data)
    pattern = files.sweep_csv("*")
    sweeps = sorted(list(folder.glob(pattern)) + list((folder / files.SWEEPS).glob(f"*/{pattern}")))
    studies = [f for f in STUDY_FIGURES if (folder / f).is_file()]
    if not stems and not sweeps and not studies:
        raise UserError(
            f"{data} has no run CSVs (*_euclidean_trajectory.csv) and {folder} no sweep_*.csv "
            f"or {', '.join(STUDY_FIGURES)}"
        )
    if (folder / files.FIGURES).exists() and not (folder / files.FIGURES).is_dir():
        raise UserError(f"{folder / files.FIGURES} exists and is not a folder: nowhere to draw")
    loaded = [load_experiment(data, stem) for stem in stems]
    tables = [(p.stem, read_table(p, ("objective", "index"))) for p in sweeps]
    written = []
    for d in loaded:
        written += save(paper_figure(d, log_errors), folder / "figures" / d.stem)
        if view3d:
            written += save(view3d_figure(d), folder / "figures" / f"{d.stem}_3d")
    for name, table in tables:
        if "success" not in table.columns:
            raise UserError(f"{folder / name}.csv has no column 'success'")
        written += save(sweep_figure(table, name), folder / "figures" / name)
    for name in studies:
        for stem, fig in STUDY_FIGURES[name](folder):
            written += save(fig, folder / "figures" / stem)
    return written


def _lambda_from(folder: Path) -> plt.Figure:
    joint = folder / files.LAMBDA_JOINT_BEST
    return lambda_figure(
        read_table(folder / files.LAMBDA_STUDY, ("lam", "pos_rms", "effort_l2")),
        pd.read_csv(joint) if joint.is_file() else None,
    )


def diagnose_figure(table: pd.DataFrame, walls: pd.DataFrame | None, experiment: str, law: str) -> plt.Figure:
    """The diagnostic of the preconditioned law's form ``law`` over the maze (damping added along
    the motion) and over time: spectral abscissae, added damping and stiffness, tracking errors."""
    fig = plt.figure(figsize=(12, 8.5), constrained_layout=True)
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
    ax.set_title("(a) over the maze")
    t = table["t"]
    a1 = fig.add_subplot(grid[0, 1])
    for name, color in (("euclidean", "red"), ("section5", "blue"), ("full", "tab:cyan")):
        a1.plot(t, table[f"{name}_abscissa"], color=color, lw=1.2, label=name)
    a1.set_ylabel("max Re(eig A) [1/s]")
    a1.set_title("(b) spectral abscissa of the 6x6 error matrix")
    a1.legend(fontsize=8)
    a2 = fig.add_subplot(grid[1, 1], sharex=a1)
    for column, color, label in (
        ("section5_damping_t", "blue", "damping, section5"),
        ("full_damping_t", "tab:cyan", "damping, full"),
        ("full_stiffness_t", "purple", "stiffness, full"),
    ):
        a2.plot(t, table[column], color=color, lw=1.2, label=label)
    a2.axhline(0, color="gray", lw=0.8)
    a2.set_title("(c) added along the motion, t' dK t and t' dD t")
    a2.legend(fontsize=8)
    a3 = fig.add_subplot(grid[2, 1], sharex=a1)
    if "pos_err_euclidean" in table.columns:
        for name, color in (("euclidean", "red"), ("preconditioned", "blue")):
            a3.plot(t, table[f"pos_err_{name}"], color=color, lw=1.2, label=name)
        a3.set_yscale("log")
        a3.legend(fontsize=8)
    top = a3.get_ylim()[1] if a3.lines else 1
    a3.fill_between(t, 0, top, where=table["helps"] == 1, color="blue", alpha=0.08, step="mid", label="helps")
    a3.set_title("(d) simulated position error; shaded: the preconditioner helps", fontsize=10)
    a3.set_xlabel("t [s]")
    fig.suptitle(f"Frozen-time diagnostic, {experiment} experiment")
    return fig


def _diagnose_from(folder: Path) -> list[tuple[str, plt.Figure]]:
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
                diagnose_figure(table, pd.read_csv(walls) if walls.is_file() else None, experiment, law),
            )
        )
    return figures


def robustness_figure(table: pd.DataFrame) -> plt.Figure:
    """Per experiment: the distribution (empirical CDF) of the RMS position error and of the
    effort over the Monte-Carlo samples, one curve per law and Omega_d method (autodiff
    dashed); failed runs end the curve early."""
    experiments = list(dict.fromkeys(table["experiment"]))
    fig, axes = plt.subplots(
        len(experiments), 2, figsize=(10, 3.6 * len(experiments)), constrained_layout=True, squeeze=False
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
    fig.suptitle("Robustness: start offsets, mass and inertia errors, a constant force, measurement noise")
    return fig


def compare_figure(paired: pd.DataFrame) -> plt.Figure:
    """The paired ablation against lambda: the change of the RMS and of the integral of the
    position error over the whole flight, per experiment, gain set and tensor; failed flights
    as crosses on the top edge; grey: the absolute part of the tie band (RMS only)."""
    whole = paired[paired["segment"] == "all"]
    experiments = list(dict.fromkeys(whole["experiment"]))
    fig, axes = plt.subplots(
        2, len(experiments), figsize=(5.5 * len(experiments), 8.5), layout="constrained", squeeze=False
    )
    sets = list(dict.fromkeys(whole["gain_set"]))
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    styles = {"exact": "-", "as_printed": "--"}
    for col, e in enumerate(experiments):
        for row, (column, label) in enumerate(
            (("d_pos_rms", "ΔRMS ‖e_q‖ [mm]"), ("d_pos_int", r"Δ$\int\|e_q\|dt$ [mm s]"))
        ):
            ax = axes[row, col]
            if row == 0 and "tie_position" in whole:
                band = 1000 * float(whole["tie_position"].iloc[0])
                ax.axhspan(-band, band, color="0.85", zorder=0)
            ax.axhline(0, color="black", lw=0.8)
            for k, name in enumerate(sets):
                for tensor, part in whole[(whole["experiment"] == e) & (whole["gain_set"] == name)].groupby(
                    "tensor", sort=False
                ):
                    ok = part[part["verdict"] != "failed"]
                    ax.plot(
                        ok["lam"],
                        1000 * ok[column],
                        styles.get(tensor, ":"),
                        marker="o",
                        ms=3,
                        color=colors[k % len(colors)],
                        label=f"{name}, {tensor}",
                    )
                    bad = part[part["verdict"] == "failed"]
                    if len(bad):
                        ax.plot(
                            bad["lam"],
                            np.full(len(bad), 0.95),
                            "x",
                            ms=9,
                            mew=2,
                            color=colors[k % len(colors)],
                            transform=ax.get_xaxis_transform(),
                        )
            ax.set_xscale("log")
            ax.set_xlabel("λ")
            ax.set_ylabel(label)
            ax.set_title(
                f"{e}: preconditioned − λ = 0, same gains" + (" (×: failed)" if row == 0 else ""), fontsize=10
            )
    legend = {}
    for ax in axes[0]:
        legend |= dict(zip(*reversed(ax.get_legend_handles_labels())))
    fig.legend(list(legend.values()), list(legend), loc="outside lower center", ncol=2, fontsize=8)
    fig.suptitle("Paired ablation: what the preconditioner changes at equal gains")
    return fig


def tune_figure(path: pd.DataFrame) -> plt.Figure:
    """rmp tune: the objective at each iterate, smooth (what L-BFGS-B minimises) and strict (the
    sweep's), beside the start's; x: fails the strict success test."""
    fig, ax = plt.subplots(figsize=(7, 4), constrained_layout=True)
    ax.plot(path["iteration"], path["smooth_objective"], "o-", color="gray", ms=3, label="smooth objective")
    ax.plot(path["iteration"], path["objective"], "o-", color="blue", ms=4, label="strict objective")
    failed = path[~path["success"].astype(bool)]
    ax.plot(
        failed["iteration"], failed["objective"], "x", color="red", ms=9, mew=2, label="fails the strict test"
    )
    ax.axhline(path["objective"].iloc[0], color="black", ls="--", lw=1, label="start")
    ax.set_xlabel("L-BFGS-B iteration")
    ax.set_ylabel(r"$\|u\|^2_{L^2} + \frac{1}{4}\max\|u\|^2$")
    ax.legend(fontsize=8)
    fig.suptitle("rmp tune: the objective along the optimiser's path")
    return fig


def sensitivity_figure(summary: pd.DataFrame, drivers: pd.DataFrame) -> plt.Figure:
    """rmp study sensitivity: per experiment and lambda, the shares of samples in which the
    preconditioner is clearly better / tied / worse (per gain set), and the rank correlation of
    each parameter with ΔRMS (a tornado, preconditioned gain set)."""
    keys = list(summary[["experiment", "lam"]].drop_duplicates().itertuples(index=False, name=None))
    fig, axes = plt.subplots(
        2, len(keys), figsize=(4.2 * len(keys), 7), constrained_layout=True, squeeze=False
    )
    colours = {"better": "tab:green", "tie": "tab:gray", "worse": "tab:red", "failed": "black"}
    for col, (e, lam) in enumerate(keys):
        part = summary[(summary["experiment"] == e) & (summary["lam"] == lam)]
        ax, left = axes[0, col], np.zeros(len(part))
        for verdict, colour in colours.items():
            share = part[f"share_{verdict}"].to_numpy()
            ax.barh(part["gain_set"], share, left=left, color=colour, label=verdict)
            left = left + share
        ax.set_xlim(0, 1)
        ax.set_xlabel("share of samples")
        ax.set_title(f"{e}, λ = {lam:g}: preconditioner vs λ = 0", fontsize=9)
        claim = f"{e}_preconditioned_lam{lam:g}"
        tornado = drivers[drivers["claim"] == claim].sort_values("spearman", key=abs)
        axes[1, col].barh(tornado["parameter"], tornado["spearman"], color="tab:blue")
        axes[1, col].set_xlim(-1, 1)
        axes[1, col].axvline(0, color="black", lw=0.8)
        axes[1, col].set_xlabel("Spearman ρ with ΔRMS (preconditioned gains)")
        axes[1, col].tick_params(axis="y", labelsize=7)
    axes[0, 0].legend(fontsize=8)
    fig.suptitle("The paired ablation under the paper's unreported parameters")
    return fig


STUDY_FIGURES = {
    files.SENSITIVITY_SUMMARY: lambda folder: [
        (
            "sensitivity",
            sensitivity_figure(
                read_table(folder / files.SENSITIVITY_SUMMARY, ("lam", "share_better")),
                pd.read_csv(folder / files.SENSITIVITY_DRIVERS),
            ),
        )
    ],
    files.TUNE_PATH: lambda folder: [
        (
            "tune",
            tune_figure(read_table(folder / files.TUNE_PATH, ("iteration", "smooth_objective", "objective"))),
        )
    ],
    files.ROBUSTNESS: lambda folder: [
        ("robustness", robustness_figure(read_table(folder / files.ROBUSTNESS, ("pos_rms", "u2_l2"))))
    ],
    files.LAMBDA_STUDY: lambda folder: [("lambda_study", _lambda_from(folder))],
    files.DIAGNOSE_SUMMARY: _diagnose_from,
    files.COMPARE_FILES["paired"]: lambda folder: [
        (
            "compare_lambda",
            compare_figure(
                read_table(folder / files.COMPARE_FILES["paired"], ("lam", "d_pos_rms", "d_pos_int"))
            ),
        )
    ],
}
