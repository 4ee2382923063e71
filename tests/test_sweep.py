"""Gain sweeps: the grid, determinism across executors, resume, failures, bad input."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time

import numpy as np
import pandas as pd
import pytest
import yaml
from hydra._internal.core_plugins.basic_sweeper import BasicSweeper
from hydra.core.override_parser.overrides_parser import OverridesParser
from typer.testing import CliRunner

from rmp.cli import app
from rmp.config.compose import compose, compose_sweep
from rmp.infra.executors import connect
from rmp.infra.sweep import expand_grid, plan, run
from tests.conftest import assert_provenance, assert_refused

SMALL = [
    "sim.duration=1.5",
    "sweep.chunk_size=3",
    "sweep.success.settle_time=1.0",
    "sweep.success.settle_tol=0.5",
    "sweep.success.settle_att_tol=1.5",
    "sweep.success.final_tol=0.5",
    "sweep.grid.kR=5.75,20",
    "sweep.grid.kq=5.75",
    "sweep.grid.kv=0.1,7.525",
    "sweep.grid.kOmega=2.575,10",
]
RMP = [sys.executable, "-m", "rmp"]

PAPER_GAINS = [
    (5.75, 5.75, 7.525, 2.575),
    (5.75, 5.75, 5.05, 5.05),
    (15.25, 5.75, 7.525, 5.05),
    (20.0, 5.75, 10.0, 7.525),
]


def test_the_paper_grid_has_625_points_and_the_reported_gains():
    grid = expand_grid(compose([]))
    assert grid.axes == ("gains.kR", "gains.kq", "gains.kv", "gains.kOmega")
    assert len(grid) == 625 == len(set(grid.points))
    np.testing.assert_allclose(sorted({p[0] for p in grid.points}), np.linspace(1, 20, 5), rtol=1e-15)
    np.testing.assert_allclose(sorted({p[3] for p in grid.points}), np.linspace(0.1, 10, 5), rtol=1e-15)
    for gains in PAPER_GAINS:
        assert gains in grid.points


@pytest.mark.parametrize(
    "axes", [["kq=1,5,9", "lam=range(0,5,0.5)"], ["kR=choice(1,2)", "kv=range(3)", "f_max=10"]]
)
def test_sweep_syntax_expands_as_hydras_basic_sweeper(axes):
    cfg = compose_sweep(["controller=preconditioned", "~sweep.grid"] + [f"sweep.grid.{a}" for a in axes])
    grid = expand_grid(cfg)
    hydra = BasicSweeper.split_arguments(OverridesParser.create().parse_overrides(axes), None)[0]
    expected = [tuple(float(o.split("=")[1]) for o in job) for job in hydra]
    assert list(grid.points) == expected
    assert grid.axes[-1 if "f_max" in axes[-1] else 1].split(".")[0] in ("controller", "saturation", "gains")


def _sweep(tmp_path, name, workers, extra=(), executor="local", address=None):
    cfg = compose_sweep(SMALL + list(extra))
    out = tmp_path / name
    table = run(plan(cfg), out, connect(executor, workers, address))
    return table


@pytest.mark.slow
def test_one_and_two_workers_and_dask_give_identical_tables(tmp_path):
    from distributed import LocalCluster

    one = _sweep(tmp_path, "one", 1)
    two = _sweep(tmp_path, "two", 2)
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        dask = _sweep(tmp_path, "dask", 2, executor="dask", address=cluster.scheduler_address)
    assert len(one) == 8
    assert one.to_csv(index=False) == two.to_csv(index=False) == dask.to_csv(index=False)


@pytest.mark.slow
def test_killed_sweep_resumes_to_the_identical_csv(tmp_path):
    field = [
        "field=python",
        "field._target_=tests.fields_for_tests.gated_corridors",
        "sim.engine=numpy",
        "controller=preconditioned",
    ]
    command = RMP + ["sweep", "--quiet", "--workers", "1"] + SMALL + field + ["sweep.chunk_size=2"]
    whole, cut = tmp_path / "whole", tmp_path / "cut"
    subprocess.run(command + ["--out", str(whole)], check=True, capture_output=True)
    proc = subprocess.Popen(
        command + ["--out", str(cut)],
        env={**os.environ, "RMP_TEST_GATE": str(cut / ".sweep")},  # stalls the second chunk's flight
        start_new_session=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    deadline = time.time() + 120
    while time.time() < deadline and proc.poll() is None and not list((cut / ".sweep").glob("chunk_*.csv")):
        time.sleep(0.05)
    time.sleep(0.5)  # a second checkpoint, were the gate broken, would land now
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    (first,) = (cut / ".sweep").glob("chunk_*.csv")
    kept = first.stat().st_mtime_ns, first.read_bytes()
    assert not (cut / "sweep_exact_preconditioned.csv").exists()
    subprocess.run(command + ["--out", str(cut)], check=True, capture_output=True)
    name = "sweep_exact_preconditioned.csv"
    assert (cut / name).read_bytes() == (whole / name).read_bytes()
    assert len(list((cut / ".sweep").glob("chunk_*.csv"))) == 4
    assert (first.stat().st_mtime_ns, first.read_bytes()) == kept  # resumed, not flown again


def test_diverging_gains_complete_and_carry_no_nan(tmp_path):
    result = CliRunner().invoke(
        app,
        [
            "sweep",
            "--out",
            str(tmp_path),
            "--workers",
            "1",
            *SMALL,
            "sweep.grid.kOmega=2.575,500",
            "saturation.tau_max=1e12",
        ],
    )
    assert result.exit_code == 0, result.output
    table = pd.read_csv(tmp_path / "sweep_exact_euclidean.csv")
    assert f"rmp: sweep exact euclidean: {len(table)}/{len(table)} after " in result.stderr  # not a terminal
    assert (table.loc[table["gains.kOmega"] == 500, "status"] == "diverged").all()
    assert not table.loc[table["gains.kOmega"] == 500, "success"].any()
    assert not table.drop(columns="objective").isna().any().any()  # the metrics up to the stop
    assert table.loc[~table["success"], "objective"].isna().all()  # no objective for a failed run
    assert table.nsmallest(1, "objective")["success"].all()
    best = yaml.safe_load((tmp_path / "best_exact_euclidean.yaml").read_text())
    assert best["kOmega"] == 2.575
    again = CliRunner().invoke(
        app,
        [
            "simulate",
            "--out",
            str(tmp_path / "sim"),
            "--gains",
            str(tmp_path / "best_exact_euclidean.yaml"),
            "controller=euclidean",
            "sim.duration=1.5",
            "saturation.tau_max=1e12",
        ],
    )
    assert again.exit_code == 0, again.output
    row = table[table["success"]].sort_values("objective").iloc[0]
    summary = yaml.safe_load((tmp_path / "sim" / "summary.json").read_text())
    assert summary["euclidean"]["pos_final"] == pytest.approx(row["pos_final"], rel=1e-12)


def test_another_config_into_the_same_folder_is_refused(tmp_path):
    first = CliRunner().invoke(
        app, ["sweep", "--out", str(tmp_path), "--workers", "1", *SMALL[:-1], "sweep.grid.kOmega=2.575"]
    )
    assert first.exit_code == 0, first.output
    second = CliRunner().invoke(app, ["sweep", "--out", str(tmp_path), "--workers", "1", *SMALL])
    assert second.exit_code == 2 and "holds a sweep of another config" in second.output


@pytest.mark.parametrize(
    "args, fragment",
    [
        (["~sweep.grid"], "sweep.grid is empty"),
        (["sweep.grid.kq=a,b"], "sweep.grid.kq must hold numbers"),
        (["sweep.grid.nosuch=1,2"], "no config key 'nosuch'"),
        (["sweep.grid.v0=1,2"], "sweep.grid.v0 is ambiguous; name one of field.v0, alt_field.v0"),
        (["sweep.grid.kq=-1,2"], "gains.kq must be >= 0"),
        (["--workers", "0"], "--workers must be >= 1"),
        (["--executor", "dask", "--address", "tcp://127.0.0.1:9"], "cannot reach a Dask scheduler"),
        (["--executor", "ray"], "--executor must be one of local, dask"),
    ],
)
def test_bad_sweep_input_is_refused_and_nothing_written(tmp_path, args, fragment):
    out = tmp_path / "run"
    assert_refused(["sweep", "--out", str(out), "sim.duration=1"] + args, fragment, out)


@pytest.mark.parametrize(
    "axes, fragment",
    [
        # the period must not exceed t_f: known only with the reference, which plan() builds once
        (["~sweep.grid.kR", "~sweep.grid.kv", "sweep.grid.control_rate=0.01,500"], "control period <= t_f"),
        (
            ["sweep.grid.substeps=1,1.5,2"],
            "sim.substeps: Value '1.5' of type 'float' could not be converted to Integer",
        ),
        (
            ["controller=hybrid", "sweep.grid.q_on=0.01,0.3", "sweep.grid.q_off=0.2,0.5"],
            "controller.switch.q_on must be < controller.switch.q_off",
        ),
        (
            ["sweep.grid.kq=range(0,2e5)"],  # 2e5 x the other axes' 2^3 points
            "sweep.grid has 1.6e+06 points, about 8.89 h of flights at 20 ms each on one core",
        ),
        (["sweep.grid.kq=range(0,2e6)"], "sweep.grid.kq alone has 2e+06 values; sweep.max_runs is 1000000"),
    ],
)
def test_every_grid_point_is_checked_before_anything_runs(tmp_path, axes, fragment):
    """Not only each axis's least and largest value: an interior substeps of 1.5 and a hybrid
    point with q_on >= q_off (q_on = 0.3, q_off = 0.2: both inside their axes' ranges) are refused."""
    from rmp.errors import UserError

    with pytest.raises(UserError, match=re.escape(fragment)):
        plan(compose_sweep(SMALL + axes))
    assert not list(tmp_path.iterdir())


def test_stale_checkpoints_are_refused_or_restarted(tmp_path):
    first = compose_sweep(SMALL + ["sweep.grid.kOmega=2.575"])
    run(plan(first), tmp_path, connect("local", 1))
    second = compose_sweep(SMALL + ["sweep.grid.kOmega=10"])
    from rmp.errors import UserError

    with pytest.raises(UserError, match="another config"):
        run(plan(second), tmp_path, connect("local", 1))
    table = run(plan(second), tmp_path, connect("local", 1), stale="restart")
    assert (table["gains.kOmega"] == 10).all() and len(list((tmp_path / ".sweep").glob("chunk_*.csv"))) == 2


def test_a_best_gains_file_flies_its_experiment_and_law(tmp_path):
    """sweep -> best file -> rmp simulate --gains FILE alone flies the file's experiment, law,
    lambda and gains; an override of the law wins, with a note."""
    import yaml

    from rmp.config.compose import compose
    from tests.conftest import run_rmp

    sweep_out, sim_out = tmp_path / "sweep", tmp_path / "sim"
    run_rmp(
        ["sweep", "--quiet", "--workers", "1", "--out", str(sweep_out), "experiment=inexact"]
        + ["controller=preconditioned", "controller.lam=2", "sim.duration=1"]
        + ["sweep.grid.kR=5.75", "sweep.grid.kq=5.75,10.5", "sweep.grid.kv=2.575", "sweep.grid.kOmega=5.05"]
        + ["sweep.success.settle_time=0.5", "sweep.success.final_tol=1", "sweep.success.settle_tol=1"]
        + ["sweep.success.settle_att_tol=2"]
    )
    best = sweep_out / "best_inexact_preconditioned.yaml"
    data = yaml.safe_load(best.read_text())
    assert data["context"]["experiment"] == "inexact" and data["context"]["controller"] == "preconditioned"
    assert data["context"]["lam"] == 2.0 and len(data["context"]["config_sha256"]) == 64
    run_rmp(["simulate", "--quiet", "--gains", str(best), "--out", str(sim_out), "sim.duration=1"])
    runs = sorted(p.name for p in (sim_out / "data").glob("*_trajectory.csv") if "_f" in p.name)
    assert runs == ["inexact_f10_u100_preconditioned_trajectory.csv"]
    flown = yaml.safe_load((sim_out / "config_inexact_preconditioned.yaml").read_text())
    assert_provenance(sweep_out, "sweep")
    assert "--gains" in assert_provenance(sim_out, "simulate")["command"]
    assert flown["controller"]["lam"] == 2.0 and flown["gains"]["kq"] == data["kq"]
    from rmp.config.saved import gains_overrides

    overrides, notes = gains_overrides(best, ["controller=euclidean"])
    assert "controller=preconditioned" not in overrides and not any(
        o.startswith("controller.lam") for o in overrides
    )
    assert notes == [f"--gains {best}: controller=euclidean wins over the file's controller=preconditioned"]
    assert compose(overrides + ["controller=euclidean"]).experiment.name == "inexact"


@pytest.mark.parametrize("overrides", [[], ["controller.lam=3"], ["gains.kq=2.5", "sim.control_rate=400"]])
def test_reproduce_flies_the_config_its_gains_file_composes(tmp_path, overrides):
    """rmp reproduce sets a sweep's selected gains (and lambda) on the composed config: Hydra's
    composition of the file as --gains composes it is the same config, the user's overrides of
    those keys winning."""
    from rmp.config.saved import gains_overrides
    from rmp.reproduce import _with_best

    best = tmp_path / "best.yaml"
    best.write_text(
        "kR: 4.5\nkq: 7.25\nkv: 3\nkOmega: 0.6\ncontext:\n  experiment: exact\n  controller: preconditioned\n"
        "  lam: 2.0\n  objective: 12.5\n"
    )
    chosen = ["experiment=exact", "controller=preconditioned"]
    expected = compose(gains_overrides(best, chosen)[0] + chosen + overrides)
    made = _with_best(compose(chosen + overrides), best, overrides)
    assert made == expected
    lam = 3.0 if "controller.lam=3" in overrides else 2.0
    assert made.gains.kR == 4.5 and made.controller.lam == lam
