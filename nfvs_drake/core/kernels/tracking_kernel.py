"""Tracking-law kernel: Υ from the chosen decomposition (eqs. 11–13), e_v, e_ω (eqs.
36–37), ω_c (40), v_c (41) and ż1* (42) — the arithmetic of
:func:`nfvs_drake.core.tracking_law.tracking_law` (the numpy reference) in one compiled call.

:func:`evaluate_branch` adds what the controller does around it, in the same call: the
choice among the decompositions (footnote 2, ``select_solution``), the reference's checks
(α_1 > 0, R a rotation, finite inputs) and the twist saturation (``saturate_twist``).
A status other than OK sends the caller to the reference, which raises with the words
for it or handles the case."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ..time_scaling import limit_factor
from .camera_kernel import a_e, a_e_inverse
from .jit import njit
from .rotation_kernels import axis_angle_from_rotation, is_rotation, l_omega_inverse, skew3
from .small_linalg import dot, mm, mv
from .status_codes import NO_SOLUTION, NOT_A_ROTATION, NOT_FINITE, OK

_limit_factor = njit(limit_factor)


class LawTerms(NamedTuple):
    """Eqs. (36)–(42) for one branch."""

    upsilon: np.ndarray  # Υ (6: px, px, 1, rad), eq. (11)
    e_v: np.ndarray  # (3) eq. (37)
    e_omega: np.ndarray  # (3, rad) eq. (36)
    v_c: np.ndarray  # (3, m/s) eq. (41)
    omega_c: np.ndarray  # (3, rad/s) eq. (40)
    z1_hat_dot: float  # m/s, eq. (42)


class BranchLaw(NamedTuple):
    """:func:`evaluate_branch`'s result."""

    status: int  # status_codes.OK, else the reason the reference must answer
    branch: int  # index of the chosen decomposition (-1 when none)
    upsilon: np.ndarray  # Υ (6)
    e_v: np.ndarray  # (3)
    e_omega: np.ndarray  # (3, rad)
    twist: np.ndarray  # (6: v_c m/s, ω_c rad/s), saturated
    saturation: float  # the factor applied to the twist (1 = none)
    z1_hat_dot: float  # m/s, of the unsaturated law (42)


@njit
def evaluate(A, A_inv, p, alpha1, R, y_d, yd_dot, z1_hat, K_omega, K_v, k2, k2_norm=0.0):
    """:class:`LawTerms` (Υ, e_v, e_ω, v_c, ω_c, ż1*) for pixels ``p`` (8), α_1 and R of the
    branch in use; ``k2_norm`` > 0 normalises the adaptation for a sampled camera (see
    :func:`nfvs_drake.core.tracking_law.tracking_law`)."""
    theta = axis_angle_from_rotation(R)
    upsilon = np.empty(6)
    upsilon[0], upsilon[1], upsilon[2] = p[0], p[1], -np.log(alpha1)
    upsilon[3:] = theta
    e_v = upsilon[:3] - y_d[:3]
    e_w = upsilon[3:] - y_d[3:]
    omega_c = mv(l_omega_inverse(theta), K_omega * e_w - yd_dot[3:])
    m1 = mv(A_inv, np.array([p[0], p[1], 1.0]))
    m1x = skew3(m1)
    v_c = (mv(a_e_inverse(A, p[0], p[1]), K_v * e_v - z1_hat * yd_dot[:3]) + mv(m1x, omega_c) * z1_hat) / alpha1
    W = mv(mm(a_e(A, p[0], p[1]), m1x), omega_c) - yd_dot[:3]
    z_dot = k2 * dot(e_v, W)
    if k2_norm > 0.0:  # the frame-rate bound (core/frame_rate_bound)
        z_dot = z_dot / (1.0 + k2 * k2_norm * dot(W, W))
    return LawTerms(upsilon, e_v, e_w, v_c, omega_c, z_dot)


@njit
def _evaluate_branch(A, A_inv, p, alphas, count, Rs, ns, n_ref, y_d, yd_dot, z1_hat, K_omega, K_v, k2, v_max,
                    omega_max, k2_norm):
    """:class:`BranchLaw` (status, chosen index, Υ, e_v, e_ω, twist (6, saturated),
    saturation factor, ż1*) for pixels ``p`` (8), the ``count`` decompositions (Rs, ns) of its homography and the normal
    ``n_ref`` the branch is chosen by (nearest n*: the first of the largest n*ᵀ n_ref).
    ``v_max`` / ``omega_max`` in m/s, rad/s (inf: no limit); ż1* is the unsaturated law's (42)."""
    upsilon, e_v, e_w, twist = np.zeros(6), np.zeros(3), np.zeros(3), np.zeros(6)
    if count == 0:
        return (NO_SOLUTION, -1, upsilon, e_v, e_w, twist, 1.0, 0.0)
    if not (np.all(np.isfinite(y_d)) and np.all(np.isfinite(yd_dot)) and np.isfinite(z1_hat)):
        return (NOT_FINITE, -1, upsilon, e_v, e_w, twist, 1.0, 0.0)
    best = 0
    for k in range(1, count):
        if dot(ns[k], n_ref) > dot(ns[best], n_ref):
            best = k
    R = Rs[best]
    if not (alphas[0] > 0.0 and is_rotation(R)):
        return (NOT_A_ROTATION, best, upsilon, e_v, e_w, twist, 1.0, 0.0)
    law = evaluate(A, A_inv, p, alphas[0], R, y_d, yd_dot, z1_hat, K_omega, K_v, k2, k2_norm)
    v_c, omega_c = law.v_c, law.omega_c
    s = _limit_factor(np.sqrt(dot(v_c, v_c)), np.sqrt(dot(omega_c, omega_c)), v_max, omega_max)
    twist[:3] = s * v_c
    twist[3:] = s * omega_c
    return (OK, best, law.upsilon, law.e_v, law.e_omega, twist, s, law.z1_hat_dot)


def evaluate_branch(*args) -> BranchLaw:
    """:class:`BranchLaw` of the compiled ``_evaluate_branch``, which returns a plain tuple (it crosses into
    Python faster than a named one)."""
    return BranchLaw._make(_evaluate_branch(*args))


def warm(A):
    """Compile / load :func:`evaluate_branch` (which holds :func:`evaluate`) on a sample."""
    p = np.array([130.0, 380.0, 390.0, 367.0, 400.0, 127.0, 143.0, 114.0])
    Rs, ns = np.zeros((4, 3, 3)), np.zeros((4, 3))
    Rs[0], ns[0] = np.eye(3), np.array([0.0, 0.0, 1.0])
    evaluate_branch(A, np.linalg.inv(A), p, np.ones(4), 1, Rs, ns, np.array([0.0, 0.0, 1.0]), np.zeros(6), np.zeros(6),
                    0.4, np.full(3, 0.3), np.ones(3), 0.04, np.inf, np.inf, 0.0)


__all__ = ["BranchLaw", "LawTerms", "NOT_A_ROTATION", "NOT_FINITE", "NO_SOLUTION", "OK", "evaluate", "evaluate_branch",
           "warm"]
