"""The translational laws of Sections IV-A and V: nu for the double integrator p'' = nu.

The laws differ only in nu; everything after it (the desired attitude, Lee et al.'s moment,
saturation) is one shared stage, rmp.control.controller. Arrays carry a leading batch axis
B; reference samples broadcast.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any, Literal, NamedTuple, Optional

import numpy as np

from rmp.geometry import se3
from rmp.geometry.arrays import dot, matvec, namespace, tmatvec
from rmp.geometry.metric import difference_tensor
from rmp.world.body import State
from rmp.world.fields import SmoothField
from rmp.world.reference import Reference

GAIN_KEYS = ("kR", "kq", "kv", "kOmega")
TERM_FORMS = ("section5", "full", "se3")  # the forms of the preconditioning term (controller.form)


@dataclass(frozen=True)
class LawSpec:
    """What a law needs: ``preconditioned``, the term T (the metric's field X, lambda, a tensor
    and a form; the full form also X at p_d); ``switched``, the hybrid switch."""

    preconditioned: bool
    switched: bool
    forms: tuple[str, ...]


REGISTRY = {
    "euclidean": LawSpec(preconditioned=False, switched=False, forms=()),  # Lee et al.
    "preconditioned": LawSpec(preconditioned=True, switched=False, forms=TERM_FORMS),  # Sections IV-A, V
    "hybrid": LawSpec(preconditioned=True, switched=True, forms=TERM_FORMS),  # Section V-A's proposal
}
PAPER_LAWS = ("euclidean", "preconditioned")  # the paper's two laws
LAW_NAMES = tuple(REGISTRY)


@dataclass(frozen=True)
class Gains:
    """k_R, k_q, k_v, k_Omega, each (B,)."""

    kR: np.ndarray
    kq: np.ndarray
    kv: np.ndarray
    kOmega: np.ndarray

    @classmethod
    def of(cls, kR, kq, kv, kOmega) -> "Gains":
        arrays = np.broadcast_arrays(
            *(np.atleast_1d(np.asarray(k, dtype=float)) for k in (kR, kq, kv, kOmega))
        )
        return cls(*arrays)

    def __len__(self) -> int:
        return len(self.kR)

    def take(self, index) -> "Gains":
        return Gains(self.kR[index], self.kq[index], self.kv[index], self.kOmega[index])


@dataclass(frozen=True)
class Switch:
    """The hybrid law's hysteresis (Section V-A's proposal): the preconditioner turns on
    when ||e_q|| < q_on and ||e_v|| < v_on, and off when ||e_q|| > q_off or ||e_v|| > v_off."""

    q_on: float
    q_off: float
    v_on: float
    v_off: float
    ramp: float = 0.0  # seconds to fade the preconditioner in or out (0: at once)

    def update(self, on: np.ndarray, e_q: np.ndarray, e_v: np.ndarray) -> np.ndarray:
        """The mode (B,) after errors e_q, e_v (B, 3), from mode ``on``."""
        xp = namespace(e_q)
        q, v = xp.sqrt(dot(e_q, e_q)), xp.sqrt(dot(e_v, e_v))
        return xp.where(on, (q <= self.q_off) & (v <= self.v_off), (q < self.q_on) & (v < self.v_on))

    def fade(self, weight: np.ndarray, on: np.ndarray, period: float) -> np.ndarray:
        """The preconditioner's weight (B,) one control period later: towards 1 where on, 0 where off."""
        xp = namespace(weight, on)
        if self.ramp <= 0:
            return xp.where(on, 1.0, 0.0)
        return xp.clip(weight + xp.where(on, period, -period) / self.ramp, 0.0, 1.0)


@dataclass(frozen=True)
class Law:
    """How nu is formed: ``euclidean`` (Lee et al.), ``preconditioned`` with mu = lam X, or
    ``hybrid``: Euclidean until the errors are small, then preconditioned (``switch``).

    ``form``: ``section5`` is nu = u_f - T_{p'} e_v (Section V); ``full`` is eq.
    preconditioned-control-rewrite, nu = u_f + T^{(p_d)}_{p_d'} p_d' - T^{(p)}_{p'} p';
    ``se3`` is the same equation on SE(3) (:func:`se3_terms`) for the roto-translational field
    of ``rotation`` (rmp.geometry.se3.heading_field). ``lam``: a number, or one per run (B,);
    ``tensor``: the form of T, or per run (B,) whether it is the printed one.
    """

    name: Literal["euclidean", "preconditioned", "hybrid"] = "euclidean"
    form: Literal["section5", "full", "se3"] = "section5"
    lam: float | np.ndarray = 1.0
    tensor: Literal["exact", "as_printed"] | np.ndarray = "exact"
    switch: Optional[Switch] = None
    rotation: float = 0.0

    @property
    def spec(self) -> LawSpec:
        return REGISTRY[self.name]

    @property
    def needs_field_at_reference(self) -> bool:
        """X and DX at p_d: the full and se3 forms' feedforward T^{(p_d)}_{p_d'} p_d'."""
        return self.spec.preconditioned and self.form in ("full", "se3")

    @property
    def linearised(self) -> str:
        """The form rmp.geometry.linearisation linearises for this law: ``se3`` as ``full``
        (the translational part; exact when ``rotation`` is 0)."""
        return "full" if self.form == "se3" else self.form

    def take(self, i: int) -> "Law":
        """The law of run i alone: a per-run lambda and tensor form cut to that run's."""
        cut = {
            k: np.asarray(getattr(self, k))[i : i + 1] for k in ("lam", "tensor") if np.ndim(getattr(self, k))
        }
        return replace(self, **cut) if cut else self


