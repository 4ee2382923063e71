"""rmp's laws on rotorpy's multirotor (docs/vehicle.md): the command mapping against rotorpy's
own dynamics, the maze as a rotorpy World, tracking bounds from first-order arguments, rotorpy's
SE3Control as the peer Lee controller, and plant=rotorpy through rmp."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("rotorpy")

from rotorpy.controllers.quadrotor_control import SE3Control  # noqa: E402
from rotorpy.estimators.nullestimator import NullEstimator  # noqa: E402
from rotorpy.sensors.external_mocap import MotionCapture  # noqa: E402
from rotorpy.sensors.imu import Imu  # noqa: E402
from rotorpy.simulate import simulate  # noqa: E402
from rotorpy.trajectories.circular_traj import ThreeDCircularTraj  # noqa: E402
from rotorpy.vehicles.hummingbird_params import quad_params  # noqa: E402
from rotorpy.vehicles.multirotor import Multirotor  # noqa: E402
from rotorpy.wind.default_winds import NoWind  # noqa: E402
from rotorpy.world import World  # noqa: E402
from scipy.spatial.transform import Rotation  # noqa: E402

from rmp import api  # noqa: E402
from rmp.errors import UserError  # noqa: E402
from rmp.sim.multirotor import GRAVITY, HEADING, maze_world, vehicle_params  # noqa: E402
from rmp.world.body import Body  # noqa: E402

J_MODEL = np.array([0.082, 0.0845, 0.1377])  # conf/body/pounds.yaml
PERIOD = 0.002
INSIDE = np.array([0.5, -1.5, 1.0])  # in the first corridor, where X is the maze's


def _state(rng, tilt=0.05):
    q = (Rotation.from_rotvec([0, 0, HEADING]) * Rotation.from_rotvec(rng.uniform(-tilt, tilt, 3))).as_quat()
    return {
        "x": INSIDE + rng.uniform(-0.1, 0.1, 3),
        "v": rng.uniform(-0.3, 0.3, 3),
        "q": q,
        "w": rng.uniform(-0.2, 0.2, 3),
        "wind": np.zeros(3),
        "rotor_speeds": np.full(4, 500.0),
    }


def _flat(rng):
    keys = ("x", "x_dot", "x_ddot", "x_dddot", "x_ddddot")
    flat = {k: rng.uniform(-0.2, 0.2, 3) for k in keys} | {"yaw": HEADING, "yaw_dot": 0.0}
    return flat | {"x": INSIDE + flat["x"]}


@pytest.mark.parametrize("law", ["euclidean", "preconditioned"])
def test_vehicle_accelerations_are_the_models(law):
    """With the rotors at the speeds rotorpy allocates for the adapter's command (aerodynamics
    off), rotorpy's own equations of motion give the model's accelerations under the law's input
    (rmp.control.controller.control, gravity fed back): p'' = f R e3 - g e3 with
    f = clip((nu + g e3) . R e3), and Omega' = J^-1 (J Omega x Omega + tau), written out here."""
    from rmp.control.controller import control, initial_memory
    from rmp.sim.multirotor import reference_of, state_of

    rng = np.random.default_rng(3)
    for _ in range(5):
        controller = api.rotorpy_controller(quad_params, f"controller={law}")  # no memory of another state
        state, flat = _state(rng), _flat(rng)
        x, ref = state_of(state), reference_of(flat)
        if controller.ctrl.law.needs_field_at_reference:
            X, DX = controller.ctrl.field.with_jacobian(ref.p[None])
            ref = type(ref)(ref.t, ref.p, ref.v, ref.a, ref.jerk, ref.snap, X[0], DX[0])
        ctrl, gains = controller.ctrl, controller.gains
        law_cmd = control(ctrl, x, ref, gains, initial_memory(ctrl, x, ref, gains))[0]
        command = controller.update(0.0, state, flat)
        vehicle = Multirotor(quad_params, state, control_abstraction="cmd_ctbm", aero=False)
        speeds = vehicle.get_cmd_motor_speeds(state, command)
        np.testing.assert_allclose(command["cmd_motor_speeds"], speeds, rtol=1e-12)  # rmp's allocation
        assert np.all((speeds > quad_params["rotor_speed_min"]) & (speeds < quad_params["rotor_speed_max"]))
        s_dot = vehicle._s_dot_fn(0.0, Multirotor._pack_state(state | {"rotor_speeds": speeds}), speeds)
        R, w = Rotation.from_quat(state["q"]).as_matrix(), state["w"]
        limits = (
            ctrl.saturation.f_min,
            ctrl.saturation.f_max,
        )  # the rotors' (rmp.sim.multirotor.thrust_limits)
        f = np.clip((law_cmd.nu[0] + GRAVITY * np.array([0, 0, 1])) @ R[:, 2], *limits)
        np.testing.assert_allclose(law_cmd.input.f[0], f, rtol=1e-12)
        np.testing.assert_allclose(s_dot[3:6], f * R[:, 2] - GRAVITY * np.array([0, 0, 1]), atol=1e-9)
        expected = (np.cross(J_MODEL * w, w) + law_cmd.input.tau[0]) / J_MODEL
        np.testing.assert_allclose(s_dot[10:13], expected, atol=1e-8)


