"""Random smooth one-forms on R^n with exact Jacobians, for the geometry tests."""

from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rmp.geometry.arrays import namespace
from rmp.world.fields import SmoothField


@dataclass(frozen=True)
class GradientField:
    """m = lam grad(phi), phi(p) = sum_k sin(a_k . p + b_k): closed, d mu = 0."""

    a: np.ndarray
    b: np.ndarray
    lam: float

    @classmethod
    def draw(cls, rng: np.random.Generator, n: int, lam: float) -> "GradientField":
        return cls(rng.normal(size=(4, n)), rng.normal(size=4), lam)

    def __call__(self, p):
        return self.lam * np.cos(p @ self.a.T + self.b) @ self.a

    def jacobian(self, p):
        s = np.sin(p @ self.a.T + self.b)
        return -self.lam * np.einsum("...k,ki,kj->...ij", s, self.a, self.a)


class Corridors(SmoothField):
    """A SmoothField subclass for the `_target_` tests: the example field, as a class."""

    def components(self, x, y, z):
        from rmp.examples.maze_follower import corridors

        return corridors(x, y, z)


def three_vectors(x, y, z):
    """Not a field: returns one array, not three components."""
    return x + y + z


def nan_field(x, y, z):
    """Not a field: NaN once past x = 0.6 (the reference's start is at x = 0.5)."""
    xp = namespace(x)
    with np.errstate(invalid="ignore"):
        return 0.1 * xp.sqrt(0.6 - x) / xp.sqrt(0.6 - x), 0.5 + 0.0 * y, 0.0 * z


def corridors_atan(x, y, z):
    """The example's corridor field with its centring through arctan2 and its speed through
    log1p: functions the numpy engine's complex steps and jets do not take, jax's autodiff does."""
    from rmp.examples.maze_follower import corridors

    xp = namespace(x)
    cx, cy, cz = corridors(x, y, z)
    slow = 1.0 + 0.1 * xp.log1p(0.1 * (x * x + y * y))
    return cx * slow + 0.05 * xp.arctan2(0.5 - x, 1.0 + y * y), cy * slow, cz


def gated_corridors(x, y, z):
    """The example's corridor field, which stalls once a chunk checkpoint is in the folder
    $RMP_TEST_GATE names: a sweep stopped after its first chunk, whatever the machine's speed."""
    from rmp.examples.maze_follower import corridors

    gate = os.environ.get("RMP_TEST_GATE")
    while gate and any(Path(gate).glob("chunk_*.csv")):
        time.sleep(1.0)
    return corridors(x, y, z)
