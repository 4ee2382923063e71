"""One sample of the sampled-data controller: a law's nu, then the shared attitude stage.

The desired attitude (eq. desired-orientation), Omega_d, Lee et al.'s moment and the
saturation are the same for every law (rmp.control.laws gives nu). Arrays carry a leading
batch axis B; reference samples broadcast.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal, NamedTuple, Optional

import numpy as np

from rmp.control.laws import Gains, Law, tracking_errors, translational_command
from rmp.geometry.arrays import dot, matmul, matvec, namespace, tmatvec, transpose
from rmp.geometry.so3 import cross, log, vee
from rmp.world.body import E3, Body, Input, State
from rmp.world.fields import SmoothField
from rmp.world.reference import Reference

OMEGA_D = ("finite_difference", "analytic", "autodiff")
E1, E2 = np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])
_TINY = 1e-9


@dataclass(frozen=True)
class Saturation:
    """Thrust clipped to [f_min, f_max]; torque input scaled so that ||tau|| <= tau_max."""

    f_min: float = 0.0
    f_max: float = 10.0
    tau_max: float = 100.0


@dataclass(frozen=True)
class Controller:
    """A law with what it needs: the metric's field X, the body model and the limits.

    ``omega_d``: ``finite_difference`` (any law) differentiates R_d over the last two
    control samples; ``analytic`` (Euclidean only) is Lee et al.'s chain rule; ``autodiff``
    (any law, jax engine) differentiates R_d(nu) along the model's flow by jax.jvp; ``none``
    (any law) feeds no Omega_d forward, as rotorpy's SE3Control.
    ``heading``: the paper's b1 = e1 x b3, or Lee et al.'s from the reference's yaw.
    """

    law: Law
    field: Optional[SmoothField]
    body: Body
    saturation: Saturation
    period: float
    omega_d: Literal["finite_difference", "analytic", "autodiff", "none"] = "finite_difference"
    gravity: float = 0.0  # g of a plant with gravity: the thrust vector is nu + g e3 (Section IV-B)
    heading: Literal["paper", "yaw"] = "paper"  # b1 from e1 x b3, or Lee et al.'s from the reference's yaw

    def thrust_vector(self, nu):
        """nu + g e3: what the thrust supplies for p'' = nu under gravity (nu itself at g = 0)."""
        return nu if self.gravity == 0.0 else nu + self.gravity * E3

    def acceleration(self, x: State, f):
        """p'' = f R e3 - g e3 of the model under thrust f (B,)."""
        acc = f[:, None] * x.R[..., :, 2]
        return acc if self.gravity == 0.0 else acc - self.gravity * E3


@dataclass(frozen=True)
class Memory:
    """What the sampled-data controller keeps: R_d at the two previous samples (B, 3, 3)
    and, for the hybrid law, its mode ``on`` and the preconditioner's faded ``weight`` (B,)."""

    R_d1: np.ndarray
    R_d2: np.ndarray
    on: Optional[np.ndarray] = None
    weight: Optional[np.ndarray] = None


@dataclass(frozen=True)
class Command:
    """One control sample: the applied input and what it was made of."""

    input: Input
    nu: np.ndarray
    e_q: np.ndarray
    e_v: np.ndarray
    R_d: np.ndarray
    Omega_d: np.ndarray
    dOmega_d: np.ndarray
    e_R: np.ndarray
    e_Omega: np.ndarray
    on: Optional[np.ndarray] = None
    finite: Optional[np.ndarray] = None  # (B,): every intermediate finite (else the run diverged)


def hybrid_mode(ctrl: "Controller", x: State, ref: Reference, memory: "Memory"):
    """(on, weight) of the hybrid law at this sample, from the mode and weight in ``memory``
    (none yet: off, as at the start)."""
    switch, xp = ctrl.law.switch, namespace(x.p)
    B = len(x.p)
    on = switch.update(xp.zeros(B, dtype=bool) if memory.on is None else memory.on, *tracking_errors(x, ref))
    return on, switch.fade(xp.zeros(B) if memory.weight is None else memory.weight, on, ctrl.period)


def _unit(w, dw=None, ddw=None):
    """u = w/|w| and, when given derivatives of w, u' and u''."""
    xp = namespace(w)
    n = xp.maximum(xp.sqrt(dot(w, w))[..., None], _TINY)
    u = w / n
    if dw is None:
        return u, None, None
    du = (dw - dot(u, dw)[..., None] * u) / n
    if ddw is None:
        return u, du, None
    ddu = (ddw - (dot(du, dw) + dot(u, ddw))[..., None] * u - 2 * dot(u, dw)[..., None] * du) / n
    return u, du, ddu


