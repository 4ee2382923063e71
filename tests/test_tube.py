"""The field built from a reference (rmp.world.tube) and the references users have
(rmp.world.trajectory), against independent computations: an analytic circle, explicit Euler
on x' = X(x), central finite differences, the curvature of a circle."""

import numpy as np
import pytest

from rmp.errors import UserError
from rmp.world.trajectory import from_flat_outputs, through_samples, through_waypoints
from rmp.world.tube import TubeField, check_reach, misalignment, reach

R, W, Z = 1.2, 0.5, 1.0  # a circle of radius R flown at W rad/s at height Z


def circle_outputs(t: float) -> dict:
    """The flat outputs of the circle, by hand: x and four derivatives."""
    c, s = np.cos(W * t), np.sin(W * t)
    x = [np.array([R * c, R * s, Z])]
    for i in range(1, 5):  # d^i/dt^i (cos, sin) = W^i (cos, sin) turned by i quarter turns
        turned = np.array([np.cos(W * t + i * np.pi / 2), np.sin(W * t + i * np.pi / 2)])
        x.append(np.append(R * W**i * turned, 0.0))
    return dict(zip(("x", "x_dot", "x_ddot", "x_dddot", "x_ddddot"), x))


def circle(knot_dt: float = 0.05, turns: float = 0.8):
    return from_flat_outputs(circle_outputs, turns * 2 * np.pi / W, knot_dt, "circle")


def waypoints():
    times = [0.0, 2.0, 4.0, 6.0, 8.0]
    points = [[0, 0, 1], [1, 0.6, 1.1], [2, 0, 1.2], [3, -0.6, 1.1], [4, 0, 1]]
    return times, np.array(points, dtype=float), through_waypoints(times, points)


def test_hermite_trajectory_converges_to_its_flat_outputs_at_order_ten():
    t = np.linspace(0.0, circle().t_f, 997)
    exact = np.array([circle_outputs(s)["x"] for s in t])
    errors = [np.abs(circle(dt).position(t) - exact).max() for dt in (4.0, 2.0, 0.05)]
    assert errors[0] / errors[1] > 2**9  # degree 9: O(h^10)
    assert errors[2] < 1e-14


def test_waypoint_spline_passes_through_its_points_with_the_end_legs_velocity():
    times, points, traj = waypoints()
    assert np.abs(traj.position(np.array(times)) - points).max() < 1e-12
    ends = traj.sample(np.array([0.0, 8.0]))
    assert np.allclose(ends.v, [(points[1] - points[0]) / 2, (points[-1] - points[-2]) / 2], atol=1e-12)
    assert np.abs(ends.a).max() < 1e-10 and np.abs(ends.jerk).max() < 1e-9


def test_samples_spline_interpolates_and_keeps_yaw():
    t = np.linspace(0, 4, 41)
    p = np.stack([np.cos(t), np.sin(t), 0.1 * t], -1)
    traj = through_samples(t, p, yaw=t * 0.3)
    assert np.abs(traj.position(t) - p).max() < 1e-12
    ref = traj.sample(np.array([2.05]))
    assert np.allclose(ref.yaw[0], [0.3 * 2.05, 0.3, 0.0], atol=1e-9)
    assert np.allclose(ref.v[0], [-np.sin(2.05), np.cos(2.05), 0.1], atol=1e-6)


@pytest.mark.parametrize("make", [circle, lambda: waypoints()[2]], ids=["circle", "waypoints"])
def test_field_is_the_reference_velocity_on_the_reference(make):
    traj = make()
    field = TubeField.around(traj, 0.3, 2.0)
    t = traj.grid(0.01)
    v = traj.velocity(t)
    assert np.abs(np.asarray(field(traj.position(t))) - v).max() < 1e-12 * (1 + np.abs(v).max())
    assert misalignment(field, traj)[0] < 1e-6


def test_flying_the_field_retraces_the_reference_to_an_error_that_halves_with_the_step():
    _, _, traj = waypoints()
    field = TubeField.around(traj, 0.3, 2.0)

    def euler_error(h: float) -> float:
        p, worst = traj.position(np.array([0.0])), 0.0
        for k in range(1, int(round(traj.t_f / h)) + 1):
            p = p + h * np.asarray(field(p))
            worst = max(worst, np.abs(p - traj.position(np.array([k * h]))).max())
        return worst

    coarse, fine = euler_error(0.02), euler_error(0.01)
    assert fine < 3e-3
    assert 1.8 < coarse / fine < 2.2  # first order: the error is the step's, not the field's


def test_field_attracts_to_the_curve_along_its_normal():
    traj = circle()
    field = TubeField.around(traj, 0.3, 2.0)
    p = np.array([[R + 0.1, 0.0, Z]])  # 0.1 m outside the circle at t = 0
    X = np.asarray(field(p))[0]
    assert np.allclose(X, [-0.2, R * W, 0.0], atol=1e-9)  # -gain * offset + the velocity there


