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
    """R (B, 3, 3); p, v (body-frame velocity), Omega (B, 3)."""

    R: np.ndarray
    p: np.ndarray
    v: np.ndarray
    Omega: np.ndarray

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
        )


@dataclass(frozen=True)
class Input:
    """Thrust f (B,) along body e3 and torque input tau (B, 3), held over a step."""

    f: np.ndarray
    tau: np.ndarray
