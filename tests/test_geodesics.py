"""g_lambda-geodesics (rmp study geodesics): the geodesic equation against Christoffel symbols
computed from the metric alone, straight lines where the metric is flat or constant, the
conserved energy, distances to integral curves with a closed form, and the study's files."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from rmp.config.compose import compose
from rmp.flights.experiment import build_field, build_maze
from rmp.geometry.metric import christoffel_difference, reward_metric
from rmp.world.fields import CoordinateField
from rmp.world.geodesics import (
    distance_to_polyline,
    geodesic,
    geodesic_acceleration,
    initial_velocity,
    integral_curve_polyline,
)
from tests.conftest import assert_refused, run_rmp


@pytest.fixture(scope="module")
def maze_field():
    cfg = compose([])
    maze = build_maze(cfg)
    return cfg, maze, build_field(cfg, "field", maze)


def _complex_metric(field, lam):
    """g_lambda at complex points (the complex-step Christoffel symbols need them)."""

    def metric(q):
        X = np.stack(np.broadcast_arrays(*field.components(q[..., 0], q[..., 1], q[..., 2])), -1)
        return reward_metric(np.eye(3), lam * X)

    return metric


@pytest.mark.parametrize("lam", [0.5, 10.0, 300.0])
def test_the_geodesic_equation_is_minus_the_christoffel_symbols_of_g_lambda(maze_field, rng, lam):
    cfg, _, field = maze_field
    p = np.asarray(cfg.reference.p0) + 0.2 * rng.normal(size=(20, 3))
    v = rng.normal(size=(20, 3))
    christoffel = christoffel_difference(_complex_metric(field, lam), p, v, v)
    a = geodesic_acceleration(field, lam, p, v)
    assert np.abs(a + christoffel).max() <= 1e-10 * np.abs(christoffel).max()


def test_a_geodesic_matches_one_flown_from_the_christoffel_symbols(rng):
    """The whole path: an independent solve_ivp of gamma'' = -Gamma(gamma', gamma'), Gamma by
    complex steps of the metric, on a field that bends and stretches."""
    from scipy.integrate import solve_ivp

    field = CoordinateField(lambda x, y, z: (1.0 + 0.3 * np.sin(y), 0.5 * np.cos(x) - 0.2 * z, 0.1 * x * y))
    lam, p0, v0 = 3.0, np.array([0.1, -0.2, 0.3]), np.array([0.6, 0.8, 0.0])
    path = geodesic(field, lam, p0, v0, length=1.0, spacing=0.05)
    metric = _complex_metric(field, lam)

    def rhs(_t, y):
        return np.concatenate(
            [y[3:], -christoffel_difference(metric, y[None, :3], y[None, 3:], y[None, 3:])[0]]
        )

    oracle = solve_ivp(rhs, (0, path.t[-1]), np.concatenate([p0, v0]), method="Radau", rtol=1e-11, atol=1e-12)
    assert np.abs(oracle.y[:3, -1] - path.p[-1]).max() < 1e-7
    assert path.end == "length" and abs(path.s[-1] - 1.0) < 1e-9


def test_lambda_zero_gives_straight_lines_at_unit_speed(maze_field):
    cfg, maze, field = maze_field
    p0 = np.asarray(cfg.reference.p0)
    v0 = initial_velocity(field, p0, 30.0)
    path = geodesic(field, 0.0, p0, v0, length=2.0, spacing=0.02, clearance=maze.clearance)
    assert np.abs(path.p - (p0 + path.s[:, None] * v0)).max() < 1e-12
    assert path.end == "left_maze" and maze.clearance(path.p[-1][None])[0] == pytest.approx(0, abs=1e-9)


@pytest.mark.parametrize("lam", [1.0, 100.0])
def test_g_lambda_of_the_velocity_is_conserved(maze_field, lam):
    cfg, maze, field = maze_field
    p0 = np.asarray(cfg.reference.p0)
    path = geodesic(field, lam, p0, initial_velocity(field, p0, 60.0), 1.5, 0.01, clearance=maze.clearance)
    assert np.abs(path.energy / path.energy[0] - 1).max() < 1e-8


@pytest.mark.parametrize("angle", [0.0, 25.0, 90.0])
def test_in_a_constant_field_distances_to_the_integral_line_are_s_sin_angle(angle):
    """X constant: g_lambda is constant, its geodesics are straight, the integral curve is the
    line through the start along X, and the distance at arc length s is s sin(angle)."""
    field = CoordinateField(lambda x, y, z: (0.3 + 0 * x, 0.4 + 0 * y, 0 * z))
    p0 = np.array([0.0, 0.0, 1.0])
    v0 = initial_velocity(field, p0, angle)
    assert v0 @ np.array([0.6, 0.8, 0.0]) == pytest.approx(np.cos(np.radians(angle)))
    assert v0[2] == pytest.approx(0.0) and np.linalg.norm(v0) == pytest.approx(1.0)
    path = geodesic(field, 50.0, p0, v0, length=1.0, spacing=0.1)
    curve = integral_curve_polyline(field, p0, 3.0, 1e-3)
    distance = distance_to_polyline(path.p, curve)
    assert np.abs(distance - path.s * np.sin(np.radians(angle))).max() < 1e-9


def _study(tmp_path, workers):
    out = tmp_path / f"g{workers}"
    args = ["study", "geodesics", "--workers", str(workers), "--out", str(out)]
    args += ["study.geodesics.lams=[0,30]", "study.geodesics.starts=2", "study.geodesics.angles=[0,90]"]
    return out, run_rmp(args + ["study.geodesics.length=0.4", "study.geodesics.spacing=0.05"])


def test_the_study_writes_its_tables_and_figure_the_same_for_any_workers(tmp_path):
    out, text = _study(tmp_path, 1)
    table = pd.read_csv(out / "geodesics.csv")
    assert len(table) == 2 * 2 * 2 and not table.isna().any().any()
    summary = pd.read_csv(out / "geodesics_summary.csv")
    assert set(summary["lam"]) == {0, 30} and (summary["starts"] == 2).all()
    assert (out / "figures" / "geodesics.png").is_file()
    assert "kept to" in text and "starting along X" in text
    other, _ = _study(tmp_path, 2)
    for name in ("geodesics.csv", "geodesic_paths.csv", "geodesic_curves.csv", "geodesics_summary.csv"):
        assert (out / name).read_bytes() == (other / name).read_bytes(), name


def test_bad_geodesic_settings_are_refused(tmp_path):
    out = tmp_path / "bad"
    assert_refused(
        ["study", "geodesics", "--out", out, "study.geodesics.angles=[200]"], "study.geodesics.angles", out
    )
    assert_refused(
        ["study", "geodesics", "--out", out, "study.geodesics.lams=[-1]"], "study.geodesics.lams", out
    )
