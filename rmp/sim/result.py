"""The outcome of a batch of closed-loop runs, as arrays: per run a status, a message and the
index of its last valid sample, metrics and (when recorded) the time series."""

from __future__ import annotations

from dataclasses import dataclass
from dataclasses import field as dataclass_field
from enum import StrEnum
from typing import NamedTuple, Optional

import numpy as np

from rmp.control.laws import Gains


class Status(StrEnum):
    """How a run ended."""

    OK = "ok"
    DIVERGED = "diverged"
    COLLIDED = "collided"
    LEFT_MAZE = "left_maze"
    LEFT_FIELD = "left_field"  # left the domain of the field X (a tube around the reference)


class Series(NamedTuple):
    """Time series (B, N+1, ...) at the control samples; one sample (B, ...) as rmp.sim.step
    records it (a jax pytree: jax's scan stacks the samples)."""

    p: np.ndarray
    pdot: np.ndarray
    R: np.ndarray
    Omega: np.ndarray
    e_q: np.ndarray
    e_v: np.ndarray
    f: np.ndarray
    tau: np.ndarray
    on: Optional[np.ndarray] = None  # the hybrid law's mode (B, N+1)


@dataclass(frozen=True)
class Result:
    """A batch of closed-loop runs, like scipy's OdeResult: per run a status and a message.

    ``stop`` is the index of the last valid sample of each run (N when it ran to the end).
    ``metrics`` holds per-run (B,) summaries over the valid samples.
    """

    t: np.ndarray
    gains: Gains
    status: tuple[str, ...]
    message: tuple[str, ...]
    stop: np.ndarray
    metrics: dict[str, np.ndarray]
    series: Optional[Series] = dataclass_field(default=None, repr=False)

    def take(self, i: int | slice) -> "Result":
        """Run i alone, as a batch of one; or the runs of the slice i."""
        k = slice(i, i + 1) if isinstance(i, int) else i
        series = None if self.series is None else Series(*(None if a is None else a[k] for a in self.series))
        return Result(
            self.t,
            self.gains.take(k),
            self.status[k],
            self.message[k],
            self.stop[k],
            {name: v[k] for name, v in self.metrics.items()},
            series,
        )

    @property
    def success(self) -> np.ndarray:
        return np.array([s == Status.OK for s in self.status])
