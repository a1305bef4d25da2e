"""Free-flying camera kernel: the target points in the camera frame and their pinhole
image (eq. 8; NaN for a point at or behind the camera), and the state derivative of
eq. (14) for the quaternion-and-position state — what
:class:`~nfvs_drake.systems.CameraKinematics` computes with numpy (the reference)."""

from __future__ import annotations

import numpy as np

from .jit import njit


@njit
def a_e(A, u, v):
    """A_e of eq. (15) at pixel (u, v): A with its last column minus (u, v, 0)."""
    Ae = A.copy()
    Ae[0, 2] -= u
    Ae[1, 2] -= v
    return Ae


@njit
def a_e_inverse(A, u, v):
    """A_e⁻¹ in closed form (A upper triangular, eq. 9)."""
    a1, a2, a3 = A[0, 0], A[0, 1], A[1, 1]
    c1, c2 = A[0, 2] - u, A[1, 2] - v
    M = np.eye(3)
    M[0, 0], M[0, 1], M[0, 2] = 1.0 / a1, -a2 / (a1 * a3), (a2 * c2 - a3 * c1) / (a1 * a3)
    M[1, 1], M[1, 2] = 1.0 / a3, -c2 / a3
    return M


@njit
def quat_to_matrix(q):
    w, x, y, z = q[0], q[1], q[2], q[3]
    R = np.empty((3, 3))
    R[0, 0], R[0, 1], R[0, 2] = 1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y - w * z), 2.0 * (x * z + w * y)
    R[1, 0], R[1, 1], R[1, 2] = 2.0 * (x * y + w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z - w * x)
    R[2, 0], R[2, 1], R[2, 2] = 2.0 * (x * z - w * y), 2.0 * (y * z + w * x), 1.0 - 2.0 * (x * x + y * y)
    return R


@njit
def view(x, points_W, A):
    """(m̄_i (N, 3) m, p̄ (2N,) px) for the state x = [q (w, x, y, z); p_WC]."""
    q = x[:4] / np.sqrt(x[0] ** 2 + x[1] ** 2 + x[2] ** 2 + x[3] ** 2)
    return _project(quat_to_matrix(q), x[4:7], points_W, A)


@njit
def body_view(X_WB, X_BC, points_W, A):
    """(R_WC, p_WC, m̄_i (N, 3) m, p̄ (2N,) px) for a camera fixed at X_BC (4×4) on a body at
    X_WB (4×4): X_WC = X_WB X_BC — :class:`~nfvs_drake.systems.ArmCamera` (the reference
    multiplies Drake's RigidTransforms and projects with numpy)."""
    R_WC = np.empty((3, 3))
    p_WC = np.empty(3)
    for i in range(3):
        for j in range(3):
            R_WC[i, j] = X_WB[i, 0] * X_BC[0, j] + X_WB[i, 1] * X_BC[1, j] + X_WB[i, 2] * X_BC[2, j]
        p_WC[i] = X_WB[i, 3] + (X_WB[i, 0] * X_BC[0, 3] + X_WB[i, 1] * X_BC[1, 3] + X_WB[i, 2] * X_BC[2, 3])
    P, feats = _project(R_WC, p_WC, points_W, A)
    return R_WC, p_WC, P, feats


@njit
def _project(R, p, points_W, A):
    """m̄_i = Rᵀ (p_Wi − p) and p̄_i = A m̄_i / z_i (NaN for z_i ≤ 0), R = R_WC, p = p_WC."""
    n = points_W.shape[0]
    P = np.empty((n, 3))
    feats = np.empty(2 * n)
    for i in range(n):
        d0, d1, d2 = points_W[i, 0] - p[0], points_W[i, 1] - p[1], points_W[i, 2] - p[2]
        for k in range(3):  # R_WCᵀ (p_Wi − p_WC)
            P[i, k] = R[0, k] * d0 + R[1, k] * d1 + R[2, k] * d2
        z = P[i, 2]
        if z > 0.0:
            mx, my = P[i, 0] / z, P[i, 1] / z
            feats[2 * i] = A[0, 0] * mx + A[0, 1] * my + A[0, 2]
            feats[2 * i + 1] = A[1, 1] * my + A[1, 2]
        else:
            feats[2 * i] = np.nan
            feats[2 * i + 1] = np.nan
    return P, feats


@njit
def derivative(x, twist):
    """ẋ: q̇ = ½ q ⊗ (0, ω_c) + 2(1 − ‖q‖²) q (norm-stabilised), ṗ_WC = R_WC v_c."""
    q = x[:4]
    nq = q[0] ** 2 + q[1] ** 2 + q[2] ** 2 + q[3] ** 2
    R = quat_to_matrix(q / np.sqrt(nq))
    v, w = twist[:3], twist[3:]
    out = np.empty(7)
    aw, ax, ay, az = q[0], q[1], q[2], q[3]
    out[0] = 0.5 * (-ax * w[0] - ay * w[1] - az * w[2])
    out[1] = 0.5 * (aw * w[0] + ay * w[2] - az * w[1])
    out[2] = 0.5 * (aw * w[1] - ax * w[2] + az * w[0])
    out[3] = 0.5 * (aw * w[2] + ax * w[1] - ay * w[0])
    for k in range(4):
        out[k] += 2.0 * (1.0 - nq) * q[k]
    for k in range(3):
        out[4 + k] = R[k, 0] * v[0] + R[k, 1] * v[1] + R[k, 2] * v[2]
    return out


__all__ = ["a_e", "a_e_inverse", "body_view", "derivative", "quat_to_matrix", "view"]
