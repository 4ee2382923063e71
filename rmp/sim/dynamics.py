"""The rigid body on SE(3) of Section IV-B, batched, and its SO(3)-preserving RKMK4 step.

R' = R hat(Omega), p' = R v, v' = -Omega x v + f e3 (gravity removed by feedback, Section
IV-B), and either J Omega' = J Omega x Omega + tau (``torque_input="moment"``, Lee et al.'s
model, the default) or Omega' = J^{-1}(J Omega x Omega) + tau (``"acceleration"``, the
paper's equation read literally).

A multirotor (rmp.world.body.Vehicle) adds its rotor speeds w to the state: w' = (w_c - w) / tau_m
towards the speeds w_c that allocate its thrust and moment, solved exactly over a step (the
command is held), and rotorpy's wrench of w, the body rates and the airspeed, with gravity
(docs/vehicle.md).
"""

from __future__ import annotations

import numpy as np

from rmp.geometry.arrays import dot, matmul, matvec, namespace, tmatvec
from rmp.geometry.so3 import cross, dexpinv, exp, hat
from rmp.world.body import E3, Body, Input, State, Vehicle


def _rates(body: Body, R, v, Omega, u: Input):
    pdot = matvec(R, v)
    f = u.f if body.mass_ratio is None else u.f / body.mass_ratio
    vdot = -cross(Omega, v) + f[:, None] * E3
    if body.force is not None:
        vdot = vdot + tmatvec(R, body.force)
    return pdot, vdot, body.angular_acceleration(Omega, u.tau)


def rotor_command(vehicle: Vehicle, u: Input):
    """The commanded rotor speeds (B, n): A^{-1} (thrust, moment) as speeds sign(t) sqrt(|t| / k_eta),
    clipped to the vehicle's limits."""
    xp = namespace(u.f, u.tau)
    thrusts = matvec(xp.asarray(vehicle.to_rotors)[None], xp.concatenate([u.f[:, None], u.tau], -1))
    speeds = xp.sign(thrusts) * xp.sqrt(xp.abs(thrusts) / vehicle.k_eta)
    return xp.clip(speeds, vehicle.speed_min, vehicle.speed_max)


def wrench(vehicle: Vehicle, Omega, rotors, air):
    """The body-frame force and moment (B, 3) of rotor speeds (B, n) at body rates Omega and
    body-frame airspeed ``air``: thrusts k_eta w^2 e3 at the rotors with their drag moments, and
    with ``aero`` rotorpy's parasitic drag, rotor drag (H force), translational lift and flapping."""
    xp = namespace(Omega, rotors, air)
    r = xp.asarray(vehicle.rotor_pos)[None]  # (1, n, 3)
    w2 = rotors**2
    thrust = vehicle.k_eta * w2
    yaw = (vehicle.k_m * xp.asarray(vehicle.directions) * w2).sum(-1)
    if not vehicle.aero:
        forces = thrust[..., None] * E3
        return forces.sum(1), cross(r, forces).sum(1) + yaw[:, None] * E3
    local = air[:, None, :] + cross(Omega[:, None, :], r)  # the airspeed at each hub
    lift = vehicle.k_h * (local[..., 0] ** 2 + local[..., 1] ** 2)
    H = -rotors[..., None] * local * xp.asarray([vehicle.k_d, vehicle.k_d, vehicle.k_z])
    forces = (thrust + lift)[..., None] * E3 + H
    flap = -vehicle.k_flap * rotors[..., None] * cross(local, xp.asarray(E3))
    D = -xp.sqrt(dot(air, air))[:, None] * xp.asarray(vehicle.drag) * air
    return forces.sum(1) + D, cross(r, forces).sum(1) + flap.sum(1) + yaw[:, None] * E3


def rotor_lag(vehicle: Vehicle, rotors, command, t):
    """The rotor speeds a time t after ``rotors`` under a held ``command``: the motor lag
    w' = (w_c - w) / tau_m solved, w_c + (w - w_c) exp(-t / tau_m) (stable for any step)."""
    return command + (rotors - command) * np.exp(-t / vehicle.tau_m)


def _vehicle_rates(vehicle: Vehicle, R, v, Omega, rotors):
    """(p', v', Omega') of the vehicle under gravity at rotor speeds ``rotors``."""
    air = v - tmatvec(R, vehicle.wind)
    force, moment = wrench(vehicle, Omega, rotors, air)
    J = vehicle.inertia
    vdot = -cross(Omega, v) + force / vehicle.mass - vehicle.gravity * R[:, 2, :]  # R^T e3
    Wdot = (moment - cross(Omega, J * Omega)) / J
    return matvec(R, v), vdot, Wdot


def rkmk4_step(plant: Body | Vehicle, x: State, u: Input, h: float) -> State:
    """One 4th-order Runge-Kutta-Munthe-Kaas step: R_{n+1} = R_n Exp(theta) stays on SO(3).
    For a Vehicle, u is its (thrust, moment), allocated to rotor speeds held over the step; the
    rotors at each stage are the lag's exact solution."""
    vehicle = isinstance(plant, Vehicle)
    drive = rotor_command(plant, u) if vehicle else u
    rotors = {c: rotor_lag(plant, x.rotors, drive, c * h) for c in (0.0, 0.5, 1.0)} if vehicle else None
    theta_sum = p_sum = v_sum = W_sum = 0.0
    theta = k_theta = k_v = k_W = None
    v, W, R = x.v, x.Omega, x.R  # the rates do not depend on p
    for c, weight in ((0.0, 1 / 6), (0.5, 1 / 3), (0.5, 1 / 3), (1.0, 1 / 6)):
        if k_theta is not None:
            theta = c * k_theta
            v, W = x.v + c * k_v, x.Omega + c * k_W
            R = matmul(x.R, exp(theta))
        k_theta = h * (W if theta is None else dexpinv(theta, W))
        if vehicle:
            rates = _vehicle_rates(plant, R, v, W, rotors[c])
        else:
            rates = _rates(plant, R, v, W, drive)
        k_p, k_v, k_W = (h * r for r in rates)
        theta_sum = theta_sum + weight * k_theta
        p_sum, v_sum, W_sum = p_sum + weight * k_p, v_sum + weight * k_v, W_sum + weight * k_W
    return State(
        matmul(x.R, exp(theta_sum)),
        x.p + p_sum,
        x.v + v_sum,
        x.Omega + W_sum,
        rotors[1.0] if vehicle else None,
    )


def vector_field(body: Body, y: np.ndarray, u: Input) -> np.ndarray:
    """The flat right-hand side for y = (R.ravel(), p, v, Omega) of one body: scipy's oracle."""
    R = y[:9].reshape(1, 3, 3)
    v, Omega = y[12:15][None], y[15:18][None]
    pdot, vdot, Wdot = _rates(body, R, v, Omega, u)
    return np.concatenate([(R @ hat(Omega)).ravel(), pdot[0], vdot[0], Wdot[0]])


def flatten(x: State) -> np.ndarray:
    """(B, 18): R.ravel(), p, v, Omega per body, the layout of :func:`vector_field`."""
    return np.concatenate([x.R.reshape(-1, 9), x.p, x.v, x.Omega], axis=-1)


def unflatten(y: np.ndarray) -> State:
    """The inverse of :func:`flatten`."""
    y = np.atleast_2d(y)
    return State(y[:, :9].reshape(-1, 3, 3), y[:, 9:12], y[:, 12:15], y[:, 15:18])
