"""One flight of the paired ablation on its control grid (a Trace): the per-period sums and
extremes every measure of rmp.infra.paired is computed from, at the configured rate and at
``compare.refine`` times it; and the decay rates the ablation's why-table fits."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np

from rmp.infra.sweep import judge


@dataclass(frozen=True)
class Trace:
    """One flight on the comparison's control grid t_k = k T: per period k the sums of
    ||e_q||^2, ||e_v||^2 and of the held ||u||^2 over its samples (one; r for a flight at r
    times the rate), their count, the largest ||e_q|| and ||u||^2, the values at t_k, and
    the corridor of p_d(t_k); up to the flight's stop. ``dt``: the flight's own period."""

    experiment: str
    tensor: str
    lam: float
    gains: tuple[float, ...]
    refine: int
    status: str
    message: str
    success: bool
    reason: str
    t: np.ndarray
    dt: float
    settle_time: float
    count: np.ndarray
    pos2: np.ndarray
    vel2: np.ndarray
    u2_sum: np.ndarray
    pos_max: np.ndarray
    u2_max: np.ndarray
    pos: np.ndarray  # ||e_q(t_k)|| [m]
    vel: np.ndarray  # ||e_v(t_k)|| [m/s]
    u2: np.ndarray  # ||u(t_k)||^2
    corridor: np.ndarray  # 1, 2, 3: the corridor of p_d(t_k)

    @property
    def key(self) -> tuple:
        return (self.experiment, None if self.lam == 0 else self.tensor, self.lam, self.gains)

    def measure(self, name: str, n: int, mask: Optional[np.ndarray] = None) -> float:
        """Measure ``name`` over the first n periods, restricted to ``mask`` (n,) when given."""
        m = np.ones(n, bool) if mask is None else mask
        if name == "pos_rms":
            return float(np.sqrt(self.pos2[:n][m].sum() / self.count[:n][m].sum()))
        if name == "vel_rms":
            return float(np.sqrt(self.vel2[:n][m].sum() / self.count[:n][m].sum()))
        if name == "u2_l2":
            return float(self.u2_sum[:n][m].sum() * self.dt)
        if name == "u2_peak":
            return float(self.u2_max[:n][m].max())
        if name == "pos_settled":
            settled = m & (self.t[:n] >= self.settle_time - 1e-9)
            return float(self.pos_max[:n][settled].max()) if settled.any() else 0.0
        return float(self.success)


def traces(task: dict, result, maze) -> list[Trace]:
    """The flights of one finished task as Traces on the control grid of rate / refine."""
    test, r = task["config"].sweep.success, task["refine"]
    s, dt = result.series, float(result.t[1] - result.t[0])
    last = int(np.floor(result.t[-1] / (dt * r) + 1e-9)) * r  # the comparison's grid ends at t_{N}
    out = []
    for i, (g, lam, tensor) in enumerate(zip(task["gains"], task["lams"], task["tensors"])):
        n = min(int(result.stop[i]), last) + 1
        pos, vel = (np.linalg.norm(a[i, :n], axis=-1) for a in (s.e_q, s.e_v))
        u2 = s.f[i, :n] ** 2 + np.sum(s.tau[i, :n] ** 2, -1)
        block = np.arange(n) // r
        starts = np.arange(0, n, r)
        held = np.where(np.arange(n) < last, u2, 0.0)  # the last sample's input is not held
        metrics = {k: float(v[i]) for k, v in result.metrics.items()}
        ok, reason = judge(result.status[i], result.message[i], metrics, test)
        p_d = s.p[i, :n:r] - s.e_q[i, :n:r]
        out.append(
            Trace(
                task["experiment"],
                tensor,
                float(lam),
                tuple(g),
                r,
                result.status[i],
                result.message[i],
                ok,
                reason,
                result.t[:n:r],
                dt,
                test.settle_time,
                np.bincount(block).astype(float),
                np.bincount(block, pos**2),
                np.bincount(block, vel**2),
                np.bincount(block, held),
                np.maximum.reduceat(pos, starts),
                np.maximum.reduceat(u2, starts),
                pos[::r],
                vel[::r],
                u2[::r],
                maze.corridor_index(p_d) + 1,
            )
        )
    return out


def decay_rate(t: np.ndarray, pos: np.ndarray, window: tuple[float, float]) -> float:
    """-slope of the least-squares line through log||e_q|| on ``window`` (NaN if not flown there)."""
    mask = (t >= window[0]) & (t <= window[1]) & (pos > 0)
    if mask.sum() < 2 or t[-1] < window[1]:
        return np.nan
    return float(-np.polyfit(t[mask], np.log(pos[mask]), 1)[0])


def slow_rate(kq: float, kv: float) -> float:
    """The decay rate of the slow root of s^2 + k_v s + k_q (the real part when complex)."""
    disc = kv * kv - 4 * kq
    return float((kv - np.sqrt(disc)) / 2 if disc >= 0 else kv / 2)
