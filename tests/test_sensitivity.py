"""rmp study sensitivity: a seeded design, the same table for any worker count, failed samples
as rows with their reason, and resuming."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from rmp.config.compose import study_configs
from rmp.config.values import replaced
from rmp.studies.sensitivity.work import design, ranges
from tests.conftest import assert_provenance, assert_refused, run_rmp

# t_max below the ~9.4 s the default reference needs: those samples' references fail
FAST = [
    "sim.duration=2",
    "study.sensitivity.samples=4",
    "+study.sensitivity.ranges.reference.t_max=[2,20]",
]


def test_the_latin_hypercube_puts_one_sample_in_each_stratum_of_every_range():
    (cfg,) = study_configs(["experiment=exact", "study.sensitivity.samples=8"], "preconditioned")
    points = design(cfg)
    assert points.shape == (8, len(ranges(cfg)))
    for k, (low, high) in enumerate(ranges(cfg).values()):
        strata = np.floor((points[:, k] - low) / (high - low) * 8).astype(int)
        assert sorted(strata) == list(range(8))
    np.testing.assert_array_equal(design(cfg), points)  # seeded
    assert not np.array_equal(design(replaced(cfg, {"study.sensitivity.seed": 1})), points)


@pytest.mark.slow
def test_four_samples_are_the_same_for_any_workers_and_dask_and_a_failed_reference_is_a_row(tmp_path):
    from distributed import LocalCluster

    tables = {}
    for workers in (1, 2):
        out = tmp_path / f"w{workers}"
        run_rmp(["study", "sensitivity", "--quiet", "--workers", str(workers), "--out", str(out), *FAST])
        tables[workers] = (out / "sensitivity.csv").read_bytes()
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        dask = ["--executor", "dask", "--address", cluster.scheduler_address, "--out", str(tmp_path / "dask")]
        run_rmp(["study", "sensitivity", "--quiet", *dask, *FAST])
    assert tables[1] == tables[2] == (tmp_path / "dask" / "sensitivity.csv").read_bytes()
    out = tmp_path / "w1"
    samples = pd.read_csv(out / "sensitivity_samples.csv")
    assert len(samples) == 4 and list(samples["sample"]) == [0, 1, 2, 3]
    failed = samples[samples["status"] == "failed"]
    assert len(failed) and (failed["reference.t_max"] < 9).all()
    assert failed["reason"].str.contains("never reaches the end region").all()
    flown = samples[samples["status"] == "ok"]
    assert len(flown) and (flown["reference.t_max"] > 9).all()
    claims = pd.read_csv(out / "sensitivity.csv")
    assert set(claims["sample"]) == set(flown["sample"])
    per_sample = claims.groupby("sample").size()
    assert (per_sample == 2 * 2 * 2 * 6).all()  # 2 experiments x 2 gain sets x lambda 1, 5 x 6 measures
    assert claims["verdict"].isin(["better", "negligible", "tie", "worse", "failed", "unresolved"]).all()
    summary = pd.read_csv(out / "sensitivity_summary.csv")
    verdicts = ["better", "negligible", "tie", "worse", "failed"]
    shares = summary[[f"share_{v}" for v in verdicts]].sum(axis=1)
    np.testing.assert_allclose(shares, 1.0)
    assert (summary["samples"] == 4).all() and (summary["samples_flown"] == len(flown)).all()
    drivers = pd.read_csv(out / "sensitivity_drivers.csv")
    exact = drivers[drivers["experiment"] == "exact"]
    assert not exact["parameter"].str.startswith("alt_field.").any()  # null by construction: left out
    assert (drivers["p_holm"] >= drivers["p_value"]).all() and (drivers["p_bh"] >= drivers["p_value"]).all()
    assert (out / "figures" / "sensitivity.png").stat().st_size > 0
    assert_provenance(out, "study sensitivity")
    # resume: a lost sample is flown again, the others are read back; the table is the same
    (out / ".sensitivity" / "sample_00002.json").unlink()
    run_rmp(["study", "sensitivity", "--quiet", "--workers", "1", "--out", str(out), *FAST])
    assert (out / "sensitivity.csv").read_bytes() == tables[1]


@pytest.mark.parametrize(
    "override, fragment",
    [
        ("study.sensitivity.method=sobol", "needs a power of 2 samples; got 6"),
        (
            "+study.sensitivity.ranges.experiment.name=[1,2]",
            "'experiment.name' is not a real-valued config key",
        ),
        ("study.sensitivity.ranges={field:{v0:[0.7,0.3]}}", "must have low < high"),
        ("study.sensitivity.lams=[0]", "study.sensitivity.lams must list lambdas in (0, 1000]"),
    ],
)
def test_bad_sensitivity_input_is_refused_before_anything_flies(tmp_path, override, fragment):
    out = tmp_path / "out"
    assert_refused(
        ["study", "sensitivity", "--out", out, "study.sensitivity.samples=6", override], fragment, out
    )


@pytest.mark.slow
def test_the_study_on_jax_writes_numpys_table(tmp_path):
    """Samples of other fields and reference lengths, flown by a few padded jax programs in
    worker threads, give the numpy engine's claims: positions to 1e-9 m, the rest to 1e-8
    relative, the same verdicts."""
    from rmp.infra.executors import on_jax
    from rmp.studies.sensitivity.work import plan

    cfgs = study_configs(["study.sensitivity.samples=2"], "preconditioned")
    assert on_jax(plan(cfgs))  # threads, one compile per program
    args = ["study.sensitivity.samples=2", "sim.control_rate=250"]
    tables = {}
    for engine in ("numpy", "jax"):
        out = tmp_path / engine
        run_rmp(
            [
                "study",
                "sensitivity",
                "--quiet",
                "--out",
                str(out),
                *args,
                f"study.sensitivity.engine={engine}",
            ]
        )
        tables[engine] = pd.read_csv(out / "sensitivity.csv")
    numpy, jax = tables["numpy"], tables["jax"]
    assert len(numpy) == 2 * 2 * 2 * 2 * 6 and (numpy["verdict"] == jax["verdict"]).all()
    metres = numpy["measure"].str.startswith(("pos", "vel"))
    for column in ("base", "value", "diff"):
        gap = (numpy[column] - jax[column]).abs()
        assert gap[metres].max() <= 1e-9, column
        assert (gap[~metres] <= 1e-8 * numpy[column][~metres].abs().clip(lower=1.0)).all(), column
