"""Random smooth one-forms on R^n with exact Jacobians, for the geometry tests."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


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


def corridors_class():
    """A SmoothField subclass for the `_target_` tests: the example field, as a class."""
    from examples.maze_follower import corridors
    from rmp.world.fields import SmoothField

    class Corridors(SmoothField):
        def components(self, x, y, z):
            return corridors(x, y, z)

    return Corridors()


def three_vectors(x, y, z):
    """Not a field: returns one array, not three components."""
    return x + y + z
