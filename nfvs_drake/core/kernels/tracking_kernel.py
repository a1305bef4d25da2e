"""Tracking-law kernel: Υ from the chosen decomposition (eqs. 11–13), e_v, e_ω (eqs.
36–37), ω_c (40), v_c (41) and ż1* (42) — the arithmetic of
:func:`nfvs_drake.core.tracking_law.tracking_law` (the reference) in one compiled call."""

from __future__ import annotations

import numpy as np

from .jit import njit
from .planner_kernel import _a_e, _a_e_inverse
from .rotation_kernels import axis_angle_from_rotation, l_omega_inverse, skew3
from .small_linalg import dot, mm, mv


@njit
def evaluate(A, A_inv, p, alpha1, R, y_d, yd_dot, z1_hat, K_omega, K_v, k2):
    """(Υ, e_v, e_ω, v_c, ω_c, ż1*) for pixels ``p`` (8), α_1 and R of the branch in use."""
    theta = axis_angle_from_rotation(R)
    upsilon = np.empty(6)
    upsilon[0], upsilon[1], upsilon[2] = p[0], p[1], -np.log(alpha1)
    upsilon[3:] = theta
    e_v = upsilon[:3] - y_d[:3]
    e_w = upsilon[3:] - y_d[3:]
    omega_c = mv(l_omega_inverse(theta), K_omega * e_w - yd_dot[3:])
    m1 = mv(A_inv, np.array([p[0], p[1], 1.0]))
    m1x = skew3(m1)
    v_c = (mv(_a_e_inverse(A, p[0], p[1]), K_v * e_v - z1_hat * yd_dot[:3]) + mv(m1x, omega_c) * z1_hat) / alpha1
    z_dot = k2 * dot(e_v, mv(mm(_a_e(A, p[0], p[1]), m1x), omega_c) - yd_dot[:3])
    return upsilon, e_v, e_w, v_c, omega_c, z_dot


def warm(A):
    """Compile / load :func:`evaluate` on a sample."""
    p = np.array([130.0, 380.0, 390.0, 367.0, 400.0, 127.0, 143.0, 114.0])
    evaluate(A, np.linalg.inv(A), p, 1.0, np.eye(3), np.zeros(6), np.zeros(6), 0.4, np.full(3, 0.3), np.ones(3), 0.04)


__all__ = ["evaluate", "warm"]
