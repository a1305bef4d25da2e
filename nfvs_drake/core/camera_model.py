"""Pinhole camera model of the paper: intrinsics A (eqs. 9, 56), projection (eqs. 4, 7–8)
and the extended-coordinate matrix A_e (eq. 15).

Units: pixel coordinates in px, Euclidean coordinates in m, focal length in mm and
scaling factors in px/mm (so f·k is in px).
"""

from __future__ import annotations

import numpy as np


def intrinsic_matrix(
    f_mm: float = 12.5,
    ku_px_per_mm: float = 101.4,
    kv_px_per_mm: float = 101.4,
    u0_px: float = 257.0,
    v0_px: float = 253.0,
    phi_rad: float = np.pi / 2,
) -> np.ndarray:
    """Calibration matrix A of eq. (56) (defaults: the paper's camera, section 5).

    A = [[f k_u, −f k_u cot φ, u0], [0, f k_v / sin φ, v0], [0, 0, 1]].
    """
    if f_mm <= 0 or ku_px_per_mm <= 0 or kv_px_per_mm <= 0:
        raise ValueError("intrinsic_matrix: focal length and pixel scale factors must be positive")
    if not 0.0 < phi_rad < np.pi:
        raise ValueError("intrinsic_matrix: the angle φ between the camera axes must lie in (0, π) rad")
    cot_phi = np.cos(phi_rad) / np.sin(phi_rad)
    if abs(cot_phi) < 1e-15:
        cot_phi = 0.0
    return np.array(
        [
            [f_mm * ku_px_per_mm, -f_mm * ku_px_per_mm * cot_phi, u0_px],
            [0.0, f_mm * kv_px_per_mm / np.sin(phi_rad), v0_px],
            [0.0, 0.0, 1.0],
        ]
    )


def check_intrinsics(A) -> np.ndarray:
    """Validate the upper-triangular form of eq. (9); return A as a float array."""
    A = np.asarray(A, dtype=float)
    if A.shape != (3, 3) or not np.all(np.isfinite(A)):
        raise ValueError(f"camera intrinsics must be a finite 3×3 matrix, got shape {A.shape}")
    if abs(A[1, 0]) + abs(A[2, 0]) + abs(A[2, 1]) > 0 or A[2, 2] != 1.0:
        raise ValueError("camera intrinsics must have the form of eq. (9): [[a1,a2,a4],[0,a3,a5],[0,0,1]]")
    if A[0, 0] <= 0 or A[1, 1] <= 0:
        raise ValueError("camera intrinsics: a1 and a3 (focal lengths in px) must be positive")
    return A


def project_points(A, points_in_camera, min_depth_m: float = 1e-9) -> np.ndarray:
    """Pixel coordinates p_i = A m_i, m_i = m̄_i / z_i (eqs. 4, 8).

    ``points_in_camera`` is (N, 3) in m, expressed in the camera frame (+z forward).
    Returns (N, 2) in px. Raises ``ValueError`` when a point lies at or behind the
    camera's image plane (z ≤ ``min_depth_m``).
    """
    P = np.asarray(points_in_camera, dtype=float).reshape(-1, 3)
    z = P[:, 2]
    if np.any(~np.isfinite(P)):
        raise ValueError("project_points: point coordinates contain NaN or inf")
    if np.any(z <= min_depth_m):
        bad = np.flatnonzero(z <= min_depth_m).tolist()
        raise ValueError(
            f"project_points: target point(s) {bad} at depth {z[bad]} m are at or behind the "
            "camera; move the camera in front of the target plane"
        )
    m = P / z[:, None]
    p = m @ np.asarray(A, dtype=float).T
    return p[:, :2]


def project_points_or_nan(A, points_in_camera) -> np.ndarray:
    """p̄ (2N,), px, of (N, 3) camera-frame points (eq. 8); NaN for a point at or behind the
    camera (the run monitor stops the simulation before such a value is used)."""
    P = np.asarray(points_in_camera, dtype=float)
    z = P[:, 2]
    m = P / np.where(z > 0, z, np.nan)[:, None]  # no division by zero: NaN where z ≤ 0
    return (m @ np.asarray(A).T)[:, :2].reshape(-1)


def normalized_coordinates(A, pixels) -> np.ndarray:
    """m_i = A⁻¹ p_i (eq. 8) for (N, 2) pixels; returns (N, 3) with third entry 1."""
    p = np.asarray(pixels, dtype=float).reshape(-1, 2)
    ph = np.column_stack([p, np.ones(len(p))])
    return np.linalg.solve(np.asarray(A, dtype=float), ph.T).T


def a_e_inverse(A, u: float, v: float) -> np.ndarray:
    """A_e(u, v)⁻¹ in closed form (A_e is upper triangular with unit corner)."""
    a1, a2, a3 = A[0, 0], A[0, 1], A[1, 1]
    c1, c2 = A[0, 2] - u, A[1, 2] - v
    return np.array([[1.0 / a1, -a2 / (a1 * a3), (a2 * c2 - a3 * c1) / (a1 * a3)],
                     [0.0, 1.0 / a3, -c2 / a3],
                     [0.0, 0.0, 1.0]])


def a_e(A, u: float, v: float) -> np.ndarray:
    """A_e(u, v) = A − [[0,0,u],[0,0,v],[0,0,0]] of eq. (15) (invertible for a1, a3 > 0)."""
    Ae = np.array(A, dtype=float, copy=True)
    Ae[0, 2] -= u
    Ae[1, 2] -= v
    return Ae


def point_rates(points_in_camera, twist) -> np.ndarray:
    """d/dt m̄_i = −v_c + [m̄_i]ₓ ω_c (Appendix A) of world-fixed points (N, 3) seen from a
    camera moving with ``twist`` = [v_c m/s; ω_c rad/s] in its own frame; (N, 3), m/s.
    Batched: points (S, N, 3) and twists (S, 6) give (S, N, 3)."""
    P = np.asarray(points_in_camera, dtype=float)
    tw = np.asarray(twist, dtype=float)
    batched = P.ndim == 3
    P, tw = (P, tw.reshape(-1, 6)) if batched else (P.reshape(1, -1, 3), tw.reshape(1, 6))
    Pd = -tw[:, None, :3] + np.cross(P, tw[:, None, 3:])
    return Pd if batched else Pd[0]


def feature_rates(A, points_in_camera, twist) -> np.ndarray:
    """ṗ̄ (2N,), px/s: the image velocity of the points' projections p_i = A m̄_i / z_i (eq. 8)
    under the camera twist (:func:`point_rates`). Batched: (S, N, 3) and (S, 6) give (S, 2N)."""
    P = np.asarray(points_in_camera, dtype=float)
    batched = P.ndim == 3
    P = P if batched else P.reshape(1, -1, 3)
    Pd = point_rates(P, np.asarray(twist, dtype=float).reshape(-1, 6))
    z, zd = P[..., 2:3], Pd[..., 2:3]
    m_dot = (Pd * z - P * zd) / (z * z)  # d/dt (m̄ / z)
    rates = (m_dot @ np.asarray(A, dtype=float).T)[..., :2].reshape(len(P), -1)
    return rates if batched else rates[0]
