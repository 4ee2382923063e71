"""The paired ablation (rmp compare): tie band, pairing, lambda = 0 twin, the command."""

from __future__ import annotations

import numpy as np
import pytest

from rmp.config.compose import compose
from rmp.config.values import replaced
from rmp.control.laws import GAIN_KEYS
from rmp.errors import UserError
from rmp.flights.experiment import Experiment, fly
from rmp.infra import traces as tr
from rmp.infra import verdicts as vd
from rmp.studies.compare import work as cp
from tests.conftest import assert_provenance, assert_refused

SHORT = ["sim.duration=1.0", "compare.lams=[1]", "compare.tensors=[exact]"]


def test_slow_root_and_fitted_decay_rate():
    for kq, kv in ((5.75, 7.525), (5.75, 2.575), (20.0, 0.1)):
        roots = np.roots([1.0, kv, kq])
        assert tr.slow_rate(kq, kv) == pytest.approx(-roots.real.max())
    t = np.arange(0, 6, 0.002)
    assert tr.decay_rate(t, 0.3 * np.exp(-0.86 * t), (2.0, 5.0)) == pytest.approx(0.86)
    assert np.isnan(tr.decay_rate(t[t < 4], np.exp(-t[t < 4]), (2.0, 5.0)))  # stopped before the window ends