def test_maze_world_sees_rmps_walls(maze):
    """Points beside a wall collide in rotorpy's World exactly when rmp's maze puts them within the
    blocks' half-thickness of that wall; points in the corridors and the floor and ceiling
    agree with rmp's inside test."""
    wall = 0.005
    world = maze_world(maze, wall)
    rng = np.random.default_rng(0)
    p = np.column_stack(
        [rng.uniform(-1.1, 1.1, 20000), rng.uniform(-2.1, 1.6, 20000), rng.uniform(-0.1, 2.1, 20000)]
    )
    rotorpy_hit = world.collisions(p, 1e-12)  # (distance < margin: a margin of 0 sees no block)
    # rmp: the distance to the nearest wall segment, in xy; outside the bounding box or z range
    a, b = maze.walls[:, :2], maze.walls[:, 2:]
    u = np.clip(((p[:, None, :2] - a) * (b - a)).sum(-1) / ((b - a) ** 2).sum(-1), 0, 1)
    d = np.abs(p[:, None, :2] - (a + u[..., None] * (b - a))).max(-1).min(-1)  # the blocks' metric: max norm
    out = (p[:, 2] < maze.z_min) | (p[:, 2] > maze.z_max)  # floor and ceiling; x, y bounds lie farther
    np.testing.assert_array_equal(rotorpy_hit, out | (d <= wall))
    beyond_exit = np.array([[-0.75, 1.6, 1.0], [0.5, -2.1, 1.0]])  # through the open exit and entrance
    assert not world.collisions(beyond_exit, 1e-12).any() and not maze.inside(beyond_exit).any()
    inside = maze.inside(p) & (maze.wall_distance(p) > wall)
    assert not rotorpy_hit[inside].any()


def _circle_flight(controller, aero, T=8.0):
    class Headed(ThreeDCircularTraj):  # rmp's laws fly R_d's heading at hover: the same for SE3Control
        def update(self, t):
            return super().update(t) | {"yaw": HEADING, "yaw_dot": 0.0}

    traj = Headed(center=np.array([0, 0, 1.0]), radius=np.array([1.0, 1.0, 0]), freq=np.array([0.2, 0.2, 0]))
    f0 = traj.update(0.0)
    hover = np.sqrt(quad_params["mass"] * GRAVITY / (4 * quad_params["k_eta"]))
    x0 = {
        "x": f0["x"],
        "v": f0["x_dot"],
        "q": Rotation.from_rotvec([0, 0, HEADING]).as_quat(),
        "w": np.zeros(3),
        "wind": np.zeros(3),
        "rotor_speeds": np.full(4, hover),
    }
    vehicle = Multirotor(quad_params, x0, control_abstraction="cmd_ctbm", aero=aero)
    world = World.empty([-5, 5, -5, 5, -5, 5])
    out = simulate(
        world,
        x0,
        vehicle,
        controller,
        traj,
        NoWind(),
        Imu(),
        MotionCapture(500),
        NullEstimator(),
        T,
        PERIOD,
        0.0,
        False,
        terminate=False,
    )
    return out[0], out[1]["x"], out[3]["x"]


