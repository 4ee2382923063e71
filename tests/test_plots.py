"""rmp plot / animate on small synthetic data: what is drawn, and one-line errors."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from matplotlib.colors import to_rgba
from PIL import Image

from rmp.errors import UserError
from rmp.infra.executors import process_pool
from rmp.output.animate import animate
from rmp.output.files import write_csv
from rmp.output.plots import COLORS, load_experiment, paper_figure, plot_folder, sweep_figure
from tests.conftest import run_python

RMP = [sys.executable, "-m", "rmp"]
WALLS = [
    [0, -2, 0, 0],
    [1, -2, 1, 0.5],
    [1, 0.5, -0.5, 0.5],
    [-0.5, 0.5, -0.5, 1.5],
    [0, 0, -1, 0],
    [-1, 0, -1, 1.5],
]


def synthetic(folder, n=40, laws=("euclidean", "preconditioned")):
    """A tiny data/ folder in the paper's schema, with distinct values per controller; the
    hybrid law's errors carry its mode, on from t = 1 s."""
    data = folder / "data"
    t = np.linspace(0, 2, n)
    write_csv(
        data / "trajectory.csv",
        pd.DataFrame({"t": t, "q_ref_x": 0.5 + 0 * t, "q_ref_y": -1.8 + t, "q_ref_z": 1 + 0 * t}),
    )
    write_csv(
        data / "vector_field.csv",
        pd.DataFrame({"x": [0.5, 0.25], "y": [-1.0, -0.5], "u": [0.0, 0.1], "v": [0.4, 0.3]}),
    )
    write_csv(data / "maze_walls.csv", pd.DataFrame(WALLS, columns=["x0", "y0", "x1", "y1"]))
    for k, c in enumerate(laws):
        R = np.tile(np.eye(3).ravel(), (n, 1))
        traj = pd.DataFrame({"t": t, "q_x": 0.6 + 0.1 * k + 0 * t, "q_y": -1.8 + t, "q_z": 1 + 0 * t})
        traj = traj.join(pd.DataFrame(R, columns=[f"r{i}{j}" for i in (1, 2, 3) for j in (1, 2, 3)]))
        write_csv(data / f"exact_f10_u100_{c}_trajectory.csv", traj)
        errors = pd.DataFrame(
            {
                "t": t,
                "pos_err": (k + 1) * np.exp(-t),
                "vel_err": (k + 2) * np.exp(-t),
                "u_norm": (k + 3) + t,
                "f": (k + 4) + t,
            }
        )
        if c == "hybrid":
            errors["precond_on"] = (t >= 1).astype(int)
        write_csv(data / f"exact_f10_u100_{c}_errors_control.csv", errors)
    return data


def test_paper_figure_draws_every_panel_from_the_csvs(tmp_path):
    data = synthetic(tmp_path)
    fig = paper_figure(load_experiment(data, "exact_f10_u100"))
    axes = fig.axes
    assert len(axes) == 5
    xy = axes[0]
    lines = {
        tuple(np.round(to_rgba(line.get_color()), 3)): line
        for line in xy.lines
        if line.get_linestyle() != "None"
    }
    red, blue = lines[tuple(to_rgba("red"))], lines[tuple(to_rgba("blue"))]
    np.testing.assert_allclose(red.get_xdata(), 0.6)
    np.testing.assert_allclose(blue.get_xdata(), 0.7)
    dashed = [line for line in xy.lines if line.get_linestyle() == "--"]
    assert len(dashed) == 1 and np.allclose(dashed[0].get_ydata(), np.linspace(-1.8, 0.2, 40))
    markers = {tuple(np.round(to_rgba(line.get_color()), 3)) for line in xy.lines if line.get_marker() == "o"}
    assert {tuple(np.round(to_rgba("orange"), 3)), tuple(np.round(to_rgba("green"), 3))} <= markers
    assert sum(1 for line in xy.lines if line.get_color() == "black" and line.get_linestyle() == "-") == 6
    assert len(xy.collections) == 1  # the quiver
    for axis, column, scale in zip(axes[1:], ("pos_err", "vel_err", "u_norm", "f"), (1, 2, 3, 4)):
        euclid, precond = axis.lines
        assert euclid.get_color() == "red" and precond.get_color() == "blue"
        expected = pd.read_csv(data / "exact_f10_u100_euclidean_errors_control.csv")[column]
        np.testing.assert_allclose(euclid.get_ydata(), expected)
        assert euclid.get_ydata()[0] == pytest.approx(scale)


