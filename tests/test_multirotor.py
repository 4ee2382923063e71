"""plant=multirotor: rotorpy's multirotor model in rmp's own engines (docs/vehicle.md), checked
against rotorpy's Multirotor itself: its wrench and allocation, its flight under the same
commands, the closed loop against plant=rotorpy, and numpy against jax."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("rotorpy")

from rotorpy.vehicles.multirotor import Multirotor  # noqa: E402
from scipy.spatial.transform import Rotation  # noqa: E402

from rmp.errors import UserError  # noqa: E402
from rmp.sim.dynamics import rkmk4_step, rotor_command, wrench  # noqa: E402
from rmp.sim.multirotor import vehicle_model, vehicle_params  # noqa: E402
from rmp.world.body import Input, State  # noqa: E402

PERIOD = 0.002
WIND = np.array([1.5, -0.8, 0.3])


def _params(name="hummingbird"):
    """rotorpy's set with a flapping moment, so every aerodynamic term is exercised."""
    return vehicle_params(name, (("k_flap", 2e-5),))


def _rotorpy(params, aero=True, tol=1e-12):
    return Multirotor(
        params,
        control_abstraction="cmd_ctbm",
        aero=aero,
        integrator_kwargs={"method": "RK45", "rtol": tol, "atol": tol},
    )


