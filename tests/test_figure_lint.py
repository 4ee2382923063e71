"""Issue 41, Figures: the figure lint (rmp.output.figure_lint) catches each fault it names, and
each figure the issue found at fault is drawn so that it passes; the slow test lints every figure
of a reduced rmp reproduce and of each study at its smallest size."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from matplotlib.figure import Figure

from rmp.output.figure_lint import FLAT, problems
from rmp.output.plots import FigureJob, figure_jobs, finish, load_experiment, made, paper_figure, sweep_figure
from rmp.studies.registry import DRAWN
from tests.test_plots import synthetic


def _drawn(make, *args) -> Figure:
    """A figure as rmp saves it: drawn, then finished (plots.made)."""
    return made(FigureJob(make, args, Path("."), "x"))[0][1]


def test_the_lint_reports_a_legend_on_data_offset_ticks_missing_labels_and_units():
    fig = Figure(figsize=(9, 3))
    line, bars, image = fig.subplots(1, 3)
    t = np.linspace(0, 1, 50)
    line.plot(t, 0.1141 + 1e-5 * t, label="a 10 µm rise")
    line.legend(loc="center")
    line.set_xlabel("t [s]")
    bars.bar([0, 1, 2], [3, 3, 3], label="bars")
    bars.legend(loc="center")
    bars.set_xlabel("t")
    bars.set_ylabel("count [count]")
    image.imshow(np.arange(9.0).reshape(3, 3))
    image.plot([1], [1], "o", label="selected")
    image.legend(loc="center")
    image.set_xlabel("$k_q$ [1/s²]")
    image.set_ylabel("$k_R$ [N m]")
    found = "\n".join(problems(fig))
    assert "offset tick labels '1e−5+1.141e−1' on y" in found
    assert "no y label" in found and "x label 't' has no unit" in found
    assert "a flat quantity drawn steep" in found
    for words in ("a 10 µm rise", "bars", "selected"):
        assert f"the legend ({words}, ...) covers data" in found


def test_the_lint_passes_a_clean_figure_and_a_legend_beside_the_data():
    fig = Figure(figsize=(6, 3), layout="constrained")
    ax = fig.subplots()
    ax.plot([0, 1], [0, 1], label="y = t")
    ax.axhline(0.5, color="black")  # a guide, not data
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0))
    ax.set_xlabel("t [s]")
    ax.set_ylabel("y [m]")
    assert problems(fig) == []


def test_finish_drops_offsets_and_draws_a_flat_quantity_flat():
    fig = Figure()
    ax = fig.subplots()
    ax.plot([0, 1, 2], [0.1141, 0.11411, 0.11412])
    ax.set_xlabel("λ [1]")
    ax.set_ylabel("RMS position error [m]")
    assert any("offset" in p for p in problems(fig))
    finish(fig)
    assert problems(fig) == []
    lo, hi = ax.get_ylim()
    assert hi - lo >= FLAT * max(abs(lo), abs(hi))


def _configs(folder: Path, gains: dict, plant: str = "ideal") -> None:
    for law, lam in (("euclidean", None), ("preconditioned", 1.0)):
        cfg = {"gains": gains, "controller": {"lam": lam}, "plant": {"kind": plant}}
        (folder / f"config_exact_{law}.yaml").write_text(yaml.safe_dump(cfg))


def test_laws_that_fly_the_same_gains_are_drawn_apart_and_the_title_says_so(tmp_path):
    data = synthetic(tmp_path)
    _configs(tmp_path, {"kR": 5.75, "kq": 9.0, "kv": 5.05, "kOmega": 5.05})
    fig = paper_figure(load_experiment(data, "exact_f10_u100"))
    assert "every law flies the same gains" in fig.get_suptitle()
    for ax in fig.axes[1:]:
        red, blue = ax.lines
        assert (red.get_linestyle(), red.get_linewidth()) != (blue.get_linestyle(), blue.get_linewidth())
        assert red.get_linewidth() > blue.get_linewidth()  # the wider one underneath shows


def test_reproduce_draws_each_paper_figure_with_its_errors_on_a_log_scale(tmp_path):
    import pickle

    from rmp.output.drawers import listed

    synthetic(tmp_path)
    stems = {pickle.loads(job).stem for single, job in listed((tmp_path, None, ())) if single}
    assert {"exact_f10_u100", "exact_f10_u100_log"} <= stems


def test_on_a_vehicle_thrust_is_in_newtons_and_effort_says_so(tmp_path):
    from rmp.output.plots import quantity_units
    from rmp.studies.lambda_study.figures import lambda_figure

    data = synthetic(tmp_path)
    _configs(tmp_path, {"kR": 1.0, "kq": 2.0, "kv": 3.0, "kOmega": 4.0}, plant="rotorpy")
    thrust = paper_figure(load_experiment(data, "exact_f10_u100")).axes[4].get_ylabel()
    assert "[N]" in thrust and "per unit mass" not in thrust
    curve = pd.DataFrame(
        {"experiment": "exact", "lam": [0.0, 1.0], "pos_rms": [0.1, 0.09], "effort_l2": [200.0, 210.0]}
    )
    effort = lambda_figure(curve, None, quantity_units("rotorpy")).axes[1].get_ylabel()
    assert "N)² s" in effort and "m/s²" not in effort
    assert "m/s²" in quantity_units("ideal")["effort"]


def test_sensitivitys_drivers_sit_on_the_rows_of_their_claims():
    from rmp.studies.sensitivity.figures import VERDICT_COLOURS, sensitivity_figure

    n = 40
    summary = pd.DataFrame(
        {
            "experiment": "exact",
            "gain_set": "euclidean",
            "lam": np.arange(n, dtype=float),
            "measure": "pos_rms",
            "share_better": 0.5,
            "share_tie": 0.2,
            "share_worse": 0.2,
            "share_failed": 0.1,
        }
    )
    drivers = summary[["experiment", "gain_set", "lam", "measure"]].assign(
        parameter="field.v0", spearman=np.linspace(-1, 1, n), p_holm=0.5
    )
    fig = _drawn(sensitivity_figure, summary, drivers)
    left, right = fig.axes[:2]
    bars = sorted(left.patches, key=lambda p: p.get_y())[:: len(VERDICT_COLOURS)]  # one per claim
    row = abs(right.transData.transform((0, 1))[1] - right.transData.transform((0, 0))[1])
    for i, bar in enumerate(bars[:n]):
        y_bar = left.transData.transform((0, bar.get_y() + bar.get_height() / 2))[1]
        y_cell = right.transData.transform((0, i))[1]
        assert abs(y_bar - y_cell) < 0.25 * row, (i, y_bar, y_cell)
    assert problems(fig) == []


def test_lambda_study_draws_a_10_micrometre_change_flat_without_offsets(tmp_path):
    from rmp.output.files import LAMBDA_STUDY, write_csv

    lams = np.linspace(0, 5, 11)
    write_csv(
        tmp_path / LAMBDA_STUDY,
        pd.DataFrame(
            {
                "experiment": "exact",
                "lam": lams,
                "pos_rms": 0.1141 + 2e-6 * lams,
                "effort_l2": 1.5 + 0.3 * lams,
                "success": True,
            }
        ),
    )
    (fig,) = [
        f for job in figure_jobs(tmp_path, studies=DRAWN) for name, f in made(job) if name == "lambda_study"
    ]
    assert problems(fig) == []
    assert not any(axis.get_offset_text().get_text() for ax in fig.axes for axis in (ax.xaxis, ax.yaxis))


def _contrast(handle, background) -> float:
    """The largest difference in grey level between the colours a marker is drawn in (its edge,
    and the stroke of any path effect) and ``background``."""
    from matplotlib.colors import to_rgb

    drawn = [handle.get_markeredgecolor()] + [
        getattr(effect, "_gc", {}).get("foreground", "none") for effect in handle.get_path_effects()
    ]
    grey = np.mean(to_rgb(background))
    return max(abs(np.mean(to_rgb(c)) - grey) for c in drawn if c != "none")


def test_a_heatmaps_selected_marker_shows_in_its_legend_and_the_legend_covers_no_cell():
    rows = [
        {"index": i, "gains.kR": kR, "gains.kq": kq, "success": True, "objective": 1 + i}
        for i, (kR, kq) in enumerate((a, b) for a in (1.0, 5.0, 9.0) for b in (1.0, 5.0, 9.0))
    ]
    fig = _drawn(sweep_figure, pd.DataFrame(rows), "sweep_exact_euclidean")
    legend = fig.axes[0].get_legend()
    (selected,) = [h for h, t in zip(legend.legend_handles, legend.get_texts()) if t.get_text() == "selected"]
    assert _contrast(selected, legend.get_frame().get_facecolor()) > 0.5
    assert not [p for p in problems(fig) if "covers" in p]
    assert problems(fig) == []


def _robustness_tables(sets=("euclidean", "preconditioned"), lams=(1.0, 5.0, 10.0)):
    summary, paired = [], []
    for e in ("exact", "inexact"):
        for g in sets:
            for lam in lams:
                shares = {"better": 0.3, "trade_off": 0.2, "tie": 0.3, "worse": 0.1, "failed": 0.1}
                failed = {
                    f"{side}_failed{end}": v
                    for side in ("lambda_0", "lambda")
                    for end, v in (("", 1), ("_lo", 0), ("_hi", 3))
                }
                summary.append(
                    {
                        "experiment": e,
                        "omega_d": "finite_difference",
                        "gain_set": g,
                        "lam": lam,
                        "samples": 10,
                    }
                    | {f"share_{k}": v for k, v in shares.items()}
                    | {"share_unresolved": 0.0}
                    | failed
                )
                for measure in ("pos_rms", "u2_l2"):
                    for sample in range(4):
                        paired.append(
                            {
                                "experiment": e,
                                "omega_d": "finite_difference",
                                "gain_set": g,
                                "lam": lam,
                                "sample": sample,
                                "measure": measure,
                                "diff": 1e-4 * (sample - 2),
                                "band": 1e-5,
                                "base": 0.1,
                                "verdict": "tie",
                            }
                        )
    return pd.DataFrame(paired), pd.DataFrame(summary)


def test_robustness_legend_leaves_the_bars_alone():
    from rmp.studies.robustness.figures import robustness_figure

    found = problems(_drawn(robustness_figure, *_robustness_tables()))
    assert not [p for p in found if "covers" in p]
    assert found == []


def _compare_table(outlier: float) -> pd.DataFrame:
    rows = []
    for e in ("exact", "inexact"):
        for measure in ("pos_rms", "pos_settled", "u2_l2"):
            for k, g in enumerate(("euclidean", "preconditioned")):
                for lam in (0.5, 1.0, 2.0, 5.0, 10.0):
                    diff = 1e-4 * (k + 1) * np.sin(lam)  # within ±0.2 mm
                    diff = (
                        outlier if (e, measure, g, lam) == ("inexact", "pos_rms", "euclidean", 5.0) else diff
                    )
                    rows.append(
                        {
                            "experiment": e,
                            "segment": "all",
                            "measure": measure,
                            "gain_set": g,
                            "tensor": "exact",
                            "lam": lam,
                            "diff": diff,
                            "band": 1e-6,
                            "base": 0.2,
                            "verdict": "better" if diff < 0 else "worse",
                        }
                    )
    return pd.DataFrame(rows)


def test_compares_outlier_is_clipped_with_a_marker_not_setting_the_range():
    from rmp.studies.compare.figures import compare_figure

    fig = _drawn(compare_figure, _compare_table(-0.0135))  # -13.5 mm among changes of 0.2 mm
    inexact_rms = fig.axes[1]
    assert inexact_rms.get_ylim()[0] > -1.0  # mm: the 0.2 mm changes fill the panel
    marks = [t.get_text() for t in inexact_rms.texts]
    assert marks == ["-13.5 beyond"]
    assert problems(fig) == []
    calm = _drawn(compare_figure, _compare_table(-0.0002))
    assert not calm.axes[1].texts  # nothing clipped when no point stands out


def test_every_figure_of_a_plotted_folder_passes_the_lint(tmp_path):
    synthetic(tmp_path)
    for job in figure_jobs(tmp_path, log_errors=True, view3d=True):
        for name, fig in made(job):
            assert problems(fig) == [], name


FLY = ["sim.duration=0.5"]
EASY = ["sweep.success.final_tol=1", "sweep.success.settle_time=0.2", "sweep.success.settle_tol=1"]
EASY += ["sweep.success.settle_att_tol=2"]
GRID = ["sweep.grid.kR=5.75", "sweep.grid.kv=2.575", "sweep.grid.kOmega=2.575"]
SMALLEST = {  # every command that draws, at its smallest size (tests/test_readme.py's shortenings)
    "reproduce": ["reproduce", "--workers", "1", *GRID, "sweep.grid.kq=[5.75,9]"],
    "compare": ["compare", "sim.duration=1", "compare.gain_sets=[euclidean]", "compare.tensors=[exact]"],
    "lambda": ["study", "lambda", *FLY, "study.lam.curve=0,2", "study.lam.joint=0,1", *GRID, *EASY]
    + ["sweep.grid.kq=5.75,9"],
    "robustness": ["study", "robustness", *FLY, "study.robustness.samples=2", "study.robustness.lams=[5]"]
    + ["compare.gain_sets=[euclidean]"],
    "robustness_own": ["study", "robustness", *FLY, "study.robustness.samples=2"]
    + ["study.robustness.protocol=own_gains"],
    "sensitivity": [
        "study",
        "sensitivity",
        *FLY,
        "study.sensitivity.samples=2",
        "study.sensitivity.lams=[1]",
    ],
    "geodesics": ["study", "geodesics", "study.geodesics.starts=1", "study.geodesics.lams=[0,10]"]
    + ["study.geodesics.angles=[0]", "study.geodesics.length=0.3"],
    "stability": ["study", "stability", *FLY, "study.stability.lams=[1]", "study.stability.window=0.25"]
    + ["compare.gain_sets=[euclidean]"],
    "peer": ["study", "peer", *FLY, "experiment.initial.attitude=heading"],
    "tasks": [
        "study",
        "tasks",
        "study.tasks.count=3",
        "study.tasks.families=[maze]",
        "study.tasks.duration=1",
    ],
    "tune": ["tune", *FLY, *EASY, "tune.iterations=2"],
    "diagnose": ["diagnose", "sim.duration=1", "diagnose.dt=0.1"],
    "simulate": ["simulate", *FLY],
    "vehicle": [
        "simulate",
        *FLY,
        "plant=multirotor",
        "vehicle=hummingbird",
        "experiment.initial.attitude=heading",
    ],
    "reference": ["reference"],
    "sweep": ["sweep", *FLY, *EASY, "controller=preconditioned", "sweep.grid.kR=5.75", "sweep.grid.kq=1,5"]
    + ["sweep.grid.kv=2.575", "sweep.grid.kOmega=2.575,5", "sweep.grid.lam=0,2"],
}


@pytest.mark.slow
@pytest.mark.parametrize("name", list(SMALLEST))
def test_every_figure_rmp_draws_passes_the_lint(tmp_path, name):
    """Each command's folder at its smallest size, every figure rmp plot (and reproduce) draws
    from it, the paper's with log errors and in 3-D where it has heights, linted."""
    from tests.conftest import run_rmp

    args = SMALLEST[name]
    out = tmp_path / name
    run_rmp(
        [args[0], "--out", str(out), *args[1:]]
        if args[0] != "study"
        else [*args[:2], "--out", str(out), *args[2:]]
    )
    folders = [out, out / "paper_gains"] if name == "reproduce" else [out]
    found, drawn = [], 0
    for folder in folders:
        for job in figure_jobs(folder, log_errors=True, view3d=name == "simulate", studies=DRAWN):
            for stem, fig in made(job):
                drawn += 1
                found += [f"{folder.name}/{stem}: {p}" for p in problems(fig)]
    assert drawn and not found, "\n".join(found)