def _trace(pos, lam, gains=(1.0, 2.0, 3.0, 4.0), status="ok", period=0.01, refine=1):
    """A flight with ||e_q|| = pos and ||e_v|| = pos / 2 at its samples, a unit input, and two
    corridors; at ``refine`` times the rate when refine > 1 (one sample per period here)."""
    pos = np.asarray(pos, dtype=float)
    n = len(pos)
    ones = np.ones(n)
    return tr.Trace(
        "exact", "exact", lam, gains, refine, status, status, status == "ok", status,
        np.arange(n) * period, period / refine, 3.0,
        ones, pos**2, (pos / 2) ** 2, ones * refine, pos, ones, pos, pos / 2, ones,
        np.repeat([1, 2], [n // 2, n - n // 2]),
    )  # fmt: skip


def _settings(*overrides):
    return vd.settings(compose(["controller=preconditioned", *overrides]))


def test_pairing_splits_transient_and_rest_and_judges_each():
    """A flight whose error is half its lambda = 0 twin's until the twin falls below 1 cm, and
    equal after (lower by 1e-9): better in the transient, tied in the rest under the fixed
    band; a truncated flight is failed on tracking and effort."""
    t = np.arange(0, 6, 0.01)
    base = 0.2 * np.exp(-t)
    split = t[np.argmax(base < 0.01)]
    pre = np.where(t < split, 0.5 * base, base - 1e-9)
    sets = {"exact": {"g": [1.0, 2.0, 3.0, 4.0]}}
    s = _settings("compare.band=fixed")
    tabs = vd.tables([_trace(base, 0.0), _trace(pre, 1.0)], {}, sets, s)
    rows = tabs["paired"][tabs["paired"]["measure"] == "pos_rms"].set_index("segment")
    assert rows.loc["transient", "verdict"] == "better" and rows.loc["transient", "share_better"] == 1.0
    assert rows.loc["rest", "verdict"] == "tie" and rows.loc["rest", "share_tie"] == 1.0
    assert rows.loc["rest", "split_time"] == pytest.approx(split)
    assert rows.loc["all", "value"] < rows.loc["all", "base"]
    assert rows.loc["all", "base"] == pytest.approx(np.sqrt(np.mean(base**2)), rel=1e-12)
    assert rows.loc["corridor 1", "t_to"] < rows.loc["corridor 2", "t_from"]
    effort = tabs["paired"].query("measure == 'u2_l2' and segment == 'all'").iloc[0]
    assert effort["base"] == pytest.approx((len(t) - 1) * 0.01 + 0.01) and effort["verdict"] == "tie"
    (v,) = tabs["verdicts"].itertuples()
    assert (v.tracking, v.effort, v.outcome) == ("better", "tie", "better")
    failed = vd.tables([_trace(base, 0.0), _trace(pre[:100], 1.0, status="collided")], {}, sets, s)["paired"]
    assert set(failed.loc[failed["measure"] != "success", "verdict"]) == {"failed"}
    assert failed["t_to"].max() == pytest.approx(0.99)


def test_the_sum_band_adds_both_flights_errors():
    """compare.band=sum: each flight again at 4x the rate, its error ||e_q|| shifted by a known
    amount: the band of ΔRMS is the sum of both flights' Richardson errors, and a difference
    below it ties."""
    t = np.arange(0, 6, 0.01)
    base, pre = 0.2 * np.exp(-t), 0.2 * np.exp(-t) - 2e-5
    sets = {"exact": {"g": [1.0, 2.0, 3.0, 4.0]}}
    s = _settings("compare.band=sum", "compare.refine=4")
    fine = {t_.key: t_ for t_ in (_trace(base + 3e-5, 0.0, refine=4), _trace(pre - 1e-5, 1.0, refine=4))}
    tabs = vd.tables([_trace(base, 0.0), _trace(pre, 1.0)], fine, sets, s)
    row = tabs["paired"].query("measure == 'pos_rms' and segment == 'all'").iloc[0]
    rms = lambda x: np.sqrt(np.mean(x**2))  # noqa: E731
    expected = (abs(rms(pre) - rms(pre - 1e-5)) + abs(rms(base) - rms(base + 3e-5))) * 4 / 3
    assert row["band"] == pytest.approx(expected + 1e-9 * rms(base), rel=1e-9)
    assert abs(row["diff"]) < row["band"] and row["verdict"] == "tie"
    runs = tabs["runs"].set_index("lam")
    assert runs.loc[1.0, "pos_rms_error"] == pytest.approx(abs(rms(pre) - rms(pre - 1e-5)) * 4 / 3)
    fine[(*_trace(pre, 1.0).key,)] = _trace(pre[:300] - 1e-5, 1.0, refine=4, status="collided")
    unresolved = vd.tables([_trace(base, 0.0), _trace(pre, 1.0)], fine, sets, s)["verdicts"]
    assert unresolved.iloc[0]["outcome"] == "unresolved"


def test_the_paired_band_is_the_differences_own_error_whole_flight_and_per_sample():
    """Both flights' ||e_q|| shifted at the finer rate by nearly the same amount (errors that
    move together): the paired band of ΔRMS is |d - d_fine| 4/3, the difference is clear where
    the sum band (the earlier default) would tie it, and per sample the same holds."""
    t = np.arange(0, 6, 0.01)
    base, pre = 0.2 * np.exp(-t) + 1e-3, 0.2 * np.exp(-t) + 1e-3 - 2e-5
    sets = {"exact": {"g": [1.0, 2.0, 3.0, 4.0]}}
    fine = {t_.key: t_ for t_ in (_trace(base - 3e-5, 0.0, refine=4), _trace(pre - 3.1e-5, 1.0, refine=4))}
    rms = lambda x: np.sqrt(np.mean(x**2))  # noqa: E731
    d, d_fine = rms(pre) - rms(base), rms(pre - 3.1e-5) - rms(base - 3e-5)
    judged = {}
    for mode in ("paired", "sum"):
        settings = _settings(f"compare.band={mode}", "compare.practical=0")  # the band alone
        tabs = vd.tables([_trace(base, 0.0), _trace(pre, 1.0)], fine, sets, settings)
        judged[mode] = tabs["paired"].query("measure == 'pos_rms' and segment == 'all'").iloc[0]
    row = judged["paired"]
    assert row["band"] == pytest.approx(abs(d - d_fine) * 4 / 3 + 1e-9 * rms(base), rel=1e-9)
    assert row["diff_fine"] == pytest.approx(d_fine) and row["diff_extrapolated"] == pytest.approx(
        (4 * d_fine - d) / 3
    )
    assert (row["verdict"], judged["sum"]["verdict"]) == ("better", "tie")
    assert row["share_better"] == 1.0 and judged["sum"]["share_tie"] == 1.0


def test_the_lambda_zero_flight_is_the_euclidean_laws_exactly():
    """Exactly: T vanishes with mu. On the numpy engine, where both laws run the same operations;
    under jax the two laws compile to different programs (equal to rounding)."""
    cfg = compose(["experiment=exact", "controller=preconditioned", "sim.engine=numpy", *SHORT])
    work = [task for task in cp.plan([cfg]) if task["refine"] == 1]
    (task,) = work
    result, _ = cp.run_task(task)
    euclid = fly(
        compose(["experiment=exact", "controller=euclidean", "sim.engine=numpy", "sim.duration=1.0"])
    )
    twin = cp.flown_result(
        work, {0: result}, "exact", [float(euclid.gains.__dict__[k][0]) for k in GAIN_KEYS], 0.0, None
    )
    for name in ("p", "R", "Omega", "f", "tau"):
        np.testing.assert_array_equal(getattr(twin.series, name), getattr(euclid.series, name))
    pre = cp.flown_result(work, {0: result}, "exact", task["sets"]["preconditioned"], 1.0, "exact")
    assert np.abs(pre.series.p - twin.series.p).max() > 0  # lambda = 1 does fly another law


def test_a_batch_flown_wider_keeps_its_runs():
    """On jax every batch flies as wide as the widest (its last run repeated, the repeats
    dropped), so that the ablation's batches share programs: the same runs come back, equal to
    rounding (another width is another program)."""
    cfg = compose(["experiment=exact", "controller=preconditioned", *SHORT[:2]])
    work = cp.plan([cfg])
    assert {t["width"] for t in work} == {max(len(t["lams"]) for t in work)}
    task = [t for t in work if t["refine"] == 1][0]
    task = task | {k: task[k][-4:] for k in ("gains", "lams", "tensors")}  # as_printed among them
    narrow, _ = cp.run_task(task | {"width": 0})
    wide, _ = cp.run_task(task | {"width": 40})  # flown in a batch of 64, not of 4
    assert len(wide.status) == len(task["lams"])
    np.testing.assert_array_equal(wide.status, narrow.status)
    np.testing.assert_array_equal(wide.gains.kR, narrow.gains.kR)
    np.testing.assert_allclose(wide.series.p, narrow.series.p, rtol=0, atol=1e-9)
    for name, values in narrow.metrics.items():
        np.testing.assert_allclose(wide.metrics[name], values, rtol=1e-9, err_msg=name)
    numpy = cp.plan([compose(["experiment=exact", "controller=preconditioned", "sim.engine=numpy", *SHORT])])
    assert all(t["width"] == 0 for t in numpy)  # numpy flies no repeats


@pytest.mark.parametrize("engine", ["jax", "numpy"])
def test_both_tensor_forms_fly_in_one_batch_as_each_alone(engine):
    """The ablation flies both forms of T in one batch (per run, an argument of one program):
    each run is the flight of a batch of its form alone, to rounding (another batch is another
    program), with the same status; the printed form does fly another law."""
    cfg = compose(["experiment=exact", "controller=preconditioned", f"sim.engine={engine}", *SHORT])
    gains = np.array([[5.75, 5.75, 5.05, 5.05], [3.0, 8.0, 6.0, 4.0]] * 2)
    lam = np.array([2.0, 5.0, 2.0, 5.0])
    experiment = Experiment.build(cfg)
    mixed = experiment.fly(gains, record=True, lam=lam, tensor=["exact", "exact", "as_printed", "as_printed"])
    for form, runs in (("exact", slice(0, 2)), ("as_printed", slice(2, 4))):
        alone = Experiment.build(replaced(cfg, {"controller.tensor": form})).fly(
            gains[runs], record=True, lam=lam[runs]
        )
        np.testing.assert_array_equal(mixed.status[runs], alone.status)
        np.testing.assert_allclose(mixed.series.p[runs], alone.series.p, rtol=0, atol=1e-9)
        np.testing.assert_allclose(mixed.metrics["u2_l2"][runs], alone.metrics["u2_l2"], rtol=1e-9)
    assert np.abs(mixed.series.p[2:] - mixed.series.p[:2]).max() > 1e-6
    with pytest.raises(UserError, match="tensor: one of exact, as_printed per run"):
        experiment.fly(gains, lam=lam, tensor=["exact", "printed", "exact", "exact"])


def test_rmp_compare_writes_its_files_and_a_computed_verdict(tmp_path):
    from typer.testing import CliRunner

    from rmp.cli import app

    out = tmp_path / "cmp"
    result = CliRunner().invoke(
        app, ["compare", "experiment=inexact", *SHORT, "--workers", "1", "--out", str(out)]
    )
    assert result.exit_code == 0, result.output
    for name in (*cp.FILES.values(), "COMPARE.md", "config_inexact.yaml", "figures/compare_lambda.png"):
        assert (out / name).is_file(), name
    assert assert_provenance(out, "compare")["config_files"] == ["config_inexact.yaml"]
    tail = result.stdout.strip().splitlines()
    start = next(i for i, line in enumerate(tail) if line.startswith("Summary:"))
    assert len(tail) - start <= 8 and "COMPARE.md" in tail[-1], tail[start:]  # the one-minute answer
    assert max(len(line) for line in tail[start:]) <= 100
    import pandas as pd

    paired = pd.read_csv(out / cp.FILES["paired"])
    whole = paired[(paired["segment"] == "all") & (paired["lam"] == 1.0)]
    assert set(whole["gain_set"]) == {"euclidean", "preconditioned"}
    assert set(whole["measure"]) == {"pos_rms", "vel_rms", "pos_settled", "u2_l2", "u2_peak", "success"}
    text = (out / "COMPARE.md").read_text()
    words = {"better": "better", "tie": "tied", "worse": "worse", "negligible": "negligible"}
    for r in whole[whole["measure"] == "pos_rms"].itertuples():  # each table cell is the CSV's number
        assert f"{1000 * r.diff:+.2f} mm ({words[r.verdict]})" in text
    for r in whole[whole["verdict"].isin(["better", "worse", "negligible"])].itertuples():  # each sentence's
        if r.measure == "pos_rms":
            assert f"by {1000 * abs(r.diff):.2g} mm ({100 * abs(r.rel_diff):.2g} %)" in text, r
        if r.measure == "u2_l2":
            rel = 100 * abs(r.rel_diff)  # whole per cents from 10 %, else two significant digits
            said = f"{rel:.0f}" if rel >= 10 else f"{rel:.2g}" if rel >= 1e-3 else f"{rel:.1e}"
            assert f"by {said} % ({r.base:.3g} → {r.value:.3g})" in text, r
    runs = pd.read_csv(out / cp.FILES["runs"])
    assert (runs["pos_rms_error"] > 0).all() and (runs["status_fine"] == "ok").all()
    values = ["base", "value", "diff", "band"]
    assert paired[values].notna().all().all() and np.isfinite(paired[values]).all().all()


@pytest.mark.parametrize(
    "override, fragment",
    [
        ("compare.lams=[-1]", "compare.lams"),
        ("compare.lams=[]", "compare.lams"),
        ("compare.tensors=[exact,wrong]", "compare.tensors"),
        ("compare.gain_sets=[mine]", "compare.gain_sets"),
        ("controller=euclidean", "controller=preconditioned"),
    ],
)
def test_bad_compare_input_is_refused_and_nothing_written(tmp_path, override, fragment):
    out = tmp_path / "cmp"
    assert_refused(["compare", override, "--out", str(out)], fragment, out)
