"""Evidence for docs/erratum.md: both forms of the difference tensor against Christoffel symbols."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
import pandas as pd

from rmp.geometry.metric import TENSORS, christoffel_difference, difference_tensor, reward_metric


@dataclass(frozen=True)
class RandomField:
    """m(p) = lam (tanh(A p) + sin(B p) + K p + c), K skew: smooth and not closed."""

    A: np.ndarray
    B: np.ndarray
    K: np.ndarray
    c: np.ndarray
    lam: float

    @classmethod
    def draw(cls, rng: np.random.Generator, n: int, lam: float) -> "RandomField":
        K = rng.normal(size=(n, n))
        return cls(rng.normal(size=(n, n)), rng.normal(size=(n, n)), K - K.T, rng.normal(size=n), lam)

    def __call__(self, p: np.ndarray) -> np.ndarray:
        return self.lam * (np.tanh(p @ self.A.T) + np.sin(p @ self.B.T) + p @ self.K.T + self.c)

    def jacobian(self, p: np.ndarray) -> np.ndarray:
        sech2 = 1.0 - np.tanh(p @ self.A.T) ** 2
        return self.lam * (
            sech2[..., :, None] * self.A + np.cos(p @ self.B.T)[..., :, None] * self.B + self.K
        )

    def metric(self, p: np.ndarray) -> np.ndarray:
        """g_mu(p) for the Euclidean g; complex-safe, for the complex-step check."""
        return reward_metric(np.eye(p.shape[-1]), self(p))


def erratum_table(
    lams: Sequence[float] = (0.1, 0.5, 1.0, 1.5, 4.0),
    n: int = 3,
    seeds: Sequence[int] = (0, 1, 2),
    points: int = 200,
) -> pd.DataFrame:
    """Relative error of each form of T against the Christoffel symbols of g_mu, per lambda."""
    rows = []
    for lam in lams:
        for seed in seeds:
            rng = np.random.default_rng(seed)
            field = RandomField.draw(rng, n, lam)
            p, x, y = (rng.normal(size=(points, n)) for _ in range(3))
            reference = christoffel_difference(field.metric, p, x, y)
            scale = np.linalg.norm(reference, axis=-1)
            row = {
                "lam": lam,
                "seed": seed,
                "mean_norm_mu": float(np.mean(np.linalg.norm(field(p), axis=-1))),
            }
            for form in TENSORS:
                T = difference_tensor(field(p), field.jacobian(p), x, y, form=form)
                rel = np.linalg.norm(T - reference, axis=-1) / scale
                row[f"{form}_median_rel_err"] = float(np.median(rel))
                row[f"{form}_max_rel_err"] = float(np.max(rel))
            rows.append(row)
    return pd.DataFrame(rows)
