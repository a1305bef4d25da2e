"""Adaptive homography-based tracking law of section 4 (eqs. 36–42) and V2 (eq. 47).

All quantities come from pixels: the current features p̄ (px), the goal features p̄*,
the intrinsics A and a prior n* for the decomposition (held by a
:class:`~nfvs_drake.core.homography.HomographyEstimator`), and the planner's Υ_d, Υ̇_d.
Outputs: camera linear velocity v_c (m/s) and angular velocity ω_c (rad/s), both
expressed in the current camera frame F, and the update ż1* (m/s) of the depth estimate.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .camera_model import a_e, a_e_inverse
from .homography_estimator import HomographyEstimate, HomographyEstimator
from .pose_image_map import PoseImageMap
from .rotations import axis_angle_from_rotation, l_omega_inverse, skew


@dataclasses.dataclass(frozen=True)
class TrackingGains:
    """K_v, K_ω (diagonal entries) and adaptation gain k2 of eqs. (40)–(42)."""

    K_v: tuple = (1.0, 1.0, 1.0)
    K_omega: tuple = (0.3, 0.3, 0.3)
    k2: float = 0.04
    # c = T / (β K_v,min) of the normalised adaptation on a sampled camera (core/frame_rate_bound),
    # s; 0: the paper's law (42) unchanged (a continuous camera).
    adaptation_normaliser: float = 0.0

    def __post_init__(self):
        if len(self.K_v) != 3 or len(self.K_omega) != 3 or min(*self.K_v, *self.K_omega) <= 0 or self.k2 <= 0:
            raise ValueError("tracking gains: K_v and K_ω need 3 positive entries and k2 must be positive")
        if not (math.isfinite(self.adaptation_normaliser) and self.adaptation_normaliser >= 0):
            raise ValueError("tracking gains: the adaptation normaliser must be finite and >= 0")
        # The diagonals as float arrays, made once (the compiled law takes arrays).
        object.__setattr__(self, "K_v_array", np.asarray(self.K_v, dtype=float))
        object.__setattr__(self, "K_omega_array", np.asarray(self.K_omega, dtype=float))


@dataclasses.dataclass(frozen=True)
class TrackingResult:
    """Outputs of :func:`tracking_law` (one evaluation of eqs. 36–42)."""

    v_c: np.ndarray  # m/s, camera frame (eq. 41)
    omega_c: np.ndarray  # rad/s, camera frame (eq. 40)
    z1_hat_dot: float  # m/s (eq. 42)
    e_v: np.ndarray  # translational error p_e1 − p_ed1 (px, px, 1) (eq. 37)
    e_omega: np.ndarray  # rotational error Θ − Θ_d (rad) (eq. 36)
    upsilon: np.ndarray  # measured pose Υ (eq. 11)
    alpha1: float  # depth ratio α_1 (eq. 5)
    gamma: float  # distance ratio d/d* (eq. 55)
    homography: HomographyEstimate


def measured_pose(features, estimator: HomographyEstimator, n_reference=None) -> tuple[np.ndarray, HomographyEstimate]:
    """Υ = [u_1, v_1, −ln α_1, Θᵀ]ᵀ (eqs. 11–13) from pixels, via the homography that
    ``estimator`` (prepared for the goal image, A and the prior n*) estimates; of the two
    decompositions the one whose n* is nearest to ``n_reference`` (default: the prior)."""
    est = estimator.estimate(features, n_reference)
    theta = axis_angle_from_rotation(est.R)
    return PoseImageMap.upsilon_from(features, est.alphas[0], theta), est


def tracking_law(estimator: HomographyEstimator, features, upsilon_d, upsilon_d_dot, z1_hat: float,
                 gains: TrackingGains, n_reference=None) -> TrackingResult:
    """Evaluate ω_c (40), v_c (41) and ż1* (42) for the current ``features`` (8, px): the
    numpy reference of section 4 (``core/kernels/tracking_kernel.py`` restates it compiled;
    :meth:`AdaptiveHomographyController.law <nfvs_drake.systems.AdaptiveHomographyController.law>`
    chooses between the two). Raises ``ValueError``, with the words, for degenerate input.

    ``estimator`` holds the goal image p̄*, the intrinsics A and the prior n* used to pick
    the decomposition (footnote 2); Υ_d, Υ̇_d come from the planner, ẑ1* (m) is the
    adaptive depth estimate. ``n_reference``: the normal the decomposition branch is chosen
    by (nearest n*; default the estimator's prior).

    ω_c = L_ω⁻¹ (K_ω e_ω − Θ̇_d)
    v_c = (1/α_1) A_e1⁻¹ (K_v e_v − ẑ1* ṗ_ed1) + (1/α_1) [m_1]ₓ ω_c ẑ1*
    ż1* = k2 e_vᵀ W / (1 + k2 c ‖W‖²),  W = A_e1 [m_1]ₓ ω_c − ṗ_ed1

    with c = ``gains.adaptation_normaliser``: 0 gives the paper's eq. (42); a sampled camera
    uses c = T/(β K_v,min), the frame-rate bound of :mod:`nfvs_drake.core.frame_rate_bound`.
    """
    A = estimator.A
    y_d = np.asarray(upsilon_d, dtype=float).reshape(6)
    yd_dot = np.asarray(upsilon_d_dot, dtype=float).reshape(6)
    # One sum is finite when every entry is (a NaN or ±inf anywhere makes it NaN or ±inf); only
    # a sum that is not — also huge finite entries that overflow — needs the entry-wise check.
    if not math.isfinite(float(y_d.sum() + yd_dot.sum()) + float(z1_hat)) and not (
            np.isfinite(y_d).all() and np.isfinite(yd_dot).all() and np.isfinite(z1_hat)):
        raise ValueError("tracking_law: Υ_d, Υ̇_d and ẑ1* must be finite")
    upsilon, est = measured_pose(features, estimator, n_reference)
    p = np.asarray(features, dtype=float).reshape(-1)
    e_v = upsilon[:3] - y_d[:3]  # (37)
    e_w = upsilon[3:] - y_d[3:]  # (36)
    omega_c = l_omega_inverse(upsilon[3:]) @ (np.asarray(gains.K_omega) * e_w - yd_dot[3:])  # (40)
    alpha1 = float(est.alphas[0])
    m1 = estimator.A_inv @ np.array([p[0], p[1], 1.0])
    Ae1 = a_e(A, p[0], p[1])
    m1x = skew(m1)
    v_c = (a_e_inverse(A, p[0], p[1]) @ (np.asarray(gains.K_v) * e_v - z1_hat * yd_dot[:3])
           + m1x @ omega_c * z1_hat) / alpha1  # (41)
    W = Ae1 @ m1x @ omega_c - yd_dot[:3]
    z_dot = gains.k2 * float(e_v @ W)  # (42)
    if gains.adaptation_normaliser > 0:  # normalised on a sampled camera (core/frame_rate_bound)
        z_dot /= 1.0 + gains.k2 * gains.adaptation_normaliser * float(W @ W)
    return TrackingResult(v_c=v_c, omega_c=omega_c, z1_hat_dot=z_dot, e_v=e_v, e_omega=e_w, upsilon=upsilon,
                          alpha1=alpha1, gamma=est.gamma, homography=est)


def lyapunov_v2(e_omega, e_v, z1_true: float, z1_hat, k2: float):
    """V2 = ½ e_ωᵀe_ω + (z1*/2) e_vᵀe_v + (1/2k2)(z1* − ẑ1*)² (eq. 47). Vectorised over rows."""
    e_omega = np.atleast_2d(e_omega)
    e_v = np.atleast_2d(e_v)
    z_tilde = z1_true - np.asarray(z1_hat, dtype=float).reshape(-1)
    return 0.5 * np.sum(e_omega**2, axis=1) + 0.5 * z1_true * np.sum(e_v**2, axis=1) + z_tilde**2 / (2.0 * k2)
