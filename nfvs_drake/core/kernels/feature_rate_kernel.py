"""Feature-rate kernel: ṗ̄ of :meth:`nfvs_drake.systems.FeatureKalmanFilter.feature_rate` (the
reference: the features' normalised coordinates, the target plane's depths from the 4-point
homography of its metric points — ``plane_depths`` —, the interaction matrix, then the pixel
scale) in one compiled call, bit for bit: numpy's sums in its order and numpy's own LAPACK and
BLAS for its products, eigenvectors and solves (:mod:`.lapack_calls`, :mod:`.lapack_routines`;
the DLT is :func:`.board_view_kernel.homography_4`).

``feature_rate(*routine_addresses(found), A, A_inv, target_xy, features, twist)`` returns a status and ṗ̄ (8,
px/s). A status other than ``OK`` sends the caller to the reference, which words the error.
"""

from __future__ import annotations

import numpy as np

from . import board_view_kernel
from .baseline_kernel import depths_ok, interaction_matrix
from .board_view_kernel import homogeneous, homography_4, normalised_points
from .jit import njit
from .lapack_calls import COL_MAJOR, NO_TRANS, ROW_MAJOR, TRANS, addresses, cblas_dgemm, cblas_dgemv
from .lapack_routines import norm, solve
from .status_codes import NEEDS_REFERENCE, OK


def routine_addresses(found: dict | None) -> tuple | None:
    """The routines :func:`feature_rate` takes first, from ``found`` (numpy's OpenBLAS:
    ``lapack_calls.addresses()`` or ``lapack_routines.checked_addresses()``), or None."""
    board = board_view_kernel.routine_addresses(found)
    return None if board is None else (*board, found["cblas_dgemv"])


@njit
def plane_depths(syevd, gesv, gemm, syrk, dot, A, target_xy, p):
    """(status, Z (4, m)) as ``systems.feature_filter.plane_depths`` computes them."""
    Z = np.zeros(4)
    ok, Tb, Xb, xb = normalised_points(gemm, target_xy)  # normalised_board(target_xy)
    if not ok:
        return NEEDS_REFERENCE, Z
    status, G = homography_4(syevd, gesv, gemm, syrk, dot, xb, Tb, p)
    if status != OK:
        return status, Z
    info, H = solve(gesv, A, G)
    if info != 0:
        return NEEDS_REFERENCE, Z
    lam = 2.0 / (norm(dot, H[:, 0].copy()) + norm(dot, H[:, 1].copy()))  # the columns' norms, as numpy's
    lH = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            lH[i, j] = lam * H[i, j]
    q = np.empty((4, 3))  # column_stack([xy, 1]) @ (lam H).T
    cblas_dgemm(gemm, ROW_MAJOR, NO_TRANS, TRANS, 4, 3, 3, 1.0, Xb, 3, lH, 3, 0.0, q, 3)
    for i in range(4):
        Z[i] = abs(q[i, 2])
    return OK, Z


@njit
def feature_rate(syevd, gesv, gemm, syrk, dot, gemv, A, A_inv, target_xy, features, twist):
    """(status, ṗ̄ (8, px/s)) — see the module docstring."""
    rate = np.zeros(8)
    p = features.reshape(4, 2).copy()
    P = homogeneous(p)
    m = np.empty((4, 3))  # column_stack([p, 1]) @ A_inv.T
    cblas_dgemm(gemm, ROW_MAJOR, NO_TRANS, TRANS, 4, 3, 3, 1.0, P, 3, A_inv, 3, 0.0, m, 3)
    status, Z = plane_depths(syevd, gesv, gemm, syrk, dot, A, target_xy, p)
    if status != OK:
        return status, rate
    if not depths_ok(Z):
        return NEEDS_REFERENCE, rate
    L = interaction_matrix(m[:, :2].copy(), Z)
    w = twist.copy()
    out = np.empty(8)  # L @ twist: numpy's gemv of a C-ordered matrix
    cblas_dgemv(gemv, COL_MAJOR, TRANS, 6, 8, 1.0, L, 6, w, 1, 0.0, out, 1)
    for k in range(4):
        rate[2 * k], rate[2 * k + 1] = out[2 * k] * A[0, 0], out[2 * k + 1] * A[1, 1]
    return OK, rate


def warm(A) -> None:
    """Compile / load :func:`feature_rate` on a sample."""
    routines = routine_addresses(addresses())
    if routines is None:
        return
    xy = np.array([[-0.04, -0.04], [0.04, -0.04], [0.04, 0.04], [-0.04, 0.04]])
    A = np.ascontiguousarray(A, dtype=float)
    feature_rate(*routines, A, np.linalg.inv(A), xy, (3000.0 * xy + 250.0).reshape(8), np.full(6, 0.01))


__all__ = ["feature_rate", "plane_depths", "routine_addresses", "warm"]