@pytest.mark.parametrize("aero", [True, False])
def test_wrench_is_rotorpys(aero):
    """rmp's body force and moment for a batch of rotor speeds, body rates and airspeeds equal
    rotorpy's compute_body_wrench, run by run."""
    params = _params()
    rng = np.random.default_rng(1)
    B = 16
    Omega, rotors, air = rng.normal(0, 2, (B, 3)), rng.uniform(0, 1500, (B, 4)), rng.normal(0, 3, (B, 3))
    force, moment = wrench(vehicle_model(params, aero), Omega, rotors, air)
    peer = _rotorpy(params, aero)
    for i in range(B):
        F, M = peer.compute_body_wrench(Omega[i], rotors[i], air[i])
        np.testing.assert_allclose(force[i], F, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(moment[i], M, rtol=1e-12, atol=1e-14)


def test_allocation_is_rotorpys():
    """A and the clipped rotor-speed command of (thrust, moment) are rotorpy's, for commands
    inside the rotors' limits and beyond both."""
    params = _params()
    vehicle, peer = vehicle_model(params), _rotorpy(params)
    np.testing.assert_allclose(vehicle.allocation, peer.f_to_TM, rtol=1e-14, atol=1e-16)
    rng = np.random.default_rng(2)
    f = np.concatenate([rng.uniform(0, 10, 6), [80.0, -3.0]])  # the last two: above max, below min
    M = rng.normal(0, 0.05, (8, 3))
    speeds = rotor_command(vehicle, Input(f, M))
    for i in range(len(f)):
        own = peer.get_cmd_motor_speeds({}, {"cmd_thrust": f[i], "cmd_moment": M[i]})
        np.testing.assert_allclose(
            speeds[i], np.clip(own, params["rotor_speed_min"], params["rotor_speed_max"]), rtol=1e-12
        )
    assert speeds[6].max() == params["rotor_speed_max"] and speeds[7].min() == params["rotor_speed_min"]


def _commands(params, n):
    """n periods of (thrust, moment): about the weight with sines, a stretch beyond the rotors'
    top speed and one below their lowest."""
    t = np.arange(n) * PERIOD
    weight = params["mass"] * 9.81
    f = weight * (1 + 0.3 * np.sin(7 * t))
    f[n // 3 : n // 3 + 20], f[2 * n // 3 : 2 * n // 3 + 20] = 4 * weight, -weight
    scale = np.array([params["Ixx"], params["Iyy"], params["Izz"]]) * 20
    M = scale * np.stack([np.sin(5 * t), np.cos(3 * t), np.sin(2 * t + 1)], -1)
    return f, M


def _start():
    R = Rotation.from_rotvec([0.2, -0.1, 0.4]).as_matrix()
    return R, np.array([0.5, -1.5, 1.0]), np.array([0.3, -0.2, 0.1]), np.array([0.4, -0.3, 0.2])


def _rmp_flight(params, f, M, substeps):
    vehicle = vehicle_model(params, True, WIND)
    R, p, v_world, w = _start()
    x = State(R[None], p[None], (R.T @ v_world)[None], w[None], np.array([[400.0, 600.0, 500.0, 700.0]]))
    out = [x]
    for k in range(len(f)):
        u = Input(f[k : k + 1], M[k : k + 1])
        for _ in range(substeps):
            x = rkmk4_step(vehicle, x, u, PERIOD / substeps)
        out.append(x)
    return out


def _gap(states, peer):
    """The largest differences (position, attitude, rates, rotor speeds) along two flights."""
    gaps = []
    for x, s in zip(states, peer):
        R = Rotation.from_quat(s["q"]).as_matrix()
        gaps.append(
            [
                np.abs(x.p[0] - s["x"]).max(),
                np.abs(x.R[0] - R).max(),
                np.abs(x.Omega[0] - s["w"]).max(),
                np.abs(x.rotors[0] - s["rotor_speeds"]).max(),
            ]
        )
    return np.max(gaps, axis=0)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["hummingbird", "crazyflie"])
def test_a_flight_under_given_commands_is_rotorpys_multirotor(name):
    """The same start (tilted, moving, rotors off hover), the same 0.4 s of commands (some beyond
    the rotors' limits) in a wind: rmp's RKMK4 flight converges to rotorpy's Multirotor.step
    (RK45 at 1e-12) at RK4's order, the gap shrinking ~16x when the step halves, so what is left
    is rmp's truncation error, not a different model."""
    params = _params(name)
    f, M = _commands(params, 200)
    peer = _rotorpy(params)
    R, p, v_world, w = _start()
    state = {
        "x": p,
        "v": v_world,
        "q": Rotation.from_matrix(R).as_quat(),
        "w": w,
        "wind": WIND,
        "rotor_speeds": np.array([400.0, 600.0, 500.0, 700.0]),
    }
    states = [state]
    for k in range(len(f)):
        state = peer.step(dict(state, wind=WIND), {"cmd_thrust": f[k], "cmd_moment": M[k]}, PERIOD)
        states.append(state)
    coarse, fine = _gap(_rmp_flight(params, f, M, 2), states), _gap(_rmp_flight(params, f, M, 4), states)
    assert (fine[:3] <= coarse[:3] / 10).all(), (coarse, fine)  # 2^4 = 16 for RK4; a term amiss stays
    assert fine[3] < 1e-11 * params["rotor_speed_max"]  # the lag solved exactly: rotorpy's tolerance left


def test_rotors_lag_to_their_clipped_command_at_any_step():
    """With no aerodynamics the rotor speeds obey w' = (w_c - w) / tau_m alone: from w0 towards
    the top speed (the command beyond it), w(t) = w_max + (w0 - w_max) exp(-t / tau_m), also
    over one step of 4 tau_m, where explicit RK4 on the lag would be unstable (|R(-4)| = 5.7)."""
    params = vehicle_params("hummingbird")
    vehicle = vehicle_model(params, aero=False)
    x = State(np.eye(3)[None], np.zeros((1, 3)), np.zeros((1, 3)), np.zeros((1, 3)), np.full((1, 4), 300.0))
    u = Input(np.array([500.0]), np.zeros((1, 3)))  # 10x what the top speed gives
    top, tau = params["rotor_speed_max"], params["tau_m"]
    for h, n in ((1e-4, 200), (4 * tau, 1)):
        y = x
        for _ in range(n):
            y = rkmk4_step(vehicle, y, u, h)
        np.testing.assert_allclose(y.rotors[0], top + (300.0 - top) * np.exp(-n * h / tau), rtol=1e-12)


@pytest.mark.slow
def test_rotor_speeds_outside_the_limits_are_clipped_as_rotorpy_clips_them():
    """A vehicle whose hover speed (469 rad/s) lies below rotor_speed_min = 550 starts outside
    the limits; rotorpy clips the speeds after every step, and so does rmp: the two plants fly
    the same first 0.1 s (later this flight, its thrust pinned at the minimum, amplifies any
    difference tenfold every 20 ms); without the clip they part by 7 mm in that time."""
    common = ("+vehicle.params.rotor_speed_min=550", "sim.duration=0.1")
    peer = _fly("plant=rotorpy", "plant.rtol=1e-10", "plant.atol=1e-12", *common)
    own = _fly("plant=multirotor", "sim.engine=numpy", *common)
    assert own.status == peer.status
    assert np.abs(own.series.p - peer.series.p).max() < 1e-6


def test_hover_stays_hover():
    """Level, at rest in still air, the rotors at hover speed and commanded the weight: zero
    error stays zero."""
    vehicle = vehicle_model(vehicle_params("hummingbird"))
    x0 = State(
        np.eye(3)[None],
        np.array([[0.5, -1.5, 1.0]]),
        np.zeros((1, 3)),
        np.zeros((1, 3)),
        np.full((1, 4), vehicle.hover_speed),
    )
    x, u = x0, Input(np.array([vehicle.mass * vehicle.gravity]), np.zeros((1, 3)))
    for _ in range(500):
        x = rkmk4_step(vehicle, x, u, 1e-3)
    for a, b in zip((x.R, x.p, x.v, x.Omega, x.rotors), (x0.R, x0.p, x0.v, x0.Omega, x0.rotors)):
        np.testing.assert_allclose(a, b, atol=1e-9 * max(1.0, np.abs(b).max()))


def _cfg(*overrides):
    from rmp.config.compose import compose

    return compose(["experiment.initial.attitude=heading", "sim.duration=1", *overrides])


def _fly(*overrides):
    from rmp.flights.experiment import fly

    return fly(_cfg(*overrides))


@pytest.mark.slow
def test_the_closed_loop_is_plant_rotorpys():
    """One second of the maze flight, rmp's Euclidean law: plant=multirotor (rmp's numpy engine)
    and plant=rotorpy (rotorpy.simulate at RK45 1e-10) fly the same path, and halving rmp's step
    shrinks the gap ~16x (RK4's order): the two plants, adapters and command mappings agree."""
    peer = _fly("plant=rotorpy", "plant.rtol=1e-10", "plant.atol=1e-12")
    gaps = []
    for substeps in (2, 4):
        own = _fly("plant=multirotor", "sim.engine=numpy", f"sim.substeps={substeps}")
        assert own.status == peer.status
        gaps.append(np.abs(own.series.p - peer.series.p).max())
    assert gaps[1] <= gaps[0] / 10 and gaps[1] < 1e-9, gaps


@pytest.mark.slow
def test_jax_flies_the_multirotor_as_numpy():
    """The same lines on both engines: a multirotor flight's path and metrics agree to rounding."""
    a, b = _fly("plant=multirotor", "sim.engine=numpy"), _fly("plant=multirotor", "sim.engine=jax")
    assert a.status == b.status
    np.testing.assert_allclose(b.series.p, a.series.p, atol=1e-9)
    for key in ("pos_rms", "u2_l2", "tau2_peak"):
        np.testing.assert_allclose(b.metrics[key], a.metrics[key], rtol=1e-9)


def test_multirotor_refusals():
    from rmp.flights.experiment import Experiment
    from rmp.infra.executors import on_jax

    with pytest.raises(UserError, match="plant.mocap"):
        _cfg("plant=multirotor", "plant.mocap=[0,0,0,0]")
    with pytest.raises(UserError, match="sim.engine=jax or numpy"):
        _cfg("plant=multirotor", "sim.engine=scipy")
    with pytest.raises(UserError, match="vehicle.params.motor_noise_std must be 0"):
        _cfg("plant=multirotor", "+vehicle.params.motor_noise_std=100")
    from rmp.sim.compiled import differentiable_flight
    from rmp.sim.engine import prepare

    flight, refs, _, _ = prepare(*Experiment.build(_cfg("plant=multirotor")).setup())
    with pytest.raises(UserError, match="plant=ideal"):
        differentiable_flight(flight, None, refs)
    assert on_jax([{"config": _cfg("plant=multirotor", "sim.engine=jax")}])
