"""Reference trajectories: integral curves of a field, sampled with exact derivatives."""

from __future__ import annotations

from dataclasses import dataclass, fields, replace
from importlib.metadata import version
from io import BytesIO
from typing import Optional

import numpy as np

from rmp.errors import UserError
from rmp.geometry.arrays import jax_numpy, namespace
from rmp.runtime import content_key, keep, kept, read_kept, rmp_only, source_hash
from rmp.world.fields import SmoothField


@dataclass(frozen=True)
class Reference:
    """p_d and its time derivatives up to snap, at times t: arrays (N, 3) on a grid t (N,), or
    (3,) at one time (``at``). X_d, DX_d: the field and its Jacobian at p_d, when a law needs
    them (the full preconditioned law); ``yaw``: (psi_d, psi_d', psi_d'') (N, 3), when the
    reference has a heading (rmp.world.trajectory)."""

    t: np.ndarray
    p: np.ndarray
    v: np.ndarray
    a: np.ndarray
    jerk: np.ndarray
    snap: np.ndarray
    X_d: Optional[np.ndarray] = None
    DX_d: Optional[np.ndarray] = None
    yaw: Optional[np.ndarray] = None

    def with_field(self, field: SmoothField, autodiff: bool = False) -> "Reference":
        """The same samples with X and DX at p_d (DX by jax.jacfwd when ``autodiff``)."""
        X_d, DX_d = field_derivatives(field, "jacobian", self.p, autodiff)
        return replace(self, X_d=X_d, DX_d=DX_d)

    def at(self, k: int) -> "Reference":
        """Sample k alone."""
        values = (getattr(self, f.name) for f in fields(self))
        return Reference(*(None if a is None else a[k] for a in values))

    def shifted(self, s: float, field: Optional[SmoothField] = None) -> "Reference":
        """The reference s seconds later, by its Taylor polynomial (exact to O(s^5))."""
        p = self.p + s * (self.v + s / 2 * (self.a + s / 3 * (self.jerk + s / 4 * self.snap)))
        v = self.v + s * (self.a + s / 2 * (self.jerk + s / 3 * self.snap))
        a = self.a + s * (self.jerk + s / 2 * self.snap)
        X_d = DX_d = yaw = None
        if field is not None and self.X_d is not None:
            X_d, DX_d = field.with_jacobian(p)
        if self.yaw is not None:
            psi, rate, acc = (self.yaw[..., i] for i in range(3))
            yaw = namespace(psi).stack([psi + s * (rate + s / 2 * acc), rate + s * acc, acc], -1)
        return Reference(self.t + s, p, v, a, self.jerk + s * self.snap, self.snap, X_d, DX_d, yaw)


_COMPILED: dict = {}
_KINDS = {
    "jacobian": lambda field: field.with_jacobian,
    "hessian": lambda field: field.with_hessian,
    "flow": lambda field: lambda q: field.flow_derivatives(q, order=4),
}


def takes_jets(field: SmoothField) -> bool:
    """Whether ``field`` evaluates on complex steps and jets (arithmetic and the functions the
    jets implement: every field of rmp's), tried at one point."""
    try:
        return bool(np.all(np.isfinite(field.flow_derivatives(np.array([0.1, 0.2, 0.3]), order=1))))
    except (TypeError, ValueError, AttributeError, NotImplementedError, FloatingPointError):
        return False


def reference_autodiff(field: SmoothField, engine: str) -> bool:
    """Whether the reference's derivatives, taken once before a flight, need jax: only under
    the jax engine and for a field that does not take jets (jets are exact and need no
    compiling; docs/engine.md)."""
    return engine == "jax" and not takes_jets(field)


CHUNK = 2048  # points per call of a compiled derivative: one program per field and kind, any count


