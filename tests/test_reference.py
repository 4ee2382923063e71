"""The two references (Section V) and `rmp reference`."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from tests.conftest import assert_provenance, assert_refused, central_difference

CLEARANCE_MARGIN = 0.15  # both references keep at least 15 cm from every wall (docs/experiment.md)
P0 = np.array([0.5, -1.8, 1.0])
P_END = np.array([-0.75, 1.25, 1.0])


@pytest.mark.parametrize("name", ["field", "alt_field"])
def test_reference_starts_ends_and_stays_inside(curves, maze, name):
    curve = curves[name]
    np.testing.assert_allclose(curve.position(np.array(0.0)), P0, atol=1e-15)
    end = curve.position(np.array(curve.t_f))
    assert abs(end[1] - P_END[1]) < 1e-9  # on the end plane y = 5/4 ...
    assert np.linalg.norm(end - P_END) < 0.1  # ... within end_radius of p_tf
    before = curve.position(np.linspace(0, curve.t_f, 5000)[:-1])
    assert (before[:, 1] < P_END[1]).all()  # t_f is the first crossing
    assert maze.clearance(curve.position(np.linspace(0, curve.t_f, 5000))).min() > CLEARANCE_MARGIN


def _velocity_by_differences(curve, t):
    return central_difference(curve.position, t, 1e-2)


def test_exact_reference_is_an_integral_curve_of_X(curves, X):
    curve = curves["field"]
    t = np.linspace(0.05, curve.t_f - 0.05, 400)
    np.testing.assert_allclose(_velocity_by_differences(curve, t), X(curve.position(t)), rtol=0, atol=1e-8)


def test_inexact_reference_is_not_an_integral_curve_of_X(curves, X):
    curve = curves["alt_field"]
    t = np.linspace(0.05, curve.t_f - 0.05, 400)
    gap = np.linalg.norm(_velocity_by_differences(curve, t) - X(curve.position(t)), axis=-1)
    assert gap.max() > 0.1 and np.median(gap) > 0.01


@pytest.mark.parametrize("name", ["field", "alt_field"])
def test_sampled_derivatives_match_differences_of_lower_ones(curves, name):
    curve = curves[name]
    t = np.linspace(0.1, curve.t_f - 0.1, 200)
    ref = curve.sample(t)
    np.testing.assert_allclose(ref.v, _velocity_by_differences(curve, t), atol=1e-8)
    h = 1e-2
    for lower, higher, tol in (("v", "a", 1e-7), ("a", "jerk", 1e-6), ("jerk", "snap", 1e-4)):
        fd = central_difference(lambda s: getattr(curve.sample(s), lower), t, h)
        np.testing.assert_allclose(getattr(ref, higher), fd, atol=tol * max(1, np.abs(fd).max()))


def test_references_differ_as_section_5b_says(curves, maze):
    from rmp.output.tables import compare_references

    table = compare_references(curves["field"], curves["alt_field"], maze, 0.01).set_index("corridor")
    assert 0.2 < table.loc["all", "mean_abs_dx"] < 0.4 and 0.2 < table.loc["all", "mean_abs_dy"] < 0.4
    per = table.drop("all")
    assert per["mean_dist"].idxmax() == "2" and per["mean_path_gap"].idxmax() == "2"
    assert (per["max_snap_b"] > per["max_snap_a"]).all() and (per["max_jerk_b"] > per["max_jerk_a"]).all()


def test_nearest_distance_is_the_smallest_of_all_distances():
    from rmp.output.tables import nearest_distance

    rng = np.random.default_rng(5)
    points, path = rng.standard_normal((600, 2)), rng.standard_normal((700, 2))
    brute = np.linalg.norm(points[:, None] - path[None], axis=-1).min(axis=1)
    np.testing.assert_array_equal(nearest_distance(points, path, rows=64), brute)  # sqrt is monotone


def test_rmp_reference_writes_the_papers_csvs(tmp_path):
    from typer.testing import CliRunner

    from rmp.cli import app

    result = CliRunner().invoke(app, ["reference", "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    for name in ("trajectory.csv", "inexact_trajectory.csv"):
        frame = pd.read_csv(tmp_path / "data" / name)
        assert {"t", "q_ref_x", "q_ref_y", "q_ref_z"} <= set(frame.columns)
        assert frame["t"].iloc[0] == 0 and np.isfinite(frame.to_numpy()).all()
    quiver = pd.read_csv(tmp_path / "data" / "vector_field.csv")
    assert list(quiver.columns) == ["x", "y", "u", "v"] and len(quiver) > 100
    assert (tmp_path / "config.yaml").read_text().startswith("maze:")
    assert_provenance(tmp_path, "reference")
    for word in ("t_f", "path_length", "speed_min", "min_clearance"):
        assert word in result.output


@pytest.mark.parametrize(
    "override, fragment",
    [
        ("field.sigma=0", "field.sigma must be > 0"),
        ("alt_field.sigma=-1", "alt_field.sigma must be > 0"),
        ("field.saturation=0", "field.saturation must be > 0"),
        ("reference.p0=[0.5,1.0,1.0]", "reference.p0 = [0.5, 1.0, 1.0] is not inside the maze"),
        ("reference.t_max=3", "never reaches the end region within t_max = 3 s"),
        ("field.bogus=1", "unknown key 'field.bogus'"),
        ("field.blend=max", "field.blend must be one of normalized, sum"),
        ("field.gates=[[0,1]]", "field.gates must be a 3x2 array"),
    ],
)
def test_bad_reference_input_is_refused_and_nothing_written(tmp_path, override, fragment):
    out = tmp_path / "run"
    assert_refused(["reference", "--out", str(out), override], fragment, out)