def test_rmp_plot_and_animate_write_files(tmp_path):
    synthetic(tmp_path)
    proc = subprocess.run(RMP + ["plot", str(tmp_path)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    png = Image.open(tmp_path / "figures" / "exact_f10_u100.png")
    assert png.info["dpi"][0] >= 149 and (tmp_path / "figures" / "exact_f10_u100.pdf").stat().st_size > 0
    proc = subprocess.run(RMP + ["animate", str(tmp_path), "--fps", "5"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    gif = Image.open(tmp_path / "figures" / "exact_f10_u100.gif")
    assert gif.n_frames == 11  # 0, 0.2, ..., 2 s


def test_reproduces_drawers_write_what_rmp_plot_writes_and_its_process_never_imports_matplotlib(tmp_path):
    """rmp reproduce's drawing stage: spawned drawers list both gain sets' folders and draw the
    pickled jobs and the GIF; the files are those rmp plot and rmp animate write, byte for
    byte, and the process handing the jobs on imports no matplotlib (it did, to unpickle them)."""
    for folder in ("plotted", "drawn", "drawn/paper_gains"):
        synthetic(tmp_path / folder)
    plotted = tmp_path / "plotted"
    subtitle = "with the gains the paper reports (Section V)"  # as rmp reproduce titles its paper_gains/
    expected = [p.relative_to(plotted) for p in plot_folder(plotted, log_errors=True, subtitle=subtitle)]
    assert Path("figures/exact_f10_u100_log.png") in expected  # the errors' tails, where the claim lives
    probe = (
        "import sys\n"
        "from rmp.output.drawers import drawn\n"
        "from rmp.infra.executors import pool_mapper, process_pool\n"
        "from rmp.reproduce import _draw\n"
        "with process_pool(2, engine=False) as drawers:\n"
        "    warm = [drawers.submit(drawn, None) for _ in range(2)]\n"
        f"    _draw(__import__('pathlib').Path({str(tmp_path / 'drawn')!r}), pool_mapper(drawers))\n"
        "    assert all(w.result() is None for w in warm)\n"
        "print('matplotlib' in sys.modules)\n"
    )
    assert run_python(probe) == "False"
    gif = animate(plotted, "exact").relative_to(plotted)
    main = tmp_path / "drawn"  # the selected gains' folder: the same figures and the GIF
    assert sorted(p.relative_to(main) for p in (main / "figures").iterdir()) == sorted([*expected, gif])
    drawn = tmp_path / "drawn" / "paper_gains"
    assert sorted(p.relative_to(drawn) for p in (drawn / "figures").iterdir()) == sorted(expected)
    for rel in expected:
        assert (drawn / rel).read_bytes() == (plotted / rel).read_bytes(), rel
    assert (tmp_path / "drawn" / gif).read_bytes() == (plotted / gif).read_bytes()


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="a thread's own nice value is Linux's")
def test_a_drawer_imports_at_the_lowest_priority_in_a_thread_of_its_own():
    """A drawer's warm-up lowers the priority of the thread that imports, not of the worker
    that draws afterwards: the importing thread runs at nice 19, the caller keeps its own."""
    probe = (
        "import os, sys, threading\n"
        "seen = []\n"
        "real = os.setpriority\n"
        "def spy(which, who, value):\n"
        "    real(which, who, value)\n"
        "    mine = os.getpriority(os.PRIO_PROCESS, threading.get_native_id())\n"
        "    seen.append((threading.current_thread() is not threading.main_thread(), mine))\n"
        "os.setpriority = spy\n"
        "before = os.getpriority(os.PRIO_PROCESS, threading.get_native_id())\n"
        "from rmp.output.drawers import drawn\n"
        "assert 'rmp.output.plots' not in sys.modules\n"
        "drawn(None)\n"
        "after = os.getpriority(os.PRIO_PROCESS, threading.get_native_id())\n"
        "print(seen, before == after, all(f'rmp.output.{m}' in sys.modules for m in ('plots', 'animate')))\n"
    )
    assert run_python(probe, timeout=120) == "[(True, 19)] True True"


@pytest.mark.skipif(not hasattr(os, "sched_getaffinity"), reason="no CPU affinity here")
def test_drawers_are_left_to_the_scheduler():
    """Workers that fly are pinned to a core each; drawers are not, so that an import waiting
    at idle priority takes whichever core is free."""
    with process_pool(2, engine=False) as pool:
        cores = {frozenset(f.result()) for f in [pool.submit(os.sched_getaffinity, 0) for _ in range(4)]}
    assert cores == {frozenset(os.sched_getaffinity(0))}


def test_each_gif_frame_is_the_whole_scene_drawn_at_its_time(tmp_path):
    """Blitting draws only what moves over a still background: each frame must still show what
    drawing the whole figure at that time shows (up to the palette and the order of lines over
    the frame of the axes)."""
    from rmp.output.animate import _flights, _scene, animate, pose

    synthetic(tmp_path)
    gif = Image.open(animate(tmp_path, "exact", fps=5))
    d, runs, times = _flights(tmp_path / "data", "exact", 5)
    for k in (0, 4, 10):
        fig, artists, title = _scene(d, runs)
        pose(d.stem, runs, artists, title, times[k], 0.15)
        fig.canvas.draw()
        whole = np.asarray(fig.canvas.buffer_rgba())[..., :3].astype(int)
        gif.seek(k)
        drawn = np.asarray(gif.convert("RGB")).astype(int)
        far = np.abs(drawn - whole).max(axis=-1) > 40
        assert far.sum() < 90 and np.abs(drawn - whole).mean() < 0.05, (k, far.sum())  # bodies: 135


def test_the_gif_palette_keeps_the_commonest_colours_and_maps_others_to_the_nearest():
    from rmp.output.animate import Palette

    colours = np.random.default_rng(2).integers(0, 256, (300, 3)).astype(np.uint8)
    palette = Palette(np.repeat(colours, np.arange(300, 0, -1), axis=0)[None])  # colour i: 300 - i pixels
    kept, rest = colours[:256], colours[256:]
    np.testing.assert_array_equal(np.asarray(palette.image(kept[None]).convert("RGB"))[0], kept)
    nearest = kept[((rest[:, None].astype(int) - kept[None]) ** 2).sum(-1).argmin(axis=1)]
    np.testing.assert_array_equal(np.asarray(palette.image(rest[None]).convert("RGB"))[0], nearest)


def test_sweep_heatmap_marks_failures_and_the_choice():
    values = [1.0, 5.75]
    rows = []
    for i, (kR, kq, kv, kO) in enumerate(
        np.array(np.meshgrid(values, values, values, values, indexing="ij")).reshape(4, -1).T
    ):
        rows.append(
            {
                "index": i,
                "gains.kR": kR,
                "gains.kq": kq,
                "gains.kv": kv,
                "gains.kOmega": kO,
                "success": not (kR == 1.0 and kq == 1.0),
                "objective": 10 + kR + kq + kv + kO,
            }
        )
    fig = sweep_figure(pd.DataFrame(rows), "sweep_test")
    assert len(fig.axes) == 4  # two heatmaps and their colour bars
    heat = fig.axes[0]
    assert heat.images[0].get_array().shape == (2, 2)
    crosses = [line for line in heat.lines if line.get_marker() == "x"]
    assert len(crosses) == 1 and crosses[0].get_xdata()[0] == 0 and crosses[0].get_ydata()[0] == 0
    circles = [line for line in heat.lines if line.get_marker() == "o"]
    # least objective among successes: kR = 1, kq = 5.75 (ties go to grid order) -> column 0, row 1
    assert len(circles) == 1 and (circles[0].get_xdata()[0], circles[0].get_ydata()[0]) == (0, 1)


def test_a_sweep_with_a_lambda_axis_gets_a_lambda_heatmap_with_its_successes():
    rows = []
    for i, (kq, lam) in enumerate((kq, lam) for kq in (1.0, 5.0) for lam in (0.0, 1.0, 2.0)):
        ok = not (lam == 2.0 and kq == 1.0)  # at lambda = 2 only kq = 5 succeeds
        rows.append({"index": i, "gains.kR": 5.0, "gains.kq": kq, "gains.kv": 5.0, "gains.kOmega": 5.0})
        rows[-1] |= {"controller.lam": lam, "success": ok, "objective": 10 + kq + lam}
    fig = sweep_figure(pd.DataFrame(rows), "sweep_lam")
    (heat,) = [ax for ax in fig.axes if ax.images]  # a 2-D grid (lambda, kq): one heatmap
    assert heat.images[0].get_array().shape == (2, 3)  # kq rows, lambda columns
    assert [t.get_text() for t in heat.get_xticklabels()] == ["0", "1", "2"]
    top = next(child for child in heat.child_axes)  # the successes per lambda, on top
    assert [t.get_text() for t in top.get_xticklabels()] == ["2", "2", "1"]
    crosses = next(line for line in heat.lines if line.get_marker() == "x")
    assert list(zip(crosses.get_xdata(), crosses.get_ydata())) == [(2, 0)]
    one_lambda = sweep_figure(pd.DataFrame(rows).query("`controller.lam` == 0"), "sweep_one")
    assert len(one_lambda.axes) == 1 and one_lambda.axes[0].lines  # one axis left: a line


@pytest.mark.parametrize(
    "damage, fragment",
    [
        (lambda d: (d / "exact_f10_u100_preconditioned_errors_control.csv").unlink(), "missing"),
        (
            lambda d: (
                pd.read_csv(d / "vector_field.csv")
                .drop(columns="u")
                .to_csv(d / "vector_field.csv", index=False)
            ),
            "vector_field.csv has no column 'u'",
        ),
        (
            lambda d: (d / "trajectory.csv").write_text("q_ref_x,q_ref_y\n0.5,abc\n"),
            "trajectory.csv: column 'q_ref_y' must hold finite numbers",
        ),
    ],
)
def test_missing_or_malformed_csvs_are_one_line_errors(tmp_path, damage, fragment):
    damage(synthetic(tmp_path))
    proc = subprocess.run(RMP + ["plot", str(tmp_path)], capture_output=True, text=True)
    assert proc.returncode == 2 and fragment in proc.stderr and len(proc.stderr.strip().splitlines()) == 1, (
        proc.stderr
    )
    assert not (tmp_path / "figures").exists()
    with pytest.raises(UserError, match=re.escape(fragment)):
        plot_folder(tmp_path)


@pytest.mark.parametrize(
    "laws", [("preconditioned",), ("euclidean", "hybrid"), ("euclidean", "preconditioned", "hybrid")]
)
def test_a_folder_with_any_laws_is_drawn_and_animated(tmp_path, laws):
    data = synthetic(tmp_path, laws=laws)
    d = load_experiment(data, "exact_f10_u100")
    assert tuple(d.runs) == laws
    fig = paper_figure(d)
    colors = {line.get_color() for line in fig.axes[1].lines if line.get_linestyle() == "-"}
    assert colors == {COLORS[c] for c in laws}
    dotted = [line for line in fig.axes[1].lines if line.get_linestyle() == ":"]
    t = np.linspace(0, 2, 40)
    switched = [t[t >= 1][0]] if "hybrid" in laws else []  # the CSV holds it to 10 digits
    np.testing.assert_allclose([line.get_xdata()[0] for line in dotted], switched, rtol=1e-9)
    xy = fig.axes[0]
    ends = [(line.get_xdata()[0], line.get_ydata()[0]) for line in xy.lines if line.get_marker() == "o"]
    np.testing.assert_allclose(ends, [(0.5, -1.8), (0.5, 0.2)])  # the reference's first and last point
    proc = subprocess.run(RMP + ["plot", str(tmp_path)], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    proc = subprocess.run(RMP + ["animate", str(tmp_path), "--fps", "5"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert Image.open(tmp_path / "figures" / "exact_f10_u100.gif").n_frames == 11


def test_every_panel_has_units_and_the_error_panels_can_be_logarithmic(tmp_path):
    d = load_experiment(synthetic(tmp_path), "exact_f10_u100")
    for log in (False, True):
        fig = paper_figure(d, log_errors=log)
        assert fig.axes[0].get_xlabel() == "x [m]" and fig.axes[0].get_ylabel() == "y [m]"
        units = [axis.get_ylabel().split(" ")[0] for axis in fig.axes[1:]]
        assert units == ["[m]", "[m/s]", "[N", "[m/s²]"]
        assert [axis.get_yscale() for axis in fig.axes[1:]] == ["log" if log else "linear"] * 2 + [
            "linear"
        ] * 2
    proc = subprocess.run(RMP + ["plot", str(tmp_path), "--log-errors"], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr


def test_one_law_and_hybrid_simulate_folders_plot(tmp_path):
    """rmp simulate with one law or the hybrid law writes a folder rmp plot and animate draw."""
    from tests.conftest import run_rmp

    for law in ("euclidean", "hybrid"):
        out = tmp_path / law
        run_rmp(["simulate", "--quiet", "--out", str(out), f"controller={law}", "sim.duration=1"])
        run_rmp(["plot", str(out)])
        run_rmp(["animate", str(out), "--fps", "4"])
        assert (out / "figures" / "exact_f10_u100.png").is_file()
        assert (out / "figures" / "exact_f10_u100.gif").is_file()


def test_the_3d_view_draws_every_law_at_its_height(tmp_path):
    from rmp.output.plots import view3d_figure

    data = synthetic(tmp_path, laws=("euclidean", "hybrid"))
    written = plot_folder(tmp_path, view3d=True)
    assert tmp_path / "figures" / "exact_f10_u100_3d.png" in written
    fig = view3d_figure(load_experiment(data, "exact_f10_u100"))
    (ax,) = fig.axes
    flights = {
        line.get_label(): line.get_data_3d()
        for line in ax.lines
        if line.get_label() in ("Euclidean", "Hybrid")
    }
    for label, k in (("Euclidean", 0), ("Hybrid", 1)):
        x, _, z = flights[label]
        np.testing.assert_allclose(x, 0.6 + 0.1 * k)
        np.testing.assert_allclose(z, 1.0)  # q_z of the synthetic flights
    traj = data / "exact_f10_u100_hybrid_trajectory.csv"
    pd.read_csv(traj).drop(columns="q_z").to_csv(traj, index=False)
    with pytest.raises(UserError, match=r"--3d needs heights \(q_z, q_ref_z\); the CSVs of hybrid have none"):
        plot_folder(tmp_path, view3d=True)


def _paired(effort_change: float) -> pd.DataFrame:
    """A paired table of one experiment and gain set: position changes of a millimetre and an
    effort change of ``effort_change`` (a fraction of the baseline) at each lambda."""
    rows = []
    for lam in (1.0, 5.0):
        for measure, base, diff in (
            ("pos_rms", 0.1, -1e-3),
            ("pos_settled", 0.05, -1e-3),
            ("u2_l2", 226.0, None),
        ):
            change = effort_change * base if diff is None else diff
            rows.append(
                {
                    "segment": "all",
                    "experiment": "exact",
                    "measure": measure,
                    "gain_set": "paper_euclidean",
                    "tensor": "exact",
                    "lam": lam,
                    "verdict": "worse",
                    "diff": change,
                    "band": abs(change) / 10,
                    "base": base,
                }
            )
    return pd.DataFrame(rows)


@pytest.mark.parametrize("change, scale", [(3e-5, "linear"), (5.0, "symlog")])
def test_the_ablation_figure_draws_small_effort_changes_on_a_linear_axis(change, scale):
    """Effort changes of a few thousandths of a per cent (a vehicle's, whose effort is its weight)
    get a linear axis that holds them; changes of hundreds of per cent a symlog one."""
    from rmp.studies.compare.figures import compare_figure

    fig = compare_figure(_paired(change))
    effort = fig.axes[2]
    assert effort.get_yscale() == scale
    low, high = effort.get_ylim()
    assert low < 100 * change < high and high - low < 100 * change * 10  # the data fill the axis