class DesiredAttitude(NamedTuple):
    """R_d and, when asked for, its derivatives R_d' and R_d'' (None otherwise)."""

    R_d: Any
    dR_d: Any = None
    ddR_d: Any = None


def desired_attitude(nu, R, dnu=None, ddnu=None, yaw=None):
    """R_d = [b1 b2 b3] with b3 = nu/|nu|, b1 = e1 x b3/|e1 x b3| (eq. desired-orientation); or,
    with ``yaw`` (psi_d, psi_d', psi_d'') (..., 3), Lee et al.'s heading: b1_d = (cos psi_d,
    sin psi_d, 0), b2 = b3 x b1_d/|b3 x b1_d|, b1 = b2 x b3.

    With nu' and nu'' also R_d' and R_d''. Guards: where |nu| < 1e-9, b3 is the body's
    current R e3; where |e1 x b3| < 1e-6 (b3 = +-e1, the construction's singularity), b1 is
    built from e2 instead. Both keep R_d in SO(3) and free of NaN.
    """
    xp = namespace(nu, R)
    small_nu = (xp.sqrt(dot(nu, nu)) < _TINY)[..., None]
    nu = xp.where(small_nu, R[..., :, 2], nu)
    if dnu is not None:
        dnu = xp.where(small_nu, 0.0, dnu)
        ddnu = None if ddnu is None else xp.where(small_nu, 0.0, ddnu)
    b3, db3, ddb3 = _unit(nu, dnu, ddnu)
    if yaw is not None:
        return _lee_frame(xp, b3, db3, ddb3, yaw)
    c1 = cross(xp.broadcast_to(E1, b3.shape), b3)
    axis = xp.broadcast_to(xp.where((dot(c1, c1) < 1e-12)[..., None], E2, E1), b3.shape)
    c = cross(axis, b3)
    dc = None if db3 is None else cross(axis, db3)
    ddc = None if ddb3 is None else cross(axis, ddb3)
    b1, db1, ddb1 = _unit(c, dc, ddc)
    b2 = cross(b3, b1)
    R_d = xp.stack([b1, b2, b3], -1)
    if db3 is None:
        return DesiredAttitude(R_d)
    dR_d = xp.stack([db1, cross(db3, b1) + cross(b3, db1), db3], -1)
    if ddb3 is None:
        return DesiredAttitude(R_d, dR_d)
    ddb2 = cross(ddb3, b1) + 2 * cross(db3, db1) + cross(b3, ddb1)
    return DesiredAttitude(R_d, dR_d, xp.stack([ddb1, ddb2, ddb3], -1))


def _lee_frame(xp, b3, db3, ddb3, yaw):
    """Lee et al.'s R_d (and its derivatives where b3's are given) from b3 and the heading
    psi_d: b2 = b3 x b1_d/|b3 x b1_d|, b1 = b2 x b3, b1_d = (cos psi_d, sin psi_d, 0)."""
    psi, dpsi, ddpsi = (xp.broadcast_to(yaw[..., i], b3.shape[:-1])[..., None] for i in range(3))
    zero = xp.zeros_like(psi)
    h = xp.concatenate([xp.cos(psi), xp.sin(psi), zero], -1)
    turn = xp.concatenate([-xp.sin(psi), xp.cos(psi), zero], -1)  # dh/dpsi
    c = cross(b3, h)
    dc = ddc = None
    if db3 is not None:
        dh = dpsi * turn
        dc = cross(db3, h) + cross(b3, dh)
        if ddb3 is not None:
            ddh = ddpsi * turn - dpsi * dpsi * h
            ddc = cross(ddb3, h) + 2 * cross(db3, dh) + cross(b3, ddh)
    b2, db2, ddb2 = _unit(c, dc, ddc)
    b1 = cross(b2, b3)
    R_d = xp.stack([b1, b2, b3], -1)
    if db3 is None:
        return DesiredAttitude(R_d)
    db1 = cross(db2, b3) + cross(b2, db3)
    dR_d = xp.stack([db1, db2, db3], -1)
    if ddb3 is None:
        return DesiredAttitude(R_d, dR_d)
    ddb1 = cross(ddb2, b3) + 2 * cross(db2, db3) + cross(b2, ddb3)
    return DesiredAttitude(R_d, dR_d, xp.stack([ddb1, ddb2, ddb3], -1))


def heading_of(ctrl: "Controller", ref: Reference):
    """The reference's (psi_d, psi_d', psi_d'') for ``controller.heading=yaw`` (zero where it has
    none), else None: the paper's e1 x b3."""
    if ctrl.heading != "yaw":
        return None
    if ref.yaw is None:
        return namespace(ref.p).zeros(ref.p.shape[:-1] + (3,))
    return ref.yaw


