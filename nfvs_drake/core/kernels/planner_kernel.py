"""Planner kernel: one evaluation of the navigation-function planner — Π(Υ_d) (eqs. 6,
19), L_Υd (eqs. 24–27), φ and ∇φ (C.5–C.9), Υ̇_d = −k1 (LᵀL)⁻¹Lᵀ∇φ (eq. 28) with the
arrival hold, the desired twist (B.3), the time scaling s, γ_d (eq. 55) and the stall
measure — the same arithmetic as :func:`nfvs_drake.core.navigation_plan.plan_step` (the numpy
reference) in one compiled call. Status 0 = fine; otherwise the reference raises
with the words for it."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..time_scaling import limit_factor
from .camera_kernel import a_e, a_e_inverse
from .jit import njit
from .rotation_kernels import l_omega_inverse, rotation_from_axis_angle, skew3
from .small_linalg import dot, gauss_solve, mm, mv, vm
from .status_codes import BEHIND_DESIRED, DESIRED_BEHIND_PLANE, NEEDS_REFERENCE, NOT_FINITE, OK, OUTSIDE_IMAGE

_limit_factor = njit(limit_factor)


class PlanStep(NamedTuple):
    """:func:`evaluate`'s result: eq. (28) at Υ_d, time-scaled."""

    status: int  # status_codes.OK, else the reason the reference must answer
    features: np.ndarray  # p̄_d = Π(Υ_d) (8, px), eq. (19)
    phi: float  # φ(p̄_d) = V1 (C.5)
    upsilon_d_dot: np.ndarray  # s Υ̇_d (6), eq. (28)
    v_cd: np.ndarray  # s v_cd (3, m/s, or per metre of z1*), eq. (B.3)
    omega_cd: np.ndarray  # s ω_cd (3, rad/s), eq. (B.3)
    scale: float  # the time scaling s ∈ (0, 1]
    gamma_d: float  # d_d/d* of the desired camera, eq. (55)
    stall: float  # ‖L_Υdᵀ∇φ‖ / (‖L_Υd‖ ‖∇φ‖), Remark 2


