"""The desired-pose → desired-image map Π(Υ_d) (eq. 19) and its Jacobian L_Υd (eqs. 24–27).

Υ_d = [u_d1, v_d1, −ln α_d1, Θ_dᵀ]ᵀ (eqs. 20–22) is the desired camera pose: pixels of
point 1 (px), the log depth ratio, and the axis-angle of R_d (rad). Π is built from
eq. (6) with the goal normalised coordinates m_i* = A⁻¹ p_i* and the plane normal n*:
    x_fd/d* = (m_d1/α_d1 − R_d m_1*) / (n*ᵀ m_1*),   H_d = R_d + (x_fd/d*) n*ᵀ,
    m_di = α_di H_d m_i*,  p_di = A m_di.
The images it produces therefore satisfy the rigid-body constraints exactly.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .camera_model import a_e, a_e_inverse, check_intrinsics, normalized_coordinates
from .rotations import l_omega_inverse, rotation_from_axis_angle, skew


@dataclasses.dataclass(frozen=True)
class DesiredImage:
    """Quantities of the desired view F_d computed by :meth:`PoseImageMap.image`."""

    features: np.ndarray  # p̄_d (8,), px
    pixels_h: np.ndarray  # p_di homogeneous (4, 3)
    m: np.ndarray  # m_di normalised coordinates (4, 3)
    alphas: np.ndarray  # α_di = z_i*/z_di (4,)
    beta: np.ndarray  # β_i = z_di/d (eq. 26–27), 1/m… dimensionless (4,)
    R_d: np.ndarray  # rotation goal → desired
    t_d: np.ndarray  # x_fd/d*


class PoseImageMap:
    """Π(Υ_d) of eq. (19) and L_Υd = Ī T of eqs. (24)–(25).

    Args:
        A: intrinsic matrix (eq. 9).
        goal_features: p̄* (8,), px.
        n_star: unit normal of the target plane in the goal frame (n*ᵀ m_i* > 0).
    """

    def __init__(self, A, goal_features, n_star):
        self.A = check_intrinsics(A)
        self.goal_pixels = np.asarray(goal_features, dtype=float).reshape(4, 2)
        self.m_star = np.ascontiguousarray(normalized_coordinates(self.A, self.goal_pixels))  # C order for the kernel
        self.A_inv = np.linalg.inv(self.A)
        n = np.asarray(n_star, dtype=float).reshape(3)
        if not np.all(np.isfinite(n)) or np.linalg.norm(n) == 0:
            raise ValueError("PoseImageMap: n* must be a finite non-zero vector")
        self.n_star = n / np.linalg.norm(n)
        if np.any(self.m_star @ self.n_star <= 0.0):
            raise ValueError("PoseImageMap: n* must satisfy n*ᵀ m_i* > 0 (target plane in front of the goal camera)")

    @staticmethod
    def upsilon_from(features, alpha1: float, theta_vec) -> np.ndarray:
        """Υ = [u_1, v_1, −ln α_1, Θᵀ]ᵀ (eqs. 11–13, 20–22)."""
        p = np.asarray(features, dtype=float).reshape(-1)
        if not alpha1 > 0:
            raise ValueError(f"depth ratio α_1 must be positive, got {alpha1}")
        return np.concatenate([[p[0], p[1], -np.log(alpha1)], np.asarray(theta_vec, dtype=float).reshape(3)])

    def image(self, upsilon_d) -> DesiredImage:
        """Evaluate Π(Υ_d): the desired image and the depth ratios of eq. (6)."""
        y = np.asarray(upsilon_d, dtype=float).reshape(6)
        if not np.all(np.isfinite(y)):
            raise ValueError("PoseImageMap: Υ_d contains NaN or inf")
        R_d = rotation_from_axis_angle(y[3:])
        alpha1 = np.exp(-y[2])
        m_d1 = self.A_inv @ np.array([y[0], y[1], 1.0])
        t_d = (m_d1 / alpha1 - R_d @ self.m_star[0]) / (self.n_star @ self.m_star[0])
        H_d = R_d + np.outer(t_d, self.n_star)
        q = self.m_star @ H_d.T
        if np.any(q[:, 2] <= 0.0):
            raise ValueError("PoseImageMap: Υ_d puts a target point at or behind the desired camera")
        alphas = 1.0 / q[:, 2]
        m = q * alphas[:, None]
        ph = m @ self.A.T
        denom = m @ (R_d @ self.n_star)  # n*ᵀ R_dᵀ m_di = d / z_di
        if np.any(denom <= 0.0):
            raise ValueError("PoseImageMap: Υ_d puts the desired camera behind the target plane")
        return DesiredImage(
            features=ph[:, :2].reshape(8), pixels_h=ph, m=m, alphas=alphas, beta=1.0 / denom, R_d=R_d, t_d=t_d
        )

    def features(self, upsilon_d) -> np.ndarray:
        """p̄_d = Π(Υ_d) (8,), px."""
        return self.image(upsilon_d).features

    def jacobian(self, upsilon_d, image: DesiredImage | None = None) -> np.ndarray:
        """L_Υd = ∂p̄_d/∂Υ_d = Ī T (8×6), eqs. (24)–(25), with β_i of eq. (27)."""
        img = self.image(upsilon_d) if image is None else image
        y = np.asarray(upsilon_d, dtype=float).reshape(6)
        Lw_inv = l_omega_inverse(y[3:])
        Ae1_inv = a_e_inverse(self.A, *img.pixels_h[0, :2])
        L = np.zeros((8, 6))
        L[0:2, 0:3] = np.eye(3)[:2]
        for i in range(1, 4):
            r = img.beta[0] / img.beta[i]  # z_d1 / z_di
            Aei = a_e(self.A, *img.pixels_h[i, :2])
            L[2 * i : 2 * i + 2, 0:3] = (r * Aei @ Ae1_inv)[:2]
            L[2 * i : 2 * i + 2, 3:6] = (Aei @ skew(r * img.m[0] - img.m[i]) @ Lw_inv)[:2]
        return L