def thrust(nu, R, sat: Saturation):
    """(f, active): f = nu . R e3 clipped to [f_min, f_max]; active where it is not clipped."""
    raw = dot(nu, R[..., :, 2])
    f = namespace(raw).clip(raw, sat.f_min, sat.f_max)
    return f, (raw > sat.f_min) & (raw < sat.f_max)


def _model_jerk(x: State, nu, dnu, f, f_active):
    """p''' of the model p'' = f R e3, R' = R hat(Omega), with f = nu . R e3 clipped to its limits
    (f' = 0 while clipped); ``nu``: the thrust vector."""
    xp = namespace(nu)
    b3 = x.R[..., :, 2]
    db3 = matvec(x.R, cross(x.Omega, xp.broadcast_to(E3, x.Omega.shape)))
    df = xp.where(f_active, dot(dnu, b3) + dot(nu, db3), 0.0)
    return df[:, None] * b3 + f[:, None] * db3


def analytic_rates(ctrl: "Controller", x: State, ref: Reference, gains: Gains, weight, nu, f, f_active):
    """nu' and nu'' of the Euclidean law along the model p'' = f R e3 (Lee et al.'s chain); ``nu``: the
    thrust vector."""
    acc = ctrl.acceleration(x, f)
    dnu = ref.jerk - gains.kq[:, None] * (x.pdot - ref.v) - gains.kv[:, None] * (acc - ref.a)
    jerk = _model_jerk(x, nu, dnu, f, f_active)
    ddnu = ref.snap - gains.kq[:, None] * (acc - ref.a) - gains.kv[:, None] * (jerk - ref.jerk)
    return dnu, ddnu


def autodiff_rates(ctrl: "Controller", x: State, ref: Reference, gains: Gains, weight, nu, f, f_active):
    """nu' and nu'' of any law along the same model, the reference along its Taylor polynomial,
    by jax.jvp: Lee et al.'s chain generalised to every law (jax arrays only); ``nu``: the
    thrust vector."""
    import jax

    xp = namespace(nu)
    acc = ctrl.acceleration(x, f)

    def nu_along(s, jerk):
        """nu at time s on the flow with p''(0) = acc and p'''(0) = ``jerk`` (second order in s)."""
        pdot = x.pdot + s * acc + 0.5 * s * s * jerk
        xs = State(x.R, x.p + s * x.pdot + 0.5 * s * s * acc, tmatvec(x.R, pdot), x.Omega)
        shifted = ref.shifted(s, ctrl.field)
        return translational_command(ctrl.law, ctrl.field, xs, shifted, gains, weight, ctrl.body.inertia)[0]

    zero, one = xp.zeros(()), xp.ones(())
    dnu = jax.jvp(lambda s: nu_along(s, xp.zeros_like(acc)), (zero,), (one,))[1]
    jerk = _model_jerk(x, nu, dnu, f, f_active)
    ddnu = jax.jvp(lambda s: jax.jvp(lambda r: nu_along(r, jerk), (s,), (one,))[1], (zero,), (one,))[1]
    return dnu, ddnu


RATES = {"analytic": analytic_rates, "autodiff": autodiff_rates}


def finite_difference_rates(R_d, memory: Memory, period: float):
    """Omega_d (2nd order) and Omega_d' (1st order) from R_d at t, t - T, t - 2T.

    xi_j = log(R_d(t)^T R_d(t - jT)) = -jT Omega_d + (jT)^2/2 Omega_d' + O(T^3).
    """
    xi1 = log(matmul(transpose(R_d), memory.R_d1))
    xi2 = log(matmul(transpose(R_d), memory.R_d2))
    return (xi2 - 4 * xi1) / (2 * period), (xi2 - 2 * xi1) / period**2


def attitude_error(R, R_d):
    """e_R = 1/2 (R_d^T R - R^T R_d)^vee (Lee et al.), which is vee(R_d^T R) as vee takes the skew part."""
    return vee(matmul(transpose(R_d), R))


def attitude_moment(body: Body, x: State, R_d, Omega_d, dOmega_d, gains: Gains):
    """Lee et al.'s moment: -k_R e_R - k_Omega e_Omega + Omega x J Omega
    - J (hat(Omega) R^T R_d Omega_d - R^T R_d Omega_d'); returns (M, e_R, e_Omega)."""
    RtRd = matmul(transpose(x.R), R_d)
    e_R = attitude_error(x.R, R_d)
    W_d = matvec(RtRd, Omega_d)
    e_Omega = x.Omega - W_d
    J = body.inertia
    M = (
        -gains.kR[:, None] * e_R
        - gains.kOmega[:, None] * e_Omega
        + cross(x.Omega, J * x.Omega)
        - J * (cross(x.Omega, W_d) - matvec(RtRd, dOmega_d))
    )
    return M, e_R, e_Omega


