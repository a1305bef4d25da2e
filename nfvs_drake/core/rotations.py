"""Rotation helpers of the paper: skew matrices, axis-angle (eqs. 13, 17) and L_ω (eq. 16).

Conventions (paper, section 2): R maps goal-frame coordinates to current-frame
coordinates (eq. 1). For a camera moving with angular velocity ω_c (rad/s, expressed in
its own frame) one has Ṙ = −[ω_c]ₓ R and, with Θ = μθ the axis-angle of R,
Θ̇ = −L_ω ω_c (eqs. 14, 16). All angles are in rad.
"""

from __future__ import annotations

import math

import numpy as np

SMALL_ANGLE = 1e-4  # rad; below this the closed forms switch to Taylor series


def skew(v) -> np.ndarray:
    """Return the 3×3 skew-symmetric matrix [v]ₓ with [v]ₓ w = v × w."""
    x, y, z = np.asarray(v, dtype=float).reshape(3)
    return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])


def vee(S) -> np.ndarray:
    """Inverse of :func:`skew` applied to the skew part of ``S``."""
    S = np.asarray(S, dtype=float)
    return 0.5 * np.array([S[2, 1] - S[1, 2], S[0, 2] - S[2, 0], S[1, 0] - S[0, 1]])


def rotation_from_axis_angle(theta_vec) -> np.ndarray:
    """Rodrigues' formula: R = exp([Θ]ₓ) for the axis-angle vector Θ = μθ (rad), eq. (13)."""
    w = np.asarray(theta_vec, dtype=float).reshape(3)
    th = float(np.linalg.norm(w))
    W = skew(w)
    if th < SMALL_ANGLE:
        a = 1.0 - th**2 / 6.0
        b = 0.5 - th**2 / 24.0
    else:
        a = np.sin(th) / th
        b = (1.0 - np.cos(th)) / th**2
    return np.eye(3) + a * W + b * (W @ W)


def axis_angle_from_rotation(R) -> np.ndarray:
    """Axis-angle vector Θ = μθ of a rotation matrix with 0 ≤ θ ≤ π (eqs. 17–18).

    Uses eq. (17) where it is well conditioned and switches to the symmetric part of R
    near θ = π (where sin θ → 0) and to the first-order series near θ = 0.
    Raises ``ValueError`` when ``R`` is not a rotation matrix (tolerance 1e-6).
    """
    R = np.asarray(R, dtype=float)
    if R.shape != (3, 3) or not np.all(np.isfinite(R)):
        raise ValueError(f"axis_angle_from_rotation: expected a finite 3×3 matrix, got {R!r}")
    if np.linalg.norm(R.T @ R - np.eye(3)) > 1e-6 or np.linalg.det(R) < 0.0:
        raise ValueError("axis_angle_from_rotation: the matrix is not a rotation (RᵀR ≠ I or det < 0)")
    s_vec = vee(R)  # = sin(θ) μ
    s = float(np.linalg.norm(s_vec))
    c = 0.5 * (np.trace(R) - 1.0)
    below_pi = axis_angle_from_terms(s_vec, s, c)
    if below_pi is not None:
        return below_pi
    theta = angle_from_terms(s, c)
    # Near π: μμᵀ = ((R + Rᵀ)/2 − cos θ I) / (1 − cos θ).
    M = (0.5 * (R + R.T) - c * np.eye(3)) / (1.0 - c)
    k = int(np.argmax(np.diag(M)))
    mu = M[:, k] / np.sqrt(max(M[k, k], 1e-300))
    if s > 1e-12 and mu @ s_vec < 0.0:
        mu = -mu
    return theta * mu / np.linalg.norm(mu)


def angle_from_terms(s: float, c: float) -> float:
    """θ (rad, 0 ≤ θ ≤ π) from sin θ (``s`` ≥ 0) and cos θ (``c``, clipped to [−1, 1])."""
    return float(np.arctan2(s, np.clip(c, -1.0, 1.0)))


def axis_angle_from_terms(s_vec, s: float, c: float) -> np.ndarray | None:
    """Θ of eq. (17) from sin θ μ (``s_vec``, the vee of R's skew part), its norm ``s`` and
    cos θ (``c``), with the first-order series near θ = 0 — what
    :func:`axis_angle_from_rotation` returns below θ = π − 10⁻³; None nearer π, where it needs
    the symmetric part of R."""
    theta = angle_from_terms(s, c)
    if theta < SMALL_ANGLE:
        return s_vec * (1.0 + theta**2 / 6.0)
    if theta < np.pi - 1e-3:
        return s_vec * (theta / s)
    return None


def _l_omega_coefficient(theta: float) -> float:
    """(1 − sinc θ / sinc²(θ/2)) / θ², the coefficient of [Θ]ₓ² in eq. (16)."""
    if theta < 1e-2:
        return 1.0 / 12.0 + theta**2 / 720.0
    return (1.0 - theta * (1.0 + np.cos(theta)) / (2.0 * np.sin(theta))) / theta**2


def l_omega(theta_vec) -> np.ndarray:
    """L_ω(θ, μ) of eq. (16): Θ̇ = −L_ω ω_c.  Θ = μθ in rad; dimensionless result.

    L_ω = I − (θ/2)[μ]ₓ + (1 − sinc θ / sinc²(θ/2)) [μ]ₓ²; singular at θ = 2π only.
    """
    w = np.asarray(theta_vec, dtype=float).reshape(3)
    th = float(np.linalg.norm(w))
    W = skew(w)
    return np.eye(3) - 0.5 * W + _l_omega_coefficient(th) * (W @ W)


def l_omega_inverse(theta_vec) -> np.ndarray:
    """Closed-form inverse of :func:`l_omega` (the left Jacobian of SO(3)).

    L_ω⁻¹ = I + ((1 − cos θ)/θ²)[Θ]ₓ + ((θ − sin θ)/θ³)[Θ]ₓ².
    """
    w = np.asarray(theta_vec, dtype=float).reshape(3)
    th = float(np.linalg.norm(w))
    W = skew(w)
    if th < 1e-2:
        a = 0.5 - th**2 / 24.0
        b = 1.0 / 6.0 - th**2 / 120.0
    else:
        a = (1.0 - np.cos(th)) / th**2
        b = (th - np.sin(th)) / th**3
    return np.eye(3) + a * W + b * (W @ W)


def finite_vector(v) -> bool:
    """np.isfinite(v).all() for a short vector, in plain floats (cheaper per call)."""
    return all(map(math.isfinite, np.asarray(v, dtype=float).tolist()))


def vector_norm(v) -> float:
    """‖v‖ of a short vector in plain floats."""
    return math.sqrt(sum(x * x for x in np.asarray(v, dtype=float).tolist()))


def angle_deg(a, b) -> float:
    """Angle between two unit vectors, deg."""
    c = float(a[0] * b[0] + a[1] * b[1] + a[2] * b[2])
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))
