"""Candidates kernel: one frame's evidence about n* (``FrameCandidates.candidates``,
nfvs_drake.core.frame_candidates) in one compiled call — the frame's valid decompositions
(eqs. 5, 10, :mod:`.homography_kernel`) with the estimators' plausibility filter, their
gnomonic coordinates y about the prior, and the finite differences of y and t/d* through
the decomposition in each pixel coordinate and in each stepped intrinsic.

It is the numpy code's steps in its order, with numpy's products (:mod:`.blas_products`):
the same decompositions, the same skips and early answers, the same y and differences, bit
for bit. The covariances (σ² J Jᵀ and the calibration's) and the translation's χ² are left
to the caller, in numpy. Status ``OK``: ``count`` candidates; ``EMPTY``: the frame has none
(the numpy code's ``[]``); ``NEEDS_REFERENCE``: a decomposition the kernel leaves to the
reference (a pure rotation, degenerate pixels, no plausible branch) — the caller then runs
the numpy code, which answers every case.
"""

from __future__ import annotations

import numpy as np

from .blas_products import blas_dot, blas_matvec3, blas_norm
from .homography_kernel import _decompose
from .jit import njit
from .status_codes import NEEDS_REFERENCE, OK

EMPTY = 100  # the frame carries no candidate (FrameCandidates.candidates returns [])


@njit
def _normals(goal_T, goal_x, goal_m, A, A_inv, n_prior_unit, cos_max, n_prior, min_translation, pixels):
    """FrameCandidates._normals of ``pixels`` (8) by one estimator: (status, count, unit n (4, 3),
    margins (4), t/d* (4, 3)) of its plausible, physically valid decompositions whose n lies
    on the prior's side (n·n_p > 0.05)."""
    ns_out, ts_out, margins_out = np.zeros((4, 3)), np.zeros((4, 3)), np.zeros(4)
    dec = _decompose(goal_T, goal_x, goal_m, A, A_inv, pixels.reshape(4, 2).copy())
    if dec[0] != OK:
        return NEEDS_REFERENCE, 0, ns_out, margins_out, ts_out
    count, ts, ns, margins = dec[4], dec[6], dec[7], dec[8]
    plausible = False  # any row within HomographyEstimator._plausible_rows' bound
    out = 0
    for k in range(count):
        n = ns[k].copy()
        if not blas_dot(n, n_prior_unit) >= cos_max:
            continue
        plausible = True
        if not (np.isfinite(n[0]) and np.isfinite(n[1]) and np.isfinite(n[2])) or blas_dot(n, n_prior) <= 0.05:
            continue
        t = ts[k].copy()
        if blas_norm(t) < min_translation:
            return EMPTY, 0, ns_out, margins_out, ts_out  # n* is not determined by such a frame
        ns_out[out] = n / blas_norm(n)
        margins_out[out] = margins[k]
        ts_out[out] = t
        out += 1
    if not plausible:  # answered as a rotation by the estimator: the reference
        return NEEDS_REFERENCE, 0, ns_out, margins_out, ts_out
    return OK, out, ns_out, margins_out, ts_out


@njit
def _to_y(basis, n):
    c = blas_matvec3(basis, n)
    return c[:2] / c[2]


@njit
def _nearest(ns, count, n):
    """The row of ``ns[:count]`` with the largest n·row, the first of equals (Python's max)."""
    best, best_key = 0, blas_dot(ns[0], n)
    for q in range(1, count):
        key = blas_dot(ns[q], n)
        if key > best_key:
            best, best_key = q, key
    return best


@njit
def frame_candidates(goal_T, goal_x, goal_m, A, A_inv, n_prior_unit, cos_max, n_prior, basis, min_translation, h,
                     cal_factor, p):
    """(status, count, n (4, 3), y (4, 2), margins (4), t/d* (4, 3), J = ∂y/∂p̄ (4, 2, 8),
    ∂(t/d*)/∂p̄ (4, 3, 8), the calibration's columns (4, 2, E − 1)) of frame ``p`` (8, px).

    Estimator 0 of the stacked arguments (``goal_T`` … ``cos_max``: E rows each) is the loop's,
    the others have one intrinsic stepped; ``cal_factor`` (E − 1): σ/step of each. ``n_prior``
    and ``basis``: FrameCandidates' unit prior and gnomonic basis; ``h``: the pixel step (px)."""
    E = A.shape[0]
    ys, grads, t_grads = np.zeros((4, 2)), np.zeros((4, 2, 8)), np.zeros((4, 3, 8))
    cal = np.zeros((4, 2, E - 1))
    status, count, ns, margins, ts = _normals(goal_T[0], goal_x[0], goal_m[0], A[0], A_inv[0], n_prior_unit[0],
                                              cos_max[0], n_prior, min_translation, p)
    if status != OK or count == 0:
        return (EMPTY if status == OK else status), 0, ns, ys, margins, ts, grads, t_grads, cal
    for i in range(count):
        ys[i] = _to_y(basis, ns[i])
    # The 8 moved images are decomposed before any is used (the numpy code's one batch call):
    # one the kernel leaves to the reference sends the whole frame there.
    moved = []
    for j in range(8):
        q = p.copy()
        q[j] += h
        moved.append(_normals(goal_T[0], goal_x[0], goal_m[0], A[0], A_inv[0], n_prior_unit[0], cos_max[0], n_prior,
                              min_translation, q))
        if moved[j][0] == NEEDS_REFERENCE:
            return NEEDS_REFERENCE, 0, ns, ys, margins, ts, grads, t_grads, cal
    for j in range(8):
        m_status, m_count, m_ns, _, m_ts = moved[j]
        if m_status == EMPTY or m_count != count:
            return EMPTY, 0, ns, ys, margins, ts, grads, t_grads, cal  # at the edge of validity
        for i in range(count):
            r = _nearest(m_ns, m_count, ns[i])
            grads[i, :, j] = (_to_y(basis, m_ns[r]) - ys[i]) / h
            t_grads[i, :, j] = (m_ts[r] - ts[i]) / h
    for e in range(1, E):
        c_status, c_count, c_ns, _, _ = _normals(goal_T[e], goal_x[e], goal_m[e], A[e], A_inv[e], n_prior_unit[e],
                                                 cos_max[e], n_prior, min_translation, p)
        if c_status == NEEDS_REFERENCE:
            return NEEDS_REFERENCE, 0, ns, ys, margins, ts, grads, t_grads, cal
        if c_status == EMPTY or c_count != count:
            return EMPTY, 0, ns, ys, margins, ts, grads, t_grads, cal
        for i in range(count):
            r = _nearest(c_ns, c_count, ns[i])
            cal[i, :, e - 1] = (_to_y(basis, c_ns[r]) - ys[i]) * cal_factor[e - 1]
    return OK, count, ns, ys, margins, ts, grads, t_grads, cal


def warm(A, goal_T, goal_x, goal_m, goal):
    """Compile / load :func:`frame_candidates` on a sample (the loop's estimator and one stepped)."""
    A_inv = np.linalg.inv(A)
    n = np.array([0.0, 0.0, 1.0])
    stack = lambda a: np.ascontiguousarray(np.stack([a, a]))  # noqa: E731
    frame_candidates(stack(goal_T), stack(goal_x), stack(goal_m), stack(A), stack(A_inv), stack(n), np.full(2, 0.34),
                     n, np.eye(3), 0.02, 1e-3, np.ones(1), goal.reshape(8) + 3.0)


__all__ = ["EMPTY", "frame_candidates", "warm"]
