"""Desired camera twist (eq. B.3), the speed-limiting time scaling of the planner and the
whole-vector saturation of a commanded twist.

The planner's raw eq. (28) ends with a fast phase whose camera speeds exceed any arm.
A positive scalar factor s(Υ_d) on Υ̇_d re-parametrises time along the same image path
(see :class:`~nfvs_drake.systems.planner.NavigationFunctionPlanner`).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .camera_model import a_e
from .rotations import l_omega_inverse, skew


@dataclasses.dataclass(frozen=True)
class SpeedLimits:
    """Bounds on the desired camera twist: ‖v_cd‖ ≤ v_max (m/s), ‖ω_cd‖ ≤ ω_max (rad/s).

    ``z1_star_max_m`` is an upper bound of the unknown goal depth z1* (m) used to evaluate
    eq. (B.3); the true z1* is never needed.
    """

    v_max_mps: float
    omega_max_radps: float
    z1_star_max_m: float

    def __post_init__(self):
        if min(self.v_max_mps, self.omega_max_radps, self.z1_star_max_m) <= 0:
            raise ValueError("speed limits and the z1* bound must be positive")


def desired_camera_twist(pose_image_map, upsilon_d, upsilon_d_dot, image=None, z1_star_m=None):
    """(v_cd, ω_cd) of eq. (B.3) for a given Υ̇_d.

    ω_cd = −L_ωd⁻¹ Θ̇_d;  v_cd = −z_d1 A_ed1⁻¹ ṗ_ed1 − z_d1 [m_d1]ₓ L_ωd⁻¹ Θ̇_d,
    with z_d1 = z1*/α_d1. When ``z1_star_m`` is None, v_cd is returned per metre of z1*.
    """
    img = pose_image_map.image(upsilon_d) if image is None else image
    y = np.asarray(upsilon_d, dtype=float)
    yd = np.asarray(upsilon_d_dot, dtype=float)
    z1 = 1.0 if z1_star_m is None else float(z1_star_m)
    z_d1 = z1 / img.alphas[0]
    Lw_inv = l_omega_inverse(y[3:])
    w_cd = -Lw_inv @ yd[3:]
    Aed1 = a_e(pose_image_map.A, *img.pixels_h[0, :2])
    v_cd = -z_d1 * np.linalg.solve(Aed1, yd[:3]) + z_d1 * skew(img.m[0]) @ w_cd
    return v_cd, w_cd


def limit_factor(v_norm: float, omega_norm: float, v_max: float, omega_max: float) -> float:
    """s = min(1, v_max/‖v‖, ω_max/‖ω‖) ∈ (0, 1] for speeds ‖v‖ (m/s), ‖ω‖ (rad/s) and their
    bounds (``math.inf``: no bound). The one factor of the planner's time scaling and of every
    twist saturation: :func:`time_scaling_factor`, :func:`saturate_twist` and the compiled
    kernels (``core/kernels``, which compile this very function) all call it."""
    s = 1.0
    if v_norm > v_max:
        s = min(s, v_max / v_norm)
    if omega_norm > omega_max:
        s = min(s, omega_max / omega_norm)
    return s


def time_scaling_factor(v_cd, omega_cd, limits: SpeedLimits | None) -> float:
    """s = min(1, v_max/‖v_cd‖, ω_max/‖ω_cd‖) ∈ (0, 1] (:func:`limit_factor`); 1 when
    ``limits`` is None."""
    if limits is None:
        return 1.0
    return limit_factor(float(np.linalg.norm(v_cd)), float(np.linalg.norm(omega_cd)), limits.v_max_mps,
                        limits.omega_max_radps)


def saturate_twist(v_c, omega_c, v_max: float | None, omega_max: float | None):
    """Scale the whole twist by one factor (:func:`limit_factor`) so ‖v‖ ≤ v_max (m/s) and
    ‖ω‖ ≤ ω_max (rad/s), direction kept; None: no bound. Returns (v, ω, factor)."""
    s = limit_factor(float(np.linalg.norm(v_c)), float(np.linalg.norm(omega_c)),
                     math.inf if v_max is None else v_max, math.inf if omega_max is None else omega_max)
    return s * np.asarray(v_c), s * np.asarray(omega_c), s
