"""Board-view kernel: the true pixels of every corner of a tag board from its four outer
corners — :meth:`nfvs_drake.vision.frame_measurement.FrameMeasurement.corner_pixels` (the
reference: the 4-point homography by the normalised DLT of
:func:`nfvs_drake.core.corner_homography.weighted_dlt`, then every corner through it) in one
compiled call, bit for bit: the same sums in numpy's order (a mean over 4 values adds them
left to right), numpy's own LAPACK and BLAS for its products, eigenvectors and solve
(:mod:`.lapack_calls`, :mod:`.lapack_routines`).

``corner_pixels(*routine_addresses(found), outer_normalised, Tb, corners_h, features)`` returns a status and
the corners (N, 2, px). Status other than ``OK`` (coincident outer corners, a LAPACK
failure) sends the caller to the reference, which words the error.
"""

from __future__ import annotations

import math

import numpy as np

from .jit import njit
from .lapack_calls import NO_TRANS, ROW_MAJOR, TRANS, UPPER, addresses, cblas_dgemm, cblas_dsyrk
from .lapack_routines import eigh, norm, solve
from .status_codes import COINCIDENT, NEEDS_REFERENCE, OK

SQRT2 = float(np.sqrt(2.0))  # numpy's √2, as _normalising_transform takes it


def routine_addresses(found: dict | None) -> tuple | None:
    """(dsyevd, dgesv, cblas_dgemm, cblas_dsyrk, cblas_ddot) from ``found`` (numpy's OpenBLAS:
    ``lapack_calls.addresses()`` or ``lapack_routines.checked_addresses()``), or None."""
    if found is None:
        return None
    return found["dsyevd"], found["dgesv"], found["cblas_dgemm"], found["cblas_dsyrk"], found["cblas_ddot"]


@njit
def normalising_transform(p):
    """(ok, T): Hartley's similarity of the points ``p`` (n, 2) as
    ``core.homography._normalising_transform`` computes it (centroid, mean distance, √2 / d)."""
    n = p.shape[0]
    cx, cy = p[0, 0], p[0, 1]
    for i in range(1, n):
        cx += p[i, 0]
        cy += p[i, 1]
    cx /= n
    cy /= n
    d = 0.0
    for i in range(n):
        dx, dy = p[i, 0] - cx, p[i, 1] - cy
        r = math.sqrt(dx * dx + dy * dy)
        d = r if i == 0 else d + r
    d /= n
    T = np.zeros((3, 3))
    if not d > 0.0:
        return False, T
    s = SQRT2 / d
    T[0, 0], T[0, 2], T[1, 1], T[1, 2], T[2, 2] = s, -s * cx, s, -s * cy, 1.0
    return True, T


@njit
def homogeneous(p):
    """[p, 1] (n, 3) of the points ``p`` (n, 2): ``np.column_stack([p, np.ones(n)])``."""
    X = np.empty((p.shape[0], 3))
    for i in range(p.shape[0]):
        X[i, 0], X[i, 1], X[i, 2] = p[i, 0], p[i, 1], 1.0
    return X


@njit
def normalised_points(gemm, p):
    """(ok, T, X, x) of the points ``p`` (n, 2): Hartley's T (:func:`normalising_transform`),
    X = [p, 1] and x = X @ Tᵀ — ``normalised_board``'s numbers (numpy's dgemm)."""
    X = homogeneous(p)
    ok, T = normalising_transform(p)
    x = np.empty((p.shape[0], 3))
    if ok:
        cblas_dgemm(gemm, ROW_MAJOR, NO_TRANS, TRANS, p.shape[0], 3, 3, 1.0, X, 3, T, 3, 0.0, x, 3)
    return ok, T, X, x


@njit
def homography_4(syevd, gesv, gemm, syrk, dot, outer_normalised, Tb, p):
    """(status, G (3, 3)) of ``core.corner_homography.weighted_dlt(board_xy, p, ones(4), board)``
    for the pixels ``p`` (4, 2) and the board side ``(Tb, outer_normalised)``
    (``normalised_board``): ‖G‖_F = 1, G[2, 2] ≥ 0."""
    G = np.zeros((3, 3))
    ok, Tp, _, xp = normalised_points(gemm, p)
    if not ok:
        return COINCIDENT, G
    M = np.zeros((8, 9))  # dlt_matrix(xb, xp), the weights all 1
    for i in range(4):
        for j in range(3):
            xs = outer_normalised[i, j]
            M[2 * i, 3 + j] = (-xp[i, 2]) * xs
            M[2 * i, 6 + j] = xp[i, 1] * xs
            M[2 * i + 1, j] = xp[i, 2] * xs
            M[2 * i + 1, 6 + j] = (-xp[i, 0]) * xs
    S = np.empty((9, 9))  # M.T @ M: numpy's syrk of the upper triangle, then the copy
    cblas_dsyrk(syrk, ROW_MAJOR, UPPER, TRANS, 9, 8, 1.0, M, 9, 0.0, S, 9)
    for i in range(9):
        for j in range(i + 1, 9):
            S[j, i] = S[i, j]
    info, _, V = eigh(syevd, S)
    if info != 0:
        return NEEDS_REFERENCE, G
    v = np.empty((3, 3))
    for i in range(9):
        v[i // 3, i % 3] = V[i, 0]
    Y = np.empty((3, 3))  # V[:, 0].reshape(3, 3) @ Tb
    cblas_dgemm(gemm, ROW_MAJOR, NO_TRANS, NO_TRANS, 3, 3, 3, 1.0, v, 3, Tb, 3, 0.0, Y, 3)
    info, G = solve(gesv, Tp, Y)
    if info != 0:
        return NEEDS_REFERENCE, G
    size = norm(dot, G.reshape(9))  # np.linalg.norm(G): the flattened matrix's
    for i in range(3):
        for j in range(3):
            G[i, j] = G[i, j] / size
    if G[2, 2] < 0:
        for i in range(3):
            for j in range(3):
                G[i, j] = -G[i, j]
    return OK, G


@njit
def corner_pixels(syevd, gesv, gemm, syrk, dot, outer_normalised, Tb, corners_h, features):
    """(status, pixels (N, 2)) of every corner ``corners_h`` (N, 3: board xy, 1) under the
    homography of the outer corners (board side: ``outer_normalised`` (4, 3) and its ``Tb``) to
    ``features`` (8, px) — see the module docstring."""
    n_corners = corners_h.shape[0]
    out = np.zeros((n_corners, 2))
    status, G = homography_4(syevd, gesv, gemm, syrk, dot, outer_normalised, Tb, features.reshape(4, 2).copy())
    if status != OK:
        return status, out
    q = np.empty((n_corners, 3))  # corners_h @ G.T
    cblas_dgemm(gemm, ROW_MAJOR, NO_TRANS, TRANS, n_corners, 3, 3, 1.0, corners_h, 3, G, 3, 0.0, q, 3)
    for i in range(n_corners):
        out[i, 0], out[i, 1] = q[i, 0] / q[i, 2], q[i, 1] / q[i, 2]
    return OK, out


def warm() -> None:
    """Compile / load :func:`corner_pixels` on a sample."""
    routines = routine_addresses(addresses())
    if routines is None:
        return
    outer = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    ok, Tb, X, xb = normalised_points(routines[2], outer)
    corner_pixels(*routines, xb, Tb, X, (100.0 * outer + 250.0).reshape(8))


__all__ = ["corner_pixels", "homogeneous", "homography_4", "normalised_points", "normalising_transform",
           "routine_addresses", "warm"]
