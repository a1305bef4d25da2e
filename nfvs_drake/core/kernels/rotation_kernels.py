"""Rotation kernels: [v]ₓ, Rodrigues (eq. 13), Θ from R (eqs. 17–18), L_ω⁻¹ (eq. 16).
Same branches and thresholds as :mod:`nfvs_drake.core.rotations` (the reference)."""

from __future__ import annotations

import numpy as np

from .jit import njit
from .small_linalg import det3, dot, mm

SMALL_ANGLE = 1e-4  # rad, as rotations.SMALL_ANGLE


@njit
def skew3(v):
    """[v]ₓ (3×3)."""
    S = np.zeros((3, 3))
    S[0, 1], S[0, 2] = -v[2], v[1]
    S[1, 0], S[1, 2] = v[2], -v[0]
    S[2, 0], S[2, 1] = -v[1], v[0]
    return S


@njit
def cross3(a, b):
    out = np.empty(3)
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]
    return out


@njit
def rotation_from_axis_angle(w):
    """R = exp([Θ]ₓ), eq. (13)."""
    th = np.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
    W = skew3(w)
    if th < SMALL_ANGLE:
        a = 1.0 - th ** 2 / 6.0
        b = 0.5 - th ** 2 / 24.0
    else:
        a = np.sin(th) / th
        b = (1.0 - np.cos(th)) / th ** 2
    return np.eye(3) + a * W + b * mm(W, W)


@njit
def axis_angle_from_rotation(R):
    """Θ = μθ, 0 ≤ θ ≤ π (eqs. 17–18); the caller has checked R is a rotation."""
    s_vec = 0.5 * np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    s = np.sqrt(dot(s_vec, s_vec))
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    theta = np.arctan2(s, min(max(c, -1.0), 1.0))
    if theta < SMALL_ANGLE:
        return s_vec * (1.0 + theta ** 2 / 6.0)
    if theta < np.pi - 1e-3:
        return s_vec * (theta / s)
    M = (0.5 * (R + R.T) - c * np.eye(3)) / (1.0 - c)
    k = 0
    for j in range(1, 3):
        if M[j, j] > M[k, k]:
            k = j
    mu = M[:, k] / np.sqrt(max(M[k, k], 1e-300))
    if s > 1e-12 and dot(mu, s_vec) < 0.0:
        mu = -mu
    return theta * mu / np.sqrt(dot(mu, mu))


@njit
def is_rotation(R) -> bool:
    """The reference's test: ‖RᵀR − I‖_F ≤ 1e-6 and det R ≥ 0, all finite."""
    if not np.all(np.isfinite(R)):
        return False
    E = mm(R.T, R) - np.eye(3)
    return np.sqrt(np.sum(E * E)) <= 1e-6 and det3(R) >= 0.0


@njit
def l_omega_inverse(w):
    """L_ω⁻¹ = I + ((1 − cos θ)/θ²)[Θ]ₓ + ((θ − sin θ)/θ³)[Θ]ₓ² (inverse of eq. 16)."""
    th = np.sqrt(w[0] * w[0] + w[1] * w[1] + w[2] * w[2])
    W = skew3(w)
    if th < 1e-2:
        a = 0.5 - th ** 2 / 24.0
        b = 1.0 / 6.0 - th ** 2 / 120.0
    else:
        a = (1.0 - np.cos(th)) / th ** 2
        b = (th - np.sin(th)) / th ** 3
    return np.eye(3) + a * W + b * mm(W, W)


__all__ = ["axis_angle_from_rotation", "cross3", "is_rotation", "l_omega_inverse", "rotation_from_axis_angle",
           "skew3"]