@pytest.mark.parametrize("engine", ["numpy", "jax"])
def test_jacobian_matches_central_differences(engine):
    traj = circle()
    field = TubeField.around(traj, 0.3, 2.0)
    rng = np.random.default_rng(3)
    t = rng.uniform(0.5, traj.t_f - 0.5, 6)
    p = traj.position(t) + rng.uniform(-0.15, 0.15, (6, 3))
    h = 1e-5
    fd = np.stack(
        [(np.asarray(field(p + h * e)) - np.asarray(field(p - h * e))) / (2 * h) for e in np.eye(3)], -1
    )
    if engine == "numpy":
        X, DX = field.with_jacobian(p)
    else:
        jax = pytest.importorskip("jax")
        jax.config.update("jax_enable_x64", True)
        DX = np.asarray(jax.vmap(jax.jacfwd(lambda q: field(q[None])[0]))(jax.numpy.asarray(p)))
        X = np.asarray(field(jax.numpy.asarray(p)))
    assert np.abs(np.asarray(X) - np.asarray(field(p))).max() < 1e-12
    assert np.abs(np.asarray(DX) - fd).max() < 1e-7


def test_reach_of_a_circle_is_its_radius_and_a_wider_tube_is_refused():
    traj = circle(turns=1.0)  # closed: the tube wraps across the seam, with no extension
    field = TubeField.around(traj, 1.5, 2.0)
    assert reach(field).local == pytest.approx(R, rel=1e-6)  # |v|^2/|a| = (R W)^2 / (R W^2)
    with pytest.raises(UserError, match=r"field.radius = 1.5 m is not below the reference's reach"):
        check_reach(field)
    check_reach(TubeField.around(traj, 1.0, 2.0))


def test_a_self_crossing_reference_is_refused():
    t = np.linspace(0, 2 * np.pi, 200)
    figure_eight = np.stack([np.sin(t), np.sin(t) * np.cos(t), np.ones_like(t)], -1)
    traj = through_samples(t, figure_eight)
    with pytest.raises(UserError, match=r"passes .* m from itself"):
        check_reach(TubeField.around(traj, 0.1, 2.0))


def test_inside_is_the_tube():
    traj = circle()
    field = TubeField.around(traj, 0.3, 2.0)
    p = np.array([[R + 0.25, 0.0, Z], [R + 0.35, 0.0, Z], [R, 0.0, Z + 0.29]])
    assert field.inside(p).tolist() == [True, False, True]


@pytest.mark.parametrize("turns", [1.0, 2.0])
def test_every_point_of_a_closed_or_retraced_reference_projects_onto_itself(turns):
    """The reference itself lies in its tube at distance 0: a closed curve (whole turns, its
    path wrapped across the seam) and one flown more than once. Regression: the search's
    sample at the wrapped path's first knot ties with the same point inside the path, and
    Newton from there was clipped at the end: the reference 'left' its own tube."""
    traj = circle(0.02, turns)
    field = TubeField.around(traj, 0.3, 2.0)
    t = traj.grid(0.002)
    _, _, distance = field.nearest(traj.position(t))
    assert distance.max() < 1e-9
    assert field.inside(traj.position(t)).all()


WAYPOINTS = ["trajectory=waypoints", "field=tube", "experiment.initial.offset=[0,0,0]", "sim.duration=1"]


@pytest.mark.parametrize(
    "overrides, fragment",
    [
        (["trajectory.times=[0,2,2,6,8]"], "trajectory.times must increase; times[2] = 2 follows 2"),
        (["field.radius=0"], "field.radius must be > 0"),
        (["field.radius=5"], "is not below the reference's reach"),
        (["experiment.initial.offset=[0,0,0.5]"], "outside the tube of field.radius ="),
        (["field=maze", "controller=preconditioned"], "field does not fit the reference"),
        (["trajectory=maze", "controller=preconditioned"], "field=tube builds X around a trajectory"),
        (["experiment=inexact"], "experiment=inexact flies the maze's other curve"),
    ],
    ids=["times", "zero-radius", "reach", "start-outside", "misaligned", "tube-on-maze", "inexact"],
)
def test_bad_trajectory_input_is_one_line(tmp_path, overrides, fragment):
    from tests.conftest import assert_refused

    out = tmp_path / "o"
    assert_refused(["simulate", *WAYPOINTS, *overrides, "--out", out], fragment, out)


def test_csv_with_too_few_rows_is_one_line(tmp_path):
    from tests.conftest import assert_refused

    path = tmp_path / "path.csv"
    path.write_text("t,x,y,z\n" + "".join(f"{k},{k},0,1\n" for k in range(5)))
    out = tmp_path / "o"
    args = ["simulate", "trajectory=csv", f"trajectory.path={path}", "field=tube", "--out", out]
    assert_refused(args, "has 5 rows; the spline of degree 7 needs at least 8", out)