@njit
def _evaluate(A, A_inv, m_star, n_star, K, kappa, scale, offset, zeta_star, k1, phi_hold, z1_star, v_max, w_max, y):
    """:class:`PlanStep` (status, features, φ, Υ̇_d, v_cd, ω_cd, s, γ_d, stall) at Υ_d = ``y``.

    ``z1_star``: the z1* of (B.3) (1 → v_cd per metre of z1*); ``v_max``, ``w_max``: the
    time-scaling bounds (inf = none)."""
    feats = np.zeros(8)
    zero6 = np.zeros(6)
    zero3 = np.zeros(3)
    if not np.all(np.isfinite(y)):
        return (NOT_FINITE, feats, 0.0, zero6, zero3, zero3, 1.0, 0.0, 0.0)
    # Π(Υ_d), eq. (6): x_fd/d* and H_d, then m_di = α_di H_d m_i*.
    R_d = rotation_from_axis_angle(y[3:])
    alpha1 = np.exp(-y[2])
    m_d1 = mv(A_inv, np.array([y[0], y[1], 1.0]))
    ms1 = m_star[0].copy()  # contiguous for the products
    t_d = (m_d1 / alpha1 - mv(R_d, ms1)) / dot(n_star, ms1)
    H_d = R_d + np.outer(t_d, n_star)
    q = mm(m_star, H_d.T)
    for i in range(4):
        if q[i, 2] <= 0.0:
            return (BEHIND_DESIRED, feats, 0.0, zero6, zero3, zero3, 1.0, 0.0, 0.0)
    alphas = 1.0 / q[:, 2]
    m = q * alphas.reshape(4, 1)
    ph = mm(m, A.T)
    denom = mv(m, mv(R_d, n_star))
    for i in range(4):
        if denom[i] <= 0.0:
            return (DESIRED_BEHIND_PLANE, feats, 0.0, zero6, zero3, zero3, 1.0, 0.0, 0.0)
    beta = 1.0 / denom
    for i in range(4):
        feats[2 * i] = ph[i, 0]
        feats[2 * i + 1] = ph[i, 1]
    # L_Υd, eqs. (24)–(27).
    Lw_inv = l_omega_inverse(y[3:])
    Ae1_inv = a_e_inverse(A, ph[0, 0], ph[0, 1])
    L = np.zeros((8, 6))
    L[0, 0] = 1.0
    L[1, 1] = 1.0
    for i in range(1, 4):
        r = beta[0] / beta[i]
        Aei = a_e(A, ph[i, 0], ph[i, 1])
        top = mm(r * Aei, Ae1_inv)
        rot = mm(mm(Aei, skew3(r * m[0] - m[i])), Lw_inv)
        for a in range(2):
            for b in range(3):
                L[2 * i + a, b] = top[a, b]
                L[2 * i + a, 3 + b] = rot[a, b]
    # φ and ∇φ (C.5–C.9).
    z = scale * feats - offset
    az = np.abs(z)
    if not np.all(np.isfinite(z)):
        return (NOT_FINITE, feats, 0.0, zero6, zero3, zero3, 1.0, 0.0, 0.0)
    for k in range(8):
        if az[k] >= 1.0:
            return (OUTSIDE_IMAGE, feats, 0.0, zero6, zero3, zero3, 1.0, 0.0, 0.0)
    k2 = 2.0 * kappa
    den = 1.0 - az ** k2
    f = (z - zeta_star) / den ** (1.0 / k2)
    fK = vm(f, K)
    phibar = 0.5 * dot(fK, f)
    dfdz = (1.0 - zeta_star * np.sign(z) * az ** (k2 - 1.0)) / den ** ((k2 + 1.0) / k2)
    grad = fK * dfdz / (1.0 + phibar) ** 2 * scale
    phi = phibar / (1.0 + phibar)
    # Eq. (28) and the arrival hold.
    reduced = vm(grad, L)
    sol, ok = gauss_solve(mm(L.T, L), reduced, 1e-14)  # LU with partial pivoting, as the reference's solve
    if not ok:
        return (NEEDS_REFERENCE, feats, 0.0, zero6, zero3, zero3, 1.0, 0.0, 0.0)
    y_dot = -k1 * sol
    if phi < phi_hold:
        y_dot = np.zeros(6)
    # Desired camera twist (B.3) and the time scaling.
    z_d1 = z1_star / alphas[0]
    w_cd = -mv(Lw_inv, y_dot[3:].copy())
    v_cd = -z_d1 * mv(a_e_inverse(A, ph[0, 0], ph[0, 1]), y_dot[:3].copy()) + z_d1 * mv(skew3(m[0]), w_cd)
    s = _limit_factor(np.sqrt(dot(v_cd, v_cd)), np.sqrt(dot(w_cd, w_cd)), v_max, w_max)
    gamma_d = 1.0 + dot(n_star, vm(t_d, R_d))
    dn = np.sqrt(np.sum(L * L)) * np.sqrt(dot(grad, grad))
    stall = np.sqrt(dot(reduced, reduced)) / dn if dn > 0 else 0.0
    return (OK, feats, phi, s * y_dot, s * v_cd, s * w_cd, s, gamma_d, stall)


def evaluate(*args) -> PlanStep:
    """:class:`PlanStep` of the compiled ``_evaluate``, which returns a plain tuple (it crosses into
    Python faster than a named one)."""
    return PlanStep._make(_evaluate(*args))


def warm(A, goal, m_star):
    """Compile / load :func:`evaluate` on a sample."""
    K = np.diag(np.full(8, 10.0))
    scale, offset = np.full(8, 2.0 / 512.0), np.ones(8)
    zeta = scale * goal.reshape(8) - offset
    y = np.array([goal[0, 0] + 2.0, goal[0, 1], 0.01, 0.01, 0.02, 0.03])
    evaluate(A, np.linalg.inv(A), m_star, np.array([0.0, 0.0, 1.0]), K, 8.0, scale, offset, zeta, 1e5, 0.0, 1.0,
             np.inf, np.inf, y)


__all__ = ["PlanStep", "evaluate", "warm"]
