"""Homography kernel: eq. (10) by the normalised DLT, the Euclidean homography and depth
ratios (eq. 5), and its decomposition into (R, x_f/d*, n*) (Ma et al. 2004, sec. 5.3.3)
with the visibility test — the same steps, thresholds and solution order as
:mod:`nfvs_drake.core.homography` (the reference), in one compiled call.

``decompose(goal_T, goal_x, goal_m, A, A_inv, pixels)`` returns a status code, G, H, α_i
and up to 4 solutions. Status ``OK`` = fine; otherwise the caller runs the reference, which
raises with the words for degenerate input, or handles the rare cases left to it
(``NEEDS_REFERENCE``: a pure rotation, data inconsistent enough to need the SVD
projection onto SO(3), a near-singular DLT system). The 4-point DLT is solved as an 8×8
system with the last entry of G set to 1 — the same null vector as the reference's SVD, up
to scale and round-off.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .jit import njit
from .rotation_kernels import cross3
from .small_linalg import dot, gauss_solve, mm, mv, sym_eig3
from .status_codes import BAD_PIXELS, BEHIND, COINCIDENT, COLLINEAR, NEEDS_REFERENCE, OK, RANK_DEFICIENT

DEGENERATE_AREA = 1e-6
PURE_ROTATION_GAP = 1e-10
NEAR_ROTATION_GAP = 4e-2  # the reference's _NEAR_ROTATION_GAP (see there)


class HomographyDecomposition(NamedTuple):
    """:func:`decompose`'s result."""

    status: int  # status_codes.OK, else the reason the reference must answer
    G: np.ndarray  # projective homography (3×3), ‖G‖_F = 1, eq. (10)
    H: np.ndarray  # Euclidean homography (3×3), eq. (5)
    alphas: np.ndarray  # depth ratios α_i (4), eq. (5)
    count: int  # physically valid solutions found (0–4)
    Rs: np.ndarray  # (4, 3, 3) their rotations; the first ``count`` rows are set
    ts: np.ndarray  # (4, 3) x_f/d*
    ns: np.ndarray  # (4, 3) n* (goal frame)
    margins: np.ndarray  # (4) visibility margins


@njit
def normalise(p):
    """Hartley's similarity T (3×3) and the normalised homogeneous points (N, 3); status."""
    n = p.shape[0]
    c = np.zeros(2)
    for i in range(n):
        c += p[i]
    c /= n
    d = 0.0
    for i in range(n):
        d += np.sqrt((p[i, 0] - c[0]) ** 2 + (p[i, 1] - c[1]) ** 2)
    d /= n
    T = np.eye(3)
    x = np.ones((n, 3))
    if d <= 0.0:
        return T, x, COINCIDENT
    s = np.sqrt(2.0) / d
    T[0, 0], T[0, 2], T[1, 1], T[1, 2] = s, -s * c[0], s, -s * c[1]
    for i in range(n):
        x[i, 0] = s * p[i, 0] - s * c[0]
        x[i, 1] = s * p[i, 1] - s * c[1]
    for i in range(n):
        for j in range(i + 1, n):
            for k in range(j + 1, n):
                a0, a1 = x[j, 0] - x[i, 0], x[j, 1] - x[i, 1]
                b0, b1 = x[k, 0] - x[i, 0], x[k, 1] - x[i, 1]
                if abs(a0 * b1 - a1 * b0) < DEGENERATE_AREA:
                    return T, x, COLLINEAR
    return T, x, OK