def test_a_flight_that_leaves_the_tube_fails_with_that_reason():
    from rmp.config.compose import compose
    from rmp.flights.experiment import Experiment

    overrides = ["controller=preconditioned", "field.radius=0.05", "experiment.initial.offset=[0.04,0,0]"]
    exp = Experiment.build(compose([*WAYPOINTS, *overrides, "sim.engine=numpy", "sim.duration=8"]))
    result = exp.fly(gains=[[1.0, 1.0, 0.5, 1.0]], record=False)  # weak gains: the error outgrows 5 cm
    assert str(result.status[0]) == "left_field", result.message[0]
    assert "tube of radius 0.05 m" in result.message[0]
    assert np.isfinite(result.metrics["pos_rms"][0])


def test_the_paper_reference_as_a_tube_field_gives_the_paper_flight_back():
    """The maze's integral curve read as a trajectory (its flat outputs every 20 ms) and its tube
    field: the reference to 1e-10 m, X along it the maze field's to the integral curve's own
    solver tolerance, and the Euclidean flight the paper's to 1e-10 m."""
    from dataclasses import replace

    from rmp.config.compose import compose
    from rmp.flights.experiment import Experiment

    paper = Experiment.build(compose(["experiment=exact", "controller=euclidean", "sim.engine=numpy"]))
    curve = paper.curve

    def update(t: float) -> dict:
        r = curve.sample(np.array([min(t, curve.t_f)]))
        return {"x": r.p[0], "x_dot": r.v[0], "x_ddot": r.a[0], "x_dddot": r.jerk[0], "x_ddddot": r.snap[0]}

    traj = from_flat_outputs(update, curve.t_f, 0.02, "the maze's integral curve")
    t = np.linspace(0.0, curve.t_f, 2001)
    assert np.abs(traj.position(t) - curve.position(t)).max() < 1e-10
    tube = TubeField.around(traj, 0.15, 2.0)
    assert check_reach(tube).radius < 0.2  # the corridor's turn limits it (0.168 m)
    on = traj.position(t)
    assert np.abs(np.asarray(tube(on)) - np.asarray(paper.field(on))).max() < 1e-8
    a, b = paper.fly(record=True), replace(paper, curve=traj).fly(record=True)
    assert np.abs(a.series.e_q - b.series.e_q).max() < 1e-10


def test_lee_heading_frame_and_its_derivatives():
    """R_d from the yaw (controller.heading=yaw): in SO(3), b3 along nu, b1 in the plane of b3 and
    (cos psi, sin psi, 0), R_z(psi) at hover; R_d' and R_d'' against central differences."""
    from rmp.control.controller import desired_attitude

    def nu(t):
        return np.array([[0.3 * np.sin(t), -0.2 * t, 9.0 + 0.1 * t**2]])

    def dnu(t):
        return np.array([[0.3 * np.cos(t), -0.2, 0.2 * t]])

    def ddnu(t):
        return np.array([[-0.3 * np.sin(t), 0.0, 0.2]])

    def yaw(t):
        return np.array([[0.3 + 0.5 * t + 0.2 * t**2, 0.5 + 0.4 * t, 0.4]])

    def frame(t):
        return desired_attitude(nu(t), np.eye(3)[None], dnu(t), ddnu(t), yaw=yaw(t))

    t, h = 0.7, 1e-5
    R, dR, ddR = frame(t)
    assert np.allclose(R[0].T @ R[0], np.eye(3), atol=1e-14) and np.linalg.det(R[0]) > 0
    assert np.allclose(R[0][:, 2], nu(t)[0] / np.linalg.norm(nu(t)), atol=1e-15)
    psi = yaw(t)[0, 0]
    heading = np.array([np.cos(psi), np.sin(psi), 0.0])
    assert abs(np.cross(R[0][:, 2], heading) @ R[0][:, 0]) < 1e-14  # b1 in span(b3, heading)
    assert R[0][:, 0] @ heading > 0
    assert np.allclose(dR, (frame(t + h)[0] - frame(t - h)[0]) / (2 * h), atol=1e-8)
    assert np.allclose(ddR, (frame(t + h)[1] - frame(t - h)[1]) / (2 * h), atol=1e-8)
    hover = desired_attitude(np.array([[0, 0, 9.81]]), np.eye(3)[None], yaw=np.array([[psi, 0, 0]]))[0][0]
    c, s = np.cos(psi), np.sin(psi)
    assert np.allclose(hover, [[c, -s, 0], [s, c, 0], [0, 0, 1]], atol=1e-15)


def test_references_of_another_trajectory_are_not_reused():
    from rmp.config.compose import compose
    from rmp.infra.runs import same_references

    circle, ellipse = (
        compose(["trajectory=circle", "field=tube"]),
        compose(["trajectory=lissajous", "field=tube"]),
    )
    assert same_references(circle, compose(["trajectory=circle", "field=tube", "gains.kq=3"]))
    assert not same_references(circle, ellipse)


def test_a_study_of_a_trajectory_flies_its_one_experiment():
    from rmp.config.compose import study_configs

    assert [
        c.experiment.name for c in study_configs(["trajectory=circle", "field=tube"], "preconditioned")
    ] == ["exact"]
    assert [c.experiment.name for c in study_configs([], "preconditioned")] == ["exact", "inexact"]
