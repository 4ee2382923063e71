"""A newcomer's first day (issue 23): figures with data on every axis, the conventions of Hydra and
typer users, a non-empty --out, did-you-mean, the API's keywords."""

from __future__ import annotations

import itertools

import numpy as np
import pandas as pd
import pytest

from tests.conftest import assert_refused, run_rmp


def _sweep_table(axes: dict[str, list[float]]) -> pd.DataFrame:
    """A sweep table over ``axes``: successes where the first axis is below its maximum."""
    rows = []
    for i, point in enumerate(itertools.product(*axes.values())):
        values = dict(zip(axes, point))
        first = next(iter(axes))
        ok = values[first] < max(axes[first])
        rows.append({"index": i, **values, "success": ok, "objective": float(i + 1) if ok else np.nan})
    return pd.DataFrame(rows)


def _drawn(fig) -> list:
    """The data on each axes of ``fig``: finite pixels of its images, finite points of its lines."""
    found = []
    for ax in fig.axes:
        if ax.get_label() == "<colorbar>":
            continue
        values = [np.asarray(im.get_array(), dtype=float) for im in ax.get_images()]
        values += [np.asarray(line.get_ydata(), dtype=float) for line in ax.get_lines()]
        found.append(sum(int(np.isfinite(v).sum()) for v in values))
    return found


@pytest.mark.parametrize(
    "axes, panels",
    [
        ({"gains.kq": [1.0, 5.0, 9.0]}, 1),  # 1-D: a line
        ({"gains.kq": [2.0, 5.0, 9.0], "gains.kv": [2.0, 4.0, 6.0]}, 1),  # 2-D, not the paper's pairs
        ({"gains.kq": [1.0, 5.0], "gains.kv": [2.0, 4.0], "controller.lam": [0.0, 1.0, 2.0]}, 2),  # 3 axes
        (
            {
                "gains.kR": [1.0, 5.75],
                "gains.kq": [1.0, 5.75],
                "gains.kv": [0.1, 5.05],
                "gains.kOmega": [0.1, 5.05],
            },
            2,
        ),
    ],
)
def test_any_sweep_grid_draws_data_on_every_axes(axes, panels):
    from rmp.output.plots import sweep_figure

    fig = sweep_figure(_sweep_table(axes), "sweep_exact_euclidean", {"gains.kq": 5.0, "gains.kv": 4.0})
    drawn = _drawn(fig)
    assert len(drawn) == panels and all(n > 0 for n in drawn), drawn


def test_a_single_point_sweep_is_a_one_line_refusal(tmp_path):
    folder = tmp_path / "sw"
    folder.mkdir()
    _sweep_table({"gains.kq": [5.0]}).assign(**{"gains.kq": 5.0}).to_csv(
        folder / "sweep_exact_euclidean.csv", index=False
    )
    assert_refused(["plot", str(folder)], "has a single point; there is nothing to map", tmp_path / "none")


def test_rmp_plot_draws_a_reference_folder(tmp_path):
    out = tmp_path / "ref"
    run_rmp(["reference", "--quiet", "--out", str(out)])
    run_rmp(["plot", str(out)])
    assert (out / "figures" / "references.png").stat().st_size > 0


def test_a_non_empty_out_needs_force_and_is_left_as_it_was(tmp_path):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("my notes\n")
    args = ["simulate", "sim.duration=0.1", "sim.engine=numpy", "--out", str(out)]
    from typer.testing import CliRunner

    from rmp.cli import app

    result = CliRunner().invoke(app, args)
    assert result.exit_code == 2 and "add --force" in result.stderr and len(result.stderr.splitlines()) == 1
    assert sorted(p.name for p in out.iterdir()) == ["notes.txt"]
    run_rmp(args + ["--force", "--quiet"])
    assert (out / "notes.txt").read_text() == "my notes\n" and (out / "summary.json").is_file()
    run_rmp(args + ["--quiet"])  # its own folder: the same command may write it again
    other = CliRunner().invoke(app, ["reference", "--out", str(out)])
    assert other.exit_code == 2 and "rmp reference did not write" in other.stderr


@pytest.mark.parametrize(
    "override, fragment",
    [
        (
            "hydra.run.dir=elsewhere",
            "Hydra's own settings do nothing in rmp; a command writes where --out says",
        ),
        ("lambda=2", "did you mean controller.lam?"),
        ("gains.kr=50", "did you mean gains.kR?"),
        ("gains.kq=1,2", "rmp sweep sweep.grid.kq='1,2'"),
    ],
)
def test_hydra_conventions_are_answered_with_rmps(tmp_path, override, fragment):
    out = tmp_path / "out"
    assert_refused(["simulate", override, "--out", str(out)], fragment, out)


def test_rmp_config_prints_one_section_and_takes_cfg_job():
    printed = run_rmp(["config", "--cfg", "job", "--section", "gains", "experiment=inexact"])
    assert printed.split() == ["kR:", "15.25", "kq:", "5.75", "kv:", "7.525", "kOmega:", "5.05"]


def test_the_api_takes_keyword_overrides_and_draws_into_given_axes(tmp_path):
    import matplotlib.pyplot as plt
    from matplotlib.figure import Figure

    from rmp import api

    before = plt.get_fignums()
    flights = api.fly(
        experiment="inexact", controller="euclidean", **{"sim.duration": 0.2, "sim.engine": "numpy"}
    )
    assert flights.configs[0].experiment.name == "inexact" and flights.laws == ["euclidean"]
    fig = Figure()
    axes = fig.subplots(1, 5)
    assert flights.plot(ax=axes) is fig and all(ax.lines for ax in axes)
    assert plt.get_fignums() == before  # pyplot's global state untouched


def test_a_run_cut_short_is_not_shown_as_ok_and_the_gains_flown_are_printed(tmp_path):
    from typer.testing import CliRunner

    from rmp.cli import app

    args = [
        "simulate",
        "controller=euclidean",
        "sim.duration=0.2",
        "sim.engine=numpy",
        "--out",
        str(tmp_path / "s"),
    ]
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 0, result.output
    assert (
        "ok (cut at sim.duration)" in result.stdout
        and "7.525" in result.stdout
        and "kR " in result.stdout
        and "[N·m]" in result.stdout  # the unit under the name
    )
    assert "cut at sim.duration, fails the success test (sweep.success)" in result.stdout
    assert result.stdout.strip().splitlines()[-1] == f"wrote 10 files under {tmp_path / 's'}"
    quiet = CliRunner().invoke(app, args[:-1] + [str(tmp_path / "q"), "--quiet"])
    assert quiet.stdout.strip() == str(tmp_path / "q")  # --quiet still says where