@njit
def dlt(Ts, xs, T, x):
    """G with p_i ∝ G p_i*, ‖G‖_F = 1 (eq. 10), for 4 points: the 8×9 DLT system solved with
    its last unknown set to 1 (the null vector up to scale); ok False if that is singular."""
    M = np.zeros((8, 9))
    for i in range(4):
        for k in range(3):
            M[2 * i, 3 + k] = -x[i, 2] * xs[i, k]
            M[2 * i, 6 + k] = x[i, 1] * xs[i, k]
            M[2 * i + 1, k] = x[i, 2] * xs[i, k]
            M[2 * i + 1, 6 + k] = -x[i, 0] * xs[i, k]
    h8, ok = gauss_solve(M[:, :8].copy(), -M[:, 8].copy(), 1e-10)
    Gn = np.ones((3, 3))
    for k in range(8):
        Gn[k // 3, k % 3] = h8[k]
    T_inv = np.eye(3)  # T is a similarity: [[s, 0, -s cx], [0, s, -s cy], [0, 0, 1]]
    T_inv[0, 0], T_inv[1, 1] = 1.0 / T[0, 0], 1.0 / T[1, 1]
    T_inv[0, 2], T_inv[1, 2] = -T[0, 2] / T[0, 0], -T[1, 2] / T[1, 1]
    G = mm(mm(T_inv, Gn), Ts)
    return G / np.sqrt(np.sum(G * G)), ok


@njit
def _decompose(goal_T, goal_x, goal_m, A, A_inv, pixels):
    """:class:`HomographyDecomposition` (status, G, H, alphas, count, Rs, ts, ns, margins) for
    the current ``pixels`` (4, 2)."""
    G = np.zeros((3, 3))
    H = np.zeros((3, 3))
    alphas = np.zeros(4)
    Rs = np.zeros((4, 3, 3))
    ts = np.zeros((4, 3))
    ns = np.zeros((4, 3))
    margins = np.zeros(4)
    if not np.all(np.isfinite(pixels)):
        return (BAD_PIXELS, G, H, alphas, 0, Rs, ts, ns, margins)
    T, x, status = normalise(pixels)
    if status != OK:
        return (status, G, H, alphas, 0, Rs, ts, ns, margins)
    G, ok = dlt(goal_T, goal_x, T, x)
    if not ok:
        return (NEEDS_REFERENCE, G, H, alphas, 0, Rs, ts, ns, margins)
    # Euclidean homography H = A⁻¹ G A / σ2 (σ2² the middle eigenvalue of HᵀH), sign from α_i > 0 (eq. 5).
    H = mm(mm(A_inv, G), A)
    w, _ = sym_eig3(mm(H.T, H))
    if not (np.all(np.isfinite(w)) and w[1] > 0.0):
        return (RANK_DEFICIENT, G, H, alphas, 0, Rs, ts, ns, margins)
    H = H / np.sqrt(w[1])
    zq = mv(goal_m, H[2].copy())
    if np.all(zq < 0):
        H = -H
        zq = -zq
    if not np.all(zq > 0):
        return (BEHIND, G, H, alphas, 0, Rs, ts, ns, margins)
    alphas = 1.0 / zq
    m = np.ones((4, 3))
    for i in range(4):
        m[i] = mv(A_inv, np.array([pixels[i, 0], pixels[i, 1], 1.0]))
    # Algebraic solutions (Ma et al. 2004): eigen-decomposition of HᵀH.
    evals, V = sym_eig3(mm(H.T, H))
    s1 = max(evals[0], 0.0)
    s3 = max(evals[2], 0.0)
    if s1 - s3 < PURE_ROTATION_GAP:
        return (NEEDS_REFERENCE, G, H, alphas, 0, Rs, ts, ns, margins)  # a pure rotation: the reference's SVD
    v1, v2, v3 = V[:, 0].copy(), V[:, 1].copy(), V[:, 2].copy()
    a = np.sqrt(max(1.0 - s3, 0.0))
    b = np.sqrt(max(s1 - 1.0, 0.0))
    c = np.sqrt(s1 - s3)
    Hv2 = mv(H, v2)
    count = 0
    for branch in range(2):
        u = (a * v1 + b * v3) / c if branch == 0 else (a * v1 - b * v3) / c
        N = cross3(v2, u)
        U = np.empty((3, 3))
        U[:, 0], U[:, 1], U[:, 2] = v2, u, N
        Hu = mv(H, u)
        W = np.empty((3, 3))
        W[:, 0], W[:, 1], W[:, 2] = Hv2, Hu, cross3(Hv2, Hu)
        R = mm(W, U.T)
        if np.max(np.abs(mm(R.T, R) - np.eye(3))) > 1e-9:
            # inconsistent data: SVD projection
            return (NEEDS_REFERENCE, G, H, alphas, 0, Rs, ts, ns, margins)
        N = N / np.sqrt(dot(N, N))
        Tv = mv(H - R, N)
        for sign in (1.0, -1.0):
            nn = sign * N
            margin = min(np.min(mv(goal_m, nn)), np.min(mv(m, mv(R, nn))))
            if margin > 0.0:
                Rs[count] = R
                ts[count] = sign * Tv
                ns[count] = nn
                margins[count] = margin
                count += 1
    if count == 0:
        # taken as a rotation (a small gap) or answered by the least-invalid branch (a
        # miscalibrated camera) by the reference
        return (NEEDS_REFERENCE, G, H, alphas, 0, Rs, ts, ns, margins)
    return (OK, G, H, alphas, count, Rs, ts, ns, margins)


@njit
def decompose_batch(goal_T, goal_x, goal_m, A, A_inv, images):
    """:func:`decompose` of each of ``images`` (m, 4, 2) against the same goal image, in one
    call: (status (m), G, H (m, 3, 3), alphas (m, 4), count (m), Rs (m, 4, 3, 3), ts, ns
    (m, 4, 3), margins (m, 4)) — image i's entries are ``_decompose``'s for it, unchanged."""
    m = images.shape[0]
    status = np.zeros(m, dtype=np.int64)
    count = np.zeros(m, dtype=np.int64)
    G, H = np.zeros((m, 3, 3)), np.zeros((m, 3, 3))
    alphas, margins = np.zeros((m, 4)), np.zeros((m, 4))
    Rs, ts, ns = np.zeros((m, 4, 3, 3)), np.zeros((m, 4, 3)), np.zeros((m, 4, 3))
    for i in range(m):
        r = _decompose(goal_T, goal_x, goal_m, A, A_inv, images[i].copy())
        status[i], G[i], H[i], alphas[i], count[i] = r[0], r[1], r[2], r[3], r[4]
        Rs[i], ts[i], ns[i], margins[i] = r[5], r[6], r[7], r[8]
    return status, G, H, alphas, count, Rs, ts, ns, margins


__all__ = ["HomographyDecomposition", "decompose", "decompose_batch", "dlt", "normalise"]


def decompose(*args) -> HomographyDecomposition:
    """:class:`HomographyDecomposition` of the compiled ``_decompose``, which returns a plain tuple (it crosses into
    Python faster than a named one)."""
    return HomographyDecomposition._make(_decompose(*args))