def torque_input(body: Body, M, sat: Saturation):
    """The input tau for moment M (tau = M, or J^{-1} M for ``acceleration``), ||tau|| <= tau_max,
    and where ||tau|| was finite (an overflow would scale tau to 0 and hide the failure)."""
    xp = namespace(M)
    tau = M if body.torque_input == "moment" else M / body.inertia
    norm = xp.sqrt(dot(tau, tau))
    return tau * xp.minimum(1.0, sat.tau_max / xp.maximum(norm, _TINY))[:, None], xp.isfinite(norm)


def control(ctrl: Controller, x: State, ref: Reference, gains: Gains, memory: Memory):
    """One sample of the controller: (Command, the memory for the next sample)."""
    xp = namespace(x.p)
    on = weight = None
    if ctrl.law.spec.switched:
        on, weight = hybrid_mode(ctrl, x, ref, memory)
    nu, e_q, e_v, alpha = translational_command(
        ctrl.law, ctrl.field, x, ref, gains, weight, ctrl.body.inertia
    )
    thrust_vector = ctrl.thrust_vector(nu)
    f, f_active = thrust(thrust_vector, x.R, ctrl.saturation)
    yaw = heading_of(ctrl, ref)
    if ctrl.omega_d in ("finite_difference", "none"):
        R_d = desired_attitude(thrust_vector, x.R, yaw=yaw)[0]
        Omega_d, dOmega_d = finite_difference_rates(R_d, memory, ctrl.period)
        if ctrl.omega_d == "none":
            Omega_d = dOmega_d = namespace(Omega_d).zeros_like(Omega_d)
    else:
        dnu, ddnu = RATES[ctrl.omega_d](ctrl, x, ref, gains, weight, thrust_vector, f, f_active)
        R_d, dR_d, ddR_d = desired_attitude(thrust_vector, x.R, dnu, ddnu, yaw=yaw)
        R_dt = transpose(R_d)
        Omega_d = vee(matmul(R_dt, dR_d))
        dOmega_d = vee(matmul(transpose(dR_d), dR_d) + matmul(R_dt, ddR_d))
    M, e_R, e_Omega = attitude_moment(ctrl.body, x, R_d, Omega_d, dOmega_d, gains)
    if alpha is not None:  # the se3 law's rotational part, as a moment
        M = M + ctrl.body.inertia * alpha
    tau, finite = torque_input(ctrl.body, M, ctrl.saturation)
    for a in (nu, Omega_d, dOmega_d, tau):
        finite = finite & xp.isfinite(a).all(axis=-1)
    finite = finite & xp.isfinite(dot(nu, nu)) & xp.isfinite(f)  # |nu| overflows before nu does
    command = Command(Input(f, tau), nu, e_q, e_v, R_d, Omega_d, dOmega_d, e_R, e_Omega, on, finite)
    return command, Memory(R_d, memory.R_d1, on, weight)


def initial_memory(ctrl: Controller, x: State, ref: Reference, gains: Gains) -> Memory:
    """R_d at t = -T, -2T as if the run had gone on before t = 0 under the input of t = 0:
    p(-s) = p - s p' + s^2/2 a and p'(-s) = p' - s a with a = f R e3 (the model), the
    reference along its Taylor polynomial (a = f R e3 - g e3 under gravity). No start-up spike,
    and exact at zero error.
    The hybrid law's past uses the weight it takes at t = 0."""
    weight = hybrid_mode(ctrl, x, ref, Memory(x.R, x.R))[1] if ctrl.law.spec.switched else None
    nu0 = translational_command(ctrl.law, ctrl.field, x, ref, gains, weight, ctrl.body.inertia)[0]
    acc = ctrl.acceleration(x, thrust(ctrl.thrust_vector(nu0), x.R, ctrl.saturation)[0])
    past = []
    for j in (1, 2):
        s = j * ctrl.period
        pdot = x.pdot - s * acc
        xj = State(x.R, x.p - s * x.pdot + 0.5 * s * s * acc, tmatvec(x.R, pdot), x.Omega)
        shifted = ref.shifted(-s, ctrl.field)
        nu = translational_command(ctrl.law, ctrl.field, xj, shifted, gains, weight, ctrl.body.inertia)[0]
        past.append(desired_attitude(ctrl.thrust_vector(nu), x.R, yaw=heading_of(ctrl, shifted))[0])
    if not ctrl.law.spec.switched:
        return Memory(*past)
    xp = namespace(x.p)
    return Memory(*past, xp.zeros(len(x.p), dtype=bool), xp.zeros(len(x.p)))  # it starts off