def field_derivatives(field: SmoothField, what: str, p: np.ndarray, autodiff: bool):
    """(X, DX) (``what="jacobian"``), (X, DX, D2X) (``"hessian"``) or the flow derivatives up to
    snap (``"flow"``) at points p, as numpy arrays: complex steps and jets, or compiled
    automatic derivatives on jax arrays when ``autodiff``, in chunks of CHUNK points (the last
    padded) so that a process traces and compiles once per field content and kind."""
    fn = _KINDS[what](field)
    if not autodiff:
        return fn(p)
    import jax

    key = (content_key(field), what)
    if key not in _COMPILED:
        _COMPILED[key] = jax.jit(fn)
    p = np.asarray(p, dtype=float)
    flat = p.reshape(-1, 3)
    n = len(flat)
    padded = np.concatenate([flat, np.repeat(flat[-1:], -n % CHUNK, axis=0)])
    axis = 1 if what == "flow" else 0  # where the points are: flow stacks the orders first
    parts = [_COMPILED[key](jax_numpy().asarray(padded[i : i + CHUNK])) for i in range(0, len(padded), CHUNK)]

    def joined(arrays):
        a = np.concatenate([np.asarray(x) for x in arrays], axis=axis)
        a = np.take(a, np.arange(n), axis=axis)
        return a.reshape(a.shape[:axis] + p.shape[:-1] + a.shape[axis + 1 :])

    if isinstance(parts[0], tuple):
        return tuple(joined(arrays) for arrays in zip(*parts))
    return joined(parts)


@dataclass(frozen=True)
class DenseOutput:
    """DOP853's continuous extension (Hairer, Norsett & Wanner, II.6), one polynomial of degree 7
    per step: y(t) on [ts[k], ts[k+1]] from the step's start t_old, length h, y_old and
    coefficients F (7, d); a time on a boundary belongs to the earlier step, as in scipy."""

    ts: np.ndarray
    t_old: np.ndarray
    h: np.ndarray
    y_old: np.ndarray
    F: np.ndarray

    @classmethod
    def of(cls, solution) -> "DenseOutput":
        """The arrays of scipy's OdeSolution of a DOP853 integration."""
        steps = solution.interpolants
        arrays = ([getattr(s, name) for s in steps] for name in ("t_old", "h", "y_old", "F"))
        return cls(np.asarray(solution.ts, dtype=float), *(np.asarray(a, dtype=float) for a in arrays))

    def __call__(self, t: np.ndarray) -> np.ndarray:
        """y at the times t (n,): shape (d, n)."""
        k = np.clip(np.searchsorted(self.ts, t, side="left") - 1, 0, len(self.h) - 1)
        x = ((t - self.t_old[k]) / self.h[k])[:, None]
        y = np.zeros((len(t), self.y_old.shape[1]))
        for i, f in enumerate(np.moveaxis(self.F[k, ::-1], 1, 0)):
            y += f
            y *= x if i % 2 == 0 else 1 - x
        return (y + self.y_old[k]).T


@dataclass(frozen=True)
class IntegralCurve:
    """The integral curve p_d of ``field`` from p0 until the end event at ``t_f``; its samples'
    derivatives by automatic differentiation when ``autodiff`` (the jax engine)."""

    field: SmoothField
    t_f: float
    path_length: float
    solution: DenseOutput
    autodiff: bool = False

    def position(self, t: np.ndarray) -> np.ndarray:
        """p_d(t) from the dense output, t in [0, t_f]: shape (..., 3)."""
        t = np.asarray(t, dtype=float)
        if np.any(t < 0) or np.any(t > self.t_f):
            raise ValueError(f"reference sampled outside [0, t_f = {self.t_f:.6g}]")
        return np.moveaxis(self.solution(t.ravel())[:3], 0, -1).reshape(t.shape + (3,))

    def sample(self, t: np.ndarray, autodiff: Optional[bool] = None) -> Reference:
        """p_d and its derivatives up to snap, exact for the curve through each p_d(t): by jets,
        or by nested jax.jvp when ``autodiff`` (default: the curve's own ``autodiff``)."""
        t = np.asarray(t, dtype=float)
        autodiff = self.autodiff if autodiff is None else autodiff
        d = field_derivatives(self.field, "flow", self.position(t), autodiff)
        return Reference(t, d[0], d[1], d[2], d[3], d[4])

    def velocity(self, t: np.ndarray) -> np.ndarray:
        """p_d'(t) = X(p_d(t)): shape (..., 3)."""
        return np.asarray(self.field(self.position(t)))

    def samples(self, t: np.ndarray, engine: str) -> Reference:
        """:meth:`sample` by jets, or by compiled automatic derivatives under the jax engine for
        a field that does not take jets (:func:`reference_autodiff`)."""
        return self.sample(t, autodiff=reference_autodiff(self.field, engine))

    def grid(self, dt: float) -> np.ndarray:
        """0, dt, 2 dt, ... up to t_f, with t_f itself as the last point."""
        n = int(np.floor(self.t_f / dt + 1e-9))
        t = np.arange(n + 1) * dt
        return t if np.isclose(t[-1], self.t_f, rtol=0, atol=1e-12) else np.append(t, self.t_f)