def _loop_gain(kq, kv, omega):
    """|1 / (kq - omega^2 + i kv omega)|: the PD loop's error per unit of disturbance acceleration
    rotating at omega."""
    return 1.0 / abs(kq - omega**2 + 1j * kv * omega)


CIRCLE = (1.0, 2 * np.pi * 0.2)  # radius [m], angular rate [rad/s]


@pytest.mark.slow
def test_rmp_tracks_rotorpys_circle_to_the_drag_bound():
    """On rotorpy's circle with its aerodynamics, the settled error of rmp's Euclidean law is the
    rotor drag's: the H-force n k_d w_hover v / m, rotating with the velocity at omega, through
    the PD loop's gain at omega (docs/vehicle.md); first order, so within 25 % of it (measured:
    0.95 of it)."""
    controller = api.rotorpy_controller(quad_params, "controller=euclidean")
    t, p, p_d = _circle_flight(controller, aero=True)
    r, omega = CIRCLE
    hover = np.sqrt(quad_params["mass"] * GRAVITY / (4 * quad_params["k_eta"]))
    drag = 4 * quad_params["k_d"] * hover * r * omega / quad_params["mass"]
    g = controller.gains
    bound = drag * _loop_gain(g.kq[0], g.kv[0], omega)
    e = np.linalg.norm(p - p_d, axis=1)[t >= 5.0]
    assert 0.75 * bound <= e.max() <= 1.25 * bound


@pytest.mark.slow
def test_rmp_and_rotorpys_lee_controller_agree_with_matched_gains():
    """rmp's Euclidean law and rotorpy's SE3Control with matched gains (kp_pos = k_q, kd_pos = k_v,
    kp_att = k_R / J, kd_att = k_Omega / J) differ on rotorpy's circle (aerodynamics off) by what
    SE3Control leaves out: the feedforward of Omega_d. Its attitude lags by (k_Omega / k_R)
    |Omega_d|, which tilts the thrust |a_d + g e3| by that angle, rotating at omega through the PD
    loop's gain at omega (docs/vehicle.md); first order, so within 25 % (measured: 1.12 of it)."""
    rmp_law = api.rotorpy_controller(quad_params, "controller=euclidean")
    g = rmp_law.gains
    se3 = SE3Control(quad_params)
    se3.kp_pos, se3.kd_pos = np.full(3, g.kq[0]), np.full(3, g.kv[0])
    se3.kp_att, se3.kd_att = g.kR[0] / J_MODEL, g.kOmega[0] / J_MODEL
    t, p_rmp, p_d = _circle_flight(rmp_law, aero=False)
    _, p_se3, _ = _circle_flight(se3, aero=False)
    r, omega = CIRCLE
    a = r * omega**2
    tilt = np.arctan2(a, GRAVITY)
    lag = g.kOmega[0] / g.kR[0] * omega * np.sin(tilt)
    bound = np.hypot(a, GRAVITY) * lag * _loop_gain(g.kq[0], g.kv[0], omega)
    settled = t >= 5.0
    gap = np.linalg.norm(p_rmp - p_se3, axis=1)[settled]
    assert 0.75 * bound <= gap.max() <= 1.25 * bound
    assert np.linalg.norm(p_rmp - p_d, axis=1)[settled].max() < 0.1 * bound  # rmp's feedforward


def test_vehicle_params_are_checked():
    with pytest.raises(UserError, match="vehicle.params.mas is not a parameter"):
        vehicle_params("hummingbird", (("mas", 1.0),))
    with pytest.raises(UserError, match="diagonal"):
        vehicle_params("crazyflie", (("Ixy", 1e-6),))
    assert vehicle_params("crazyflie", (("mass", 0.04),))["mass"] == 0.04
    with pytest.raises(UserError, match=r"k_m must be in \(0, 1\]"):
        vehicle_params("hummingbird", (("k_m", 0.0),))
    with pytest.raises(UserError, match="rotor_speed_min must lie in"):
        vehicle_params("hummingbird", (("rotor_speed_min", 2000.0),))
    with pytest.raises(UserError, match="plant.seed must be < 2"):
        _rotorpy_cfg("plant.seed=4294967296")