def tracking_errors(x: State, ref: Reference):
    """e_q = p - p_d, e_v = p' - p_d'."""
    return x.p - ref.p, x.pdot - ref.v


def feedforward_pd(x: State, ref: Reference, gains: Gains):
    """u_f = p_d'' - k_q e_q - k_v e_v (eq. old-control-rewrite), with e_q and e_v."""
    e_q, e_v = tracking_errors(x, ref)
    return ref.a - gains.kq[:, None] * e_q - gains.kv[:, None] * e_v, e_q, e_v


def se3_terms(law: Law, field: SmoothField, x: State, ref: Reference, inertia):
    """(the translational term in the world frame, the rotational one in the body frame) of eq.
    preconditioned-control-rewrite on SE(3) with the metric diag(J, I) (docs/se3.md): T along
    xi_d = (Omega, R^T p_d') at q_d = (R, p_d) minus T along xi = (Omega, v) at q."""
    xp = namespace(x.p)
    X, DX = field.with_jacobian(x.p)
    here = se3.covector(inertia, law.lam, *se3.heading_field(X, DX, x.R, law.rotation))
    there = se3.covector(inertia, law.lam, *se3.heading_field(ref.X_d, ref.DX_d, x.R, law.rotation))
    xi = xp.concatenate([x.Omega, x.v], -1)
    xi_d = xp.concatenate([x.Omega, tmatvec(x.R, xp.broadcast_to(ref.v, x.p.shape))], -1)
    du = se3.reward_difference_tensor(inertia, *there, xi_d, xi_d, law.tensor)
    du = du - se3.reward_difference_tensor(inertia, *here, xi, xi, law.tensor)
    return matvec(x.R, du[..., 3:]), du[..., :3]


class Translational(NamedTuple):
    """The translational command of a law: nu, the errors e_q and e_v, and the se3 law's
    rotational term alpha (body frame; None for the other laws)."""

    nu: Any
    e_q: Any
    e_v: Any
    alpha: Any = None


def translational_command(
    law: Law,
    field: Optional[SmoothField],
    x: State,
    ref: Reference,
    gains: Gains,
    weight: Optional[np.ndarray] = None,
    inertia=None,
) -> Translational:
    """(nu, e_q, e_v, alpha) for the law: Lee's PD, or the preconditioned law of Section V / eq.
    preconditioned-control-rewrite (on SE(3): the body's ``inertia`` for the metric), its term
    scaled by ``weight`` (B,) when given (hybrid); ``alpha``, the se3 law's rotational term
    (body frame, the moment J alpha), None for the other laws."""
    u_f, e_q, e_v = feedforward_pd(x, ref, gains)
    if not law.spec.preconditioned:
        return Translational(u_f, e_q, e_v)
    if law.form == "se3":
        terms = se3_terms(law, field, x, ref, inertia)
        term, alpha = terms if weight is None else (weight[:, None] * t for t in terms)
        return Translational(u_f + term, e_q, e_v, alpha)
    lam = namespace(law.lam).asarray(law.lam, dtype=float)
    lam = lam[:, None] if lam.ndim else lam
    pdot = x.pdot
    X, DX = field.with_jacobian(x.p)
    mu, dmu = lam * X, lam[..., None] * DX
    if law.form == "section5":
        term = -difference_tensor(mu, dmu, pdot, e_v, form=law.tensor)
    else:
        T_d = difference_tensor(lam * ref.X_d, lam[..., None] * ref.DX_d, ref.v, ref.v, form=law.tensor)
        term = T_d - difference_tensor(mu, dmu, pdot, pdot, form=law.tensor)
    return Translational(u_f + (term if weight is None else weight[:, None] * term), e_q, e_v)