def integral_curve(
    field: SmoothField,
    p0: np.ndarray,
    p_end: np.ndarray,
    end_tangent: np.ndarray,
    end_radius: float,
    t_max: float,
    rtol: float = 1e-12,
    atol: float = 1e-12,
) -> IntegralCurve:
    """Integrate p' = X(p) from p0 (DOP853, dense output) until (p - p_end).t_end = 0.

    The end event is the plane through ``p_end`` normal to ``end_tangent``, crossed
    forwards; it must be crossed within ``end_radius`` of ``p_end`` and before ``t_max``.
    The arc length rides along as a fourth state. A curve of rmp's own fields is kept beside
    jax's cache, keyed by its inputs, rmp's source and scipy's and numpy's versions, and read
    back whole.
    """
    points = (np.asarray(a, dtype=float) for a in (p0, p_end, end_tangent))
    inputs = (field, *points, float(end_radius), float(t_max), float(rtol), float(atol))
    modules: set = set()
    key = content_key((inputs, source_hash(), version("scipy"), np.__version__), modules)
    path = kept("curves", f"{key}.npz") if rmp_only(modules) else None
    if (data := read_kept(path)) is not None:
        try:
            with np.load(BytesIO(data), allow_pickle=False) as stored:
                (t_f, length), dense = stored["end"], DenseOutput(*(stored[k] for k in _DENSE))
                return IntegralCurve(field, float(t_f), float(length), dense)
        except Exception:  # noqa: BLE001 - damaged or of another layout: integrated again, not trusted
            pass
    curve = _integrate(*inputs)
    if path is not None:
        data = BytesIO()
        dense = curve.solution
        np.savez(data, end=np.array([curve.t_f, curve.path_length]), **{k: getattr(dense, k) for k in _DENSE})
        keep(path, data.getvalue())
    return curve


_DENSE = tuple(f.name for f in fields(DenseOutput))


def _integrate(field, p0, p_end, end_tangent, end_radius, t_max, rtol, atol) -> IntegralCurve:
    """:func:`integral_curve` by solve_ivp."""
    normal = np.asarray(end_tangent, dtype=float)

    def rhs(t, q):
        x = field(q[None, :3])[0]
        if not np.all(np.isfinite(x)):
            raise UserError(
                f"the field is not finite at p = {np.round(q[:3], 4).tolist()} (t = {t:.4g} s): {x.tolist()}"
            )
        return np.append(x, np.linalg.norm(x))

    def reached_end(_t, q):
        return float(np.dot(q[:3] - p_end, normal))

    reached_end.terminal = True
    reached_end.direction = 1.0
    from scipy.integrate import solve_ivp

    sol = solve_ivp(
        rhs,
        (0.0, t_max),
        np.append(np.asarray(p0, dtype=float), 0.0),
        method="DOP853",
        rtol=rtol,
        atol=atol,
        events=reached_end,
        dense_output=True,
    )
    if sol.status == -1:
        raise UserError(f"integration of the reference failed: {sol.message}")
    if sol.t_events[0].size == 0:
        gap = np.linalg.norm(sol.y[:3].T - p_end, axis=-1).min()
        raise UserError(
            f"the reference never reaches the end region within t_max = {t_max:g} s "
            f"(closest approach {gap:.3g} to p_end)"
        )
    t_f, q_f = float(sol.t_events[0][0]), sol.y_events[0][0]
    miss = float(np.linalg.norm(q_f[:3] - p_end))
    if miss > end_radius:
        raise UserError(
            f"the reference crosses the end plane {miss:.3g} m from p_end, outside end_radius = "
            f"{end_radius:g} m: move reference.p_end onto the curve or raise reference.end_radius"
        )
    return IntegralCurve(field, t_f, float(q_f[3]), DenseOutput.of(sol.sol))
