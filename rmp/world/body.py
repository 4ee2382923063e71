"""The rigid body of Section IV-B: its state on SE(3) x R^6, its inputs and its inertia model.

What a controller measures (State), what it applies (Input) and what it assumes of the body
(Body); the integration of the equations of motion is rmp.sim.dynamics.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Literal, Optional

import numpy as np

from rmp.geometry.arrays import matvec, namespace
from rmp.geometry.so3 import cross

E3 = np.array([0.0, 0.0, 1.0])
TORQUE_INPUTS = ("moment", "acceleration")


@dataclass(frozen=True)
class Body:
    """Inertia J = diag(inertia) (3,) or one per run (B, 3), and how the torque input enters.

    A plant the controller does not know exactly may also carry, per run, ``mass_ratio``
    (B,), m over the model's mass (the thrust accelerates by f / ratio), and ``force``
    (B, 3), a constant world-frame disturbance acceleration.
    """

    inertia: np.ndarray
    torque_input: Literal["moment", "acceleration"] = "moment"
    mass_ratio: Optional[np.ndarray] = None
    force: Optional[np.ndarray] = None

    def take(self, i: int) -> "Body":
        """Run i's body, as a batch of one."""

        def one(a, batched_ndim):
            return a if a is None or np.ndim(a) < batched_ndim else a[i : i + 1]

        return Body(one(self.inertia, 2), self.torque_input, one(self.mass_ratio, 1), one(self.force, 2))

    def angular_acceleration(self, Omega: np.ndarray, tau: np.ndarray) -> np.ndarray:
        """Omega' for body rates Omega (B, 3) and torque input tau (B, 3)."""
        J = self.inertia
        gyro = cross(J * Omega, Omega)
        return (gyro + tau) / J if self.torque_input == "moment" else gyro / J + tau


@dataclass(frozen=True)
class State:
    """R (B, 3, 3); p, v (body-frame velocity), Omega (B, 3); a multirotor's rotor speeds
    (B, n) [rad/s], None for the ideal body."""

    R: np.ndarray
    p: np.ndarray
    v: np.ndarray
    Omega: np.ndarray
    rotors: Optional[np.ndarray] = None

    @cached_property
    def pdot(self) -> np.ndarray:
        """The world-frame velocity p' = R v."""
        return matvec(self.R, self.v)

    def where(self, keep: np.ndarray, other: "State") -> "State":
        """This state where ``keep`` (B,) is true, else ``other``'s."""
        xp = namespace(keep, self.p, other.p)
        k1, k2 = keep[:, None], keep[:, None, None]
        return State(
            xp.where(k2, self.R, other.R),
            xp.where(k1, self.p, other.p),
            xp.where(k1, self.v, other.v),
            xp.where(k1, self.Omega, other.Omega),
            None if self.rotors is None else xp.where(k1, self.rotors, other.rotors),
        )


@dataclass(frozen=True)
class Input:
    """Thrust f (B,) along body e3 and torque input tau (B, 3), held over a step."""

    f: np.ndarray
    tau: np.ndarray


@dataclass(frozen=True)
class Vehicle:
    """A multirotor as rotorpy's Multirotor models it (docs/vehicle.md): mass [kg], diagonal
    inertia (3,) [kg m^2], n rotors along body e3 at ``rotor_pos`` (n, 3) [m] turning in the
    senses ``directions`` (n,), thrust k_eta w^2 and drag moment k_m w^2 per rotor, first-order
    motor lag ``tau_m`` [s] towards the commanded speeds clipped to [speed_min, speed_max];
    with ``aero``, parasitic drag ``drag`` (3,) (c_D), rotor drag k_d, induced inflow k_z,
    translational lift k_h and flapping k_flap, in a constant ``wind`` (3,) [m/s]."""

    mass: float
    inertia: np.ndarray
    rotor_pos: np.ndarray
    directions: np.ndarray
    k_eta: float
    k_m: float
    tau_m: float
    speed_min: float
    speed_max: float
    aero: bool
    drag: np.ndarray
    k_d: float
    k_z: float
    k_h: float
    k_flap: float
    wind: np.ndarray
    gravity: float = 9.81

    @cached_property
    def allocation(self) -> np.ndarray:
        """(thrust, moment) = A (rotor thrusts) (4, n): the moment r x e3 of each rotor's unit
        thrust, and k_m / k_eta times it about e3 in the rotor's sense."""
        arm = np.cross(self.rotor_pos, E3)
        yaw = self.k_m / self.k_eta * np.asarray(self.directions, dtype=float)
        return np.vstack([np.ones(len(arm)), arm[:, 0], arm[:, 1], yaw])

    @cached_property
    def to_rotors(self) -> np.ndarray:
        """A^{-1} (n, 4), for n = 4 rotors."""
        return np.linalg.inv(self.allocation)

    @property
    def hover_speed(self) -> float:
        """The rotor speed that holds the vehicle against gravity."""
        return float(np.sqrt(self.mass * self.gravity / (len(self.rotor_pos) * self.k_eta)))

    def command(self, model: Body, Omega, u: Input) -> Input:
        """The vehicle's (thrust [N], moment [N m]) that give it the accelerations of the model
        body under u: m f, and J_v alpha + Omega x J_v Omega, alpha = the model's Omega'."""
        alpha = model.angular_acceleration(Omega, u.tau)
        J = self.inertia
        return Input(self.mass * u.f, J * alpha + cross(Omega, J * Omega))