def test_the_reference_holds_only_after_its_last_sample():
    """rotorpy's time is a running sum of t_step: at the last sample it may land an ulp past N T,
    where the reference is still sample N; a period later it is held, its derivatives 0."""
    from rmp.sim.multirotor import ReferenceTrajectory
    from rmp.world.reference import Reference

    t = np.arange(4) * PERIOD
    a = np.arange(12.0).reshape(4, 3) + 1
    traj = ReferenceTrajectory(Reference(t, a, 2 * a, 3 * a, 4 * a, 5 * a), PERIOD)
    last = sum([PERIOD] * 3)  # as rotorpy sums it
    np.testing.assert_array_equal(traj.update(np.nextafter(last, 1.0))["x_dot"], 2 * a[3])
    held = traj.update(4 * PERIOD)
    np.testing.assert_array_equal(held["x"], a[3])
    assert not held["x_dot"].any() and not held["x_ddddot"].any()


def _rotorpy_cfg(*overrides):
    from rmp.config.compose import compose

    return compose(["plant=rotorpy", "controller=euclidean", "sim.engine=numpy", *overrides])


def test_a_wall_hit_in_rotorpy_is_a_collision_with_its_time(maze):
    """A side wind pushes the vehicle into a wall: the run is marked collided between the last
    sample outside the walls' blocks and the next, as rmp's engines mark it, and stops there."""
    from rmp.flights.experiment import Experiment
    from rmp.sim.result import Status

    cfg = _rotorpy_cfg("plant.wind=[6,0,0]", "sim.duration=3")
    result = Experiment.build(cfg).fly(record=True)
    k = int(result.stop[0])
    assert result.status == (Status.COLLIDED,)
    said = f"collided between t = {result.t[k]:.3f} s and {result.t[k] + PERIOD:.3f} s (Failure: "
    assert result.message[0].startswith(said)  # rotorpy's World saw it first: inside a block before the wall
    p, pdot = result.series.p[0, k], result.series.pdot[0, k]
    step = np.linalg.norm(pdot) * PERIOD * 1.5  # one control period's move, with room for the acceleration
    assert maze.wall_distance(p[None])[0] <= cfg.plant.wall + step
    assert not maze_world(maze, cfg.plant.wall).collisions(p[None], 1e-12)[0]
    assert np.all(result.series.p[0, k + 1 :] == 0)  # nothing recorded after the stop


def test_rotorpy_flight_writes_the_ideal_bodys_columns(tmp_path):
    """rmp simulate plant=rotorpy writes the same files and columns as the ideal body's flight."""
    from typer.testing import CliRunner

    from rmp.cli import app

    runner = CliRunner()
    for plant in ("ideal", "rotorpy"):
        args = [
            "simulate",
            f"plant={plant}",
            "controller=euclidean",
            "sim.duration=0.2",
            "--out",
            str(tmp_path / plant),
        ]
        assert runner.invoke(app, args).exit_code == 0
    import pandas as pd

    ideal = sorted(p.relative_to(tmp_path / "ideal") for p in (tmp_path / "ideal").rglob("*.csv"))
    vehicle = sorted(p.relative_to(tmp_path / "rotorpy") for p in (tmp_path / "rotorpy").rglob("*.csv"))
    assert ideal == vehicle and ideal
    for name in ideal:
        a, b = pd.read_csv(tmp_path / "ideal" / name), pd.read_csv(tmp_path / "rotorpy" / name)
        assert (
            list(a.columns) == list(b.columns)
            and len(a) == len(b)
            and np.isfinite(b.select_dtypes("number")).all().all()
        )


def test_rotorpy_refusals():
    with pytest.raises(UserError, match="omega_d=autodiff"):
        _rotorpy_cfg("controller.omega_d=autodiff", "sim.engine=jax")
    with pytest.raises(UserError, match="plant.mocap"):
        _rotorpy_cfg("plant.mocap=[1,2]")


