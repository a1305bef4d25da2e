"""Baseline kernel: the IBVS twist v_c = −λ L̂⁺ (s − s*) of
:func:`nfvs_drake.core.baseline_laws.ibvs_twist` (the numpy reference, Chaumette & Hutchinson
2006, eqs. 3–5) in one compiled call — the interaction matrices with the reference's
arithmetic, element by element, and the pseudo-inverse through numpy's own LAPACK and BLAS
(:mod:`.lapack_calls`), so the twist is the reference's bit for bit.

``ibvs_twist(gesdd, gemm, gemv, xy, xy_star, Z, Z_star, gain, interaction)`` returns a status
and the twist (6: v m/s, ω rad/s). ``interaction``: 0 ``current``, 1 ``desired``, 2 ``mean``.
Any status other than ``OK`` (a depth that is not positive and finite, LAPACK's SVD not
converging) sends the caller to the reference, which words the error.
``normalized_coordinates(gesv, A, pixels)`` is eq. (8)'s m_i = A⁻¹ p_i as the reference
(:func:`nfvs_drake.core.camera_model.normalized_coordinates`) solves it, for the baselines' law.
"""

from __future__ import annotations

import math

import numpy as np

from .jit import njit
from .lapack_calls import addresses
from .lapack_routines import norm, pinv_times, solve
from .status_codes import NEEDS_REFERENCE, OK

INTERACTIONS = ("current", "desired", "mean")


@njit
def interaction_matrix(xy, Z):
    """The stacked 2N × 6 interaction matrix of the reference, the same operations per element."""
    n = xy.shape[0]
    L = np.zeros((2 * n, 6))
    for i in range(n):
        x, y, z = xy[i, 0], xy[i, 1], Z[i]
        L[2 * i, 0], L[2 * i, 2], L[2 * i, 3], L[2 * i, 4], L[2 * i, 5] = -1.0 / z, x / z, x * y, -(1.0 + x * x), y
        L[2 * i + 1, 1], L[2 * i + 1, 2], L[2 * i + 1, 3] = -1.0 / z, y / z, 1.0 + y * y
        L[2 * i + 1, 4], L[2 * i + 1, 5] = (-x) * y, -x
    return L


@njit
def normalized_coordinates(gesv, A, pixels):
    """(status, m (N, 3)): m_i = A⁻¹ [p_i; 1] (eq. 8) for ``pixels`` (N, 2) as the reference
    :func:`nfvs_drake.core.camera_model.normalized_coordinates` computes it (numpy's solve)."""
    n = pixels.shape[0]
    ph = np.empty((3, n))  # [p; 1]ᵀ
    for i in range(n):
        ph[0, i], ph[1, i], ph[2, i] = pixels[i, 0], pixels[i, 1], 1.0
    info, x = solve(gesv, A, ph)
    return (OK if info == 0 else NEEDS_REFERENCE), x.T.copy()


@njit
def rotation_terms(dot, R):
    """(ok, vee(R) = sin θ μ (3), its norm, cos θ from the trace) of the rotation ``R`` as
    :func:`nfvs_drake.core.rotations.axis_angle_from_rotation` computes them (the norm by
    numpy's ddot, the trace summed in numpy's order); the caller finishes θ = atan2 with
    numpy's ``np.arctan2``, whose last bit libm's ``atan2`` does not always share. Not ok
    unless R is clearly a rotation (the reference's test, ‖RᵀR − I‖_F ≤ 1e-6 and det R ≥ 0, is
    passed by a margin): the reference then decides, with its words."""
    e2 = 0.0
    for i in range(3):
        for j in range(3):
            g = R[0, i] * R[0, j] + R[1, i] * R[1, j] + R[2, i] * R[2, j] - (1.0 if i == j else 0.0)
            e2 += g * g
    det = (R[0, 0] * (R[1, 1] * R[2, 2] - R[1, 2] * R[2, 1]) - R[0, 1] * (R[1, 0] * R[2, 2] - R[1, 2] * R[2, 0])
           + R[0, 2] * (R[1, 0] * R[2, 1] - R[1, 1] * R[2, 0]))
    v = np.empty(3)
    v[0], v[1], v[2] = 0.5 * (R[2, 1] - R[1, 2]), 0.5 * (R[0, 2] - R[2, 0]), 0.5 * (R[1, 0] - R[0, 1])
    if not (math.sqrt(e2) < 0.5e-6 and det > 0.5):
        return False, v, 0.0, 0.0
    return True, v, norm(dot, v), 0.5 * (((R[0, 0] + R[1, 1]) + R[2, 2]) - 1.0)


@njit
def depths_ok(Z):
    """Whether every depth is positive and finite (the reference interaction matrix's test)."""
    for z in Z:
        if not (z > 0.0 and np.isfinite(z)):
            return False
    return True


@njit
def ibvs_twist(gesdd, gemm, gemv, xy, xy_star, Z, Z_star, gain, interaction):
    """(status, twist (6)) — see the module docstring."""
    n = xy.shape[0]
    e = np.empty(2 * n)
    for i in range(n):
        e[2 * i], e[2 * i + 1] = xy[i, 0] - xy_star[i, 0], xy[i, 1] - xy_star[i, 1]
    if interaction == 0:
        if not depths_ok(Z):
            return NEEDS_REFERENCE, np.zeros(6)
        L = interaction_matrix(xy, Z)
    elif interaction == 1:
        if not depths_ok(Z_star):
            return NEEDS_REFERENCE, np.zeros(6)
        L = interaction_matrix(xy_star, Z_star)
    else:
        if not (depths_ok(Z) and depths_ok(Z_star)):
            return NEEDS_REFERENCE, np.zeros(6)
        L1, L2 = interaction_matrix(xy, Z), interaction_matrix(xy_star, Z_star)
        L = np.empty_like(L1)
        for i in range(L.shape[0]):
            for j in range(6):
                L[i, j] = 0.5 * (L1[i, j] + L2[i, j])
    info, twist = pinv_times(gesdd, gemm, gemv, L, -gain, e)
    return (OK, twist) if info == 0 else (NEEDS_REFERENCE, twist)


def warm(A) -> None:
    """Compile / load :func:`ibvs_twist` (every interaction: one specialisation) on a sample."""
    ad = addresses()
    if ad is None:
        return
    xy = np.array([[-0.1, -0.1], [0.1, -0.1], [0.1, 0.1], [-0.1, 0.1]])
    ibvs_twist(ad["dgesdd"], ad["cblas_dgemm"], ad["cblas_dgemv"], xy + 0.01, xy, np.full(4, 0.4), np.full(4, 0.4),
               0.5, 0)
    normalized_coordinates(ad["dgesv"], np.ascontiguousarray(A, dtype=float), 300.0 * xy + 250.0)
    rotation_terms(ad["cblas_ddot"], np.eye(3))


__all__ = ["INTERACTIONS", "depths_ok", "ibvs_twist", "interaction_matrix", "normalized_coordinates", "rotation_terms", "warm"]