def test_peer_controller_is_rotorpys_se3control_recorded():
    """The peer baseline flies rotorpy's SE3Control unchanged: its command dict is SE3Control's
    own, and with matched gains its gains are rmp's per unit inertia."""
    from rmp.sim.multirotor import PeerController

    rng = np.random.default_rng(5)
    state, flat = _state(rng), _flat(rng)
    plain = SE3Control(quad_params).update(0.0, state, flat)
    peer = PeerController(quad_params)
    out = peer.update(0.0, state, flat)
    for key in ("cmd_thrust", "cmd_moment", "cmd_q"):
        np.testing.assert_array_equal(out[key], plain[key])
    np.testing.assert_allclose(peer.commands[-1].e_q[0], state["x"] - flat["x"], rtol=0, atol=1e-15)
    gains = api.rotorpy_controller(quad_params, "controller=euclidean").gains
    matched = PeerController(quad_params, gains, Body(J_MODEL))
    np.testing.assert_allclose(matched.se3.kp_att, gains.kR[0] / J_MODEL)
    np.testing.assert_allclose(matched.se3.kd_pos, gains.kv[0])


@pytest.mark.slow
def test_peer_study_table_does_not_depend_on_workers(tmp_path):
    """rmp study peer: three flights per experiment, the same table with 1 and 2 workers."""
    import pandas as pd

    from tests.conftest import run_rmp

    for workers in (1, 2):
        argv = ["study", "peer", "experiment=exact", "sim.duration=1", "--workers", str(workers)]
        run_rmp(argv + ["--out", str(tmp_path / str(workers)), "--quiet"])
    one, two = (pd.read_csv(tmp_path / str(w) / "peer.csv") for w in (1, 2))
    assert list(one["controller"]) == ["rmp euclidean", "SE3Control, matched gains", "SE3Control, its gains"]
    assert (one["status"] == "ok").all()
    pd.testing.assert_frame_equal(one, two)
    assert (tmp_path / "1" / "figures" / "peer.png").is_file()


def test_the_heading_start_is_level_at_rmps_hover_heading():
    """experiment.initial.attitude=heading: b3 = e3 and b1 = e1 x e3 / |e1 x e3| = -e2 (eq.
    desired-orientation at hover), so R = [-e2, e1, e3], the yaw HEADING rotorpy is given."""
    from rmp.flights.experiment import Experiment

    experiment = Experiment.build(_rotorpy_cfg("experiment.initial.attitude=heading"))
    x0 = experiment.start(experiment.gains)
    np.testing.assert_allclose(x0.R[0], [[0, 1, 0], [-1, 0, 0], [0, 0, 1]], atol=1e-15)
    np.testing.assert_allclose(x0.R[0], Rotation.from_rotvec([0, 0, HEADING]).as_matrix(), atol=1e-15)


def test_rotorpy_flights_get_processes_not_threads():
    """Worker threads serve the jax engine (XLA releases the GIL); rotorpy's flights are Python,
    so a study of them gets processes whatever sim.engine says."""
    from rmp.infra.executors import on_jax

    assert on_jax([{"config": api.config("sim.engine=jax")}])
    assert not on_jax([{"config": _rotorpy_cfg("sim.engine=jax")}])


def test_the_peer_figure_draws_the_traces_it_is_given():
    """figures/peer.png: one panel per experiment, one line per controller, its points the
    table's (floored at 1e-6 m for the log scale)."""
    import pandas as pd

    from rmp.studies.peer.figures import peer_figure

    t = np.linspace(0, 1, 5)
    rows = [
        pd.DataFrame({"experiment": e, "controller": c, "t": t, "pos_err": (k + 1) * 0.01 * (1 + t)})
        for e in ("exact", "inexact")
        for k, c in enumerate(("rmp euclidean", "SE3Control, matched gains", "SE3Control, its gains"))
    ]
    traces = pd.concat(rows, ignore_index=True)
    fig = peer_figure(traces)
    axes = fig.axes
    assert [ax.get_title() for ax in axes] == ["exact", "inexact"]
    for ax, e in zip(axes, ("exact", "inexact")):
        drawn = {line.get_label(): line.get_ydata() for line in ax.get_lines()}
        for c, run in traces[traces["experiment"] == e].groupby("controller"):
            np.testing.assert_array_equal(drawn[c], run["pos_err"])


def test_mocap_noise_is_seeded_and_the_errors_are_the_true_ones():
    """plant.mocap: the controller sees rotorpy's MotionCapture; the same seed flies the same
    flight, another seed another one, and the recorded errors are the true state's."""
    from rmp.flights.experiment import Experiment

    def fly(*extra):
        cfg = _rotorpy_cfg("sim.duration=0.3", "experiment.initial.attitude=heading", *extra)
        return Experiment.build(cfg).fly(record=True)

    noisy = ("plant.mocap=[0.001,0.01,0.001,0.01]",)
    clean, a, b, c = fly(), fly(*noisy), fly(*noisy), fly(*noisy, "plant.seed=1")
    np.testing.assert_array_equal(a.series.p, b.series.p)
    assert not np.array_equal(a.series.p, c.series.p) and not np.array_equal(a.series.p, clean.series.p)
    ref = Experiment.build(_rotorpy_cfg("sim.duration=0.3")).curve.sample(a.t)
    np.testing.assert_allclose(a.series.e_q[0], a.series.p[0] - ref.p, atol=1e-12)


def test_rotorpy_flies_each_runs_own_tensor():
    """rotorpy flies the runs of a batch one by one: each with its own lambda and form of T (the
    ablation's batches hold both tensors), as the run flown alone."""
    from rmp.config.compose import compose
    from rmp.config.values import replaced
    from rmp.flights.experiment import Experiment

    cfg = compose(["plant=rotorpy", "controller=preconditioned", "sim.duration=0.3"])
    gains = np.array([[5.75, 5.75, 5.05, 5.05]] * 2)
    mixed = Experiment.build(cfg).fly(gains, record=True, lam=[5.0, 5.0], tensor=["exact", "as_printed"])
    for i, form in enumerate(("exact", "as_printed")):
        one = Experiment.build(replaced(cfg, {"controller.tensor": form}))
        alone = one.fly(gains[:1], record=True, lam=[5.0])
        np.testing.assert_array_equal(mixed.series.p[i], alone.series.p[0])
    assert np.abs(mixed.series.p[1] - mixed.series.p[0]).max() > 1e-9


def test_lee_law_without_the_feedforward_is_se3controls_command():
    """rmp's Euclidean law with the heading from the reference's yaw and no Omega_d fed forward
    (controller.omega_d=none) gives SE3Control's thrust and moment at matched gains (kp_att =
    k_R/J for the model's J, conf/gains/se3control.yaml's position gains) at a state at rest in
    rotation (Omega = 0, where the two laws' gyroscopic terms vanish), for any position,
    velocity and attitude error."""
    from rmp.sim.multirotor import PeerController

    rng = np.random.default_rng(11)
    overrides = ("controller=euclidean", "controller.omega_d=none", "controller.heading=yaw")
    overrides += (
        "gains=se3control",
        "body.torque_input=acceleration",
        "saturation.tau_max=1e6",
    )  # SE3Control: none
    for _ in range(3):
        state, flat = _state(rng, tilt=0.3) | {"w": np.zeros(3)}, _flat(rng)
        flat["yaw"] = rng.uniform(-3, 3)
        ours = api.rotorpy_controller(quad_params, *overrides)
        se3 = PeerController(quad_params, ours.gains, Body(J_MODEL, "acceleration")).se3.update(
            0.0, state, flat
        )
        rmp = ours.update(0.0, state, flat)
        np.testing.assert_allclose(rmp["cmd_thrust"], se3["cmd_thrust"], rtol=1e-12)
        np.testing.assert_allclose(rmp["cmd_moment"], se3["cmd_moment"], rtol=1e-9, atol=1e-12)
