"""Board-fit kernel: the N-point homography of :func:`nfvs_drake.core.corner_homography.fit_board_homography`
(the reference) in one compiled call — Hartley-normalised weighted DLT, the Huber
reweighting, the inlier refit, the RMS residual, the inliers' hull spread and the predicted
outer corners, with the same steps, tests and thresholds.

The DLT's null vector is the eigenvector of the 9×9 MᵀM with the smallest eigenvalue, here
by cyclic Jacobi rotations (:func:`~nfvs_drake.core.kernels.small_linalg.sym_eig`; the reference uses LAPACK's ``eigh``): the same
vector to round-off; both fix G's free sign by G[2, 2] ≥ 0.

``fit(board_xy, pixels, detected, outer_xy, min_corners, min_spread, max_residual_px,
robust, robust_scale_px, iterations)`` returns a status code, G, the features (8), the
inliers (N), the residual and the spread. Status ``OK``: the fit is valid and the answer.
Any other status (too few corners, collinear or coincident corners, an outer corner at
infinity, a fit that fails its validity tests) sends the caller to the reference, which
gives the invalid fit its reason in words.
"""

from __future__ import annotations

import numpy as np

from .jit import njit
from .small_linalg import sym_eig
from .status_codes import COINCIDENT, COLLINEAR, NEEDS_REFERENCE, NOT_FINITE, OK


@njit
def _normalising(p, rows):
    """Hartley's similarity (s, cx, cy) of the points p[rows]; s = 0 when they coincide."""
    n = rows.shape[0]
    cx, cy = 0.0, 0.0
    for i in rows:
        cx += p[i, 0]
        cy += p[i, 1]
    cx /= n
    cy /= n
    d = 0.0
    for i in rows:
        d += np.sqrt((p[i, 0] - cx) ** 2 + (p[i, 1] - cy) ** 2)
    d /= n
    if d <= 0.0:
        return 0.0, cx, cy
    return np.sqrt(2.0) / d, cx, cy


@njit
def weighted_dlt(board_xy, pixels, rows, weights):
    """G (‖G‖_F = 1) of the rows ``rows``, weighted: the reference's ``weighted_dlt``; ok
    False when a point set coincides."""
    sb, bx, by = _normalising(board_xy, rows)
    sp, px, py = _normalising(pixels, rows)
    G = np.zeros((3, 3))
    if sb == 0.0 or sp == 0.0:
        return G, False
    S = np.zeros((9, 9))
    r1 = np.zeros(9)
    r2 = np.zeros(9)
    for j in range(rows.shape[0]):
        i = rows[j]
        xs0, xs1 = sb * board_xy[i, 0] - sb * bx, sb * board_xy[i, 1] - sb * by
        x0, x1 = sp * pixels[i, 0] - sp * px, sp * pixels[i, 1] - sp * py
        w = weights[j]
        xs = (xs0, xs1, 1.0)
        for k in range(9):
            r1[k] = 0.0
            r2[k] = 0.0
        for k in range(3):  # the DLT rows of eq. 4.3 (Hartley & Zisserman), x_i homogeneous (x0, x1, 1)
            r1[3 + k] = -w * xs[k]
            r1[6 + k] = w * x1 * xs[k]
            r2[k] = w * xs[k]
            r2[6 + k] = -w * x0 * xs[k]
        for a in range(9):
            for b in range(9):
                S[a, b] += r1[a] * r1[b] + r2[a] * r2[b]
    _, V = sym_eig(S)
    Gn = np.empty((3, 3))
    for k in range(9):
        Gn[k // 3, k % 3] = V[k, 0]
    # G = Tp⁻¹ Gn Tb, Tb = [[sb, 0, −sb bx], [0, sb, −sb by], [0, 0, 1]], Tp⁻¹ = [[1/sp, 0, px], [0, 1/sp, py], [0, 0, 1]]
    M = np.empty((3, 3))
    for r in range(3):
        M[r, 0] = Gn[r, 0] * sb
        M[r, 1] = Gn[r, 1] * sb
        M[r, 2] = Gn[r, 2] - Gn[r, 0] * sb * bx - Gn[r, 1] * sb * by
    for c in range(3):
        G[0, c] = M[0, c] / sp + px * M[2, c]
        G[1, c] = M[1, c] / sp + py * M[2, c]
        G[2, c] = M[2, c]
    norm = 0.0
    for r in range(3):
        for c in range(3):
            norm += G[r, c] * G[r, c]
    G /= np.sqrt(norm)
    if G[2, 2] < 0:  # the reference's sign
        G = -G
    return G, True


@njit
def residuals(G, board_xy, pixels, rows):
    """‖p_i − π(G x_i)‖ (px) for the rows ``rows``."""
    r = np.empty(rows.shape[0])
    for j in range(rows.shape[0]):
        i = rows[j]
        q0 = G[0, 0] * board_xy[i, 0] + G[0, 1] * board_xy[i, 1] + G[0, 2]
        q1 = G[1, 0] * board_xy[i, 0] + G[1, 1] * board_xy[i, 1] + G[1, 2]
        q2 = G[2, 0] * board_xy[i, 0] + G[2, 1] * board_xy[i, 1] + G[2, 2]
        r[j] = np.sqrt((q0 / q2 - pixels[i, 0]) ** 2 + (q1 / q2 - pixels[i, 1]) ** 2)
    return r


@njit
def hull_area(xy, rows):
    """Area of the convex hull of the points xy[rows] (monotone chain), in their units²."""
    n = rows.shape[0]
    pts = np.empty((n, 2))
    for j in range(n):
        pts[j, 0], pts[j, 1] = xy[rows[j], 0], xy[rows[j], 1]
    for a in range(1, n):  # lexicographic insertion sort (N is a few dozen)
        x0, y0 = pts[a, 0], pts[a, 1]
        b = a - 1
        while b >= 0 and (pts[b, 0] > x0 or (pts[b, 0] == x0 and pts[b, 1] > y0)):
            pts[b + 1, 0], pts[b + 1, 1] = pts[b, 0], pts[b, 1]
            b -= 1
        pts[b + 1, 0], pts[b + 1, 1] = x0, y0
    u = np.empty((n, 2))  # duplicates removed
    m = 0
    for j in range(n):
        if m == 0 or pts[j, 0] != u[m - 1, 0] or pts[j, 1] != u[m - 1, 1]:
            u[m, 0], u[m, 1] = pts[j, 0], pts[j, 1]
            m += 1
    if m < 3:
        return 0.0
    hull = np.empty((2 * m, 2))
    k = 0
    for j in range(m):  # lower chain
        while k >= 2 and ((hull[k - 1, 0] - hull[k - 2, 0]) * (u[j, 1] - hull[k - 2, 1])
                          - (hull[k - 1, 1] - hull[k - 2, 1]) * (u[j, 0] - hull[k - 2, 0])) <= 0:
            k -= 1
        hull[k, 0], hull[k, 1] = u[j, 0], u[j, 1]
        k += 1
    lower = k
    for j in range(m - 2, -1, -1):  # upper chain
        while k > lower and ((hull[k - 1, 0] - hull[k - 2, 0]) * (u[j, 1] - hull[k - 2, 1])
                             - (hull[k - 1, 1] - hull[k - 2, 1]) * (u[j, 0] - hull[k - 2, 0])) <= 0:
            k -= 1
        hull[k, 0], hull[k, 1] = u[j, 0], u[j, 1]
        k += 1
    k -= 1  # the last point repeats the first
    area = 0.0
    for j in range(k):
        jn = (j + 1) % k
        area += hull[j, 0] * hull[jn, 1] - hull[jn, 0] * hull[j, 1]
    return 0.5 * abs(area)


@njit
def fit(board_xy, pixels, detected, outer_xy, min_corners, min_spread, max_residual_px, robust, robust_scale_px,
        iterations):
    """(status, G (3×3), features (8, px), inliers (N bool), residual (px), spread) — see the
    module docstring."""
    n_all = board_xy.shape[0]
    G = np.full((3, 3), np.nan)
    features = np.full(8, np.nan)
    inliers = np.zeros(n_all, dtype=np.bool_)
    need = max(min_corners, 4)
    count = 0
    for i in range(n_all):
        if detected[i] and np.isfinite(pixels[i, 0]) and np.isfinite(pixels[i, 1]):
            count += 1
    if count < need:
        return NEEDS_REFERENCE, G, features, inliers, np.nan, 0.0
    idx = np.empty(count, dtype=np.int64)
    j = 0
    for i in range(n_all):
        if detected[i] and np.isfinite(pixels[i, 0]) and np.isfinite(pixels[i, 1]):
            idx[j] = i
            j += 1
    board_area = 0.5 * abs((outer_xy[0, 0] * outer_xy[1, 1] + outer_xy[1, 0] * outer_xy[2, 1]
                            + outer_xy[2, 0] * outer_xy[3, 1] + outer_xy[3, 0] * outer_xy[0, 1])
                           - (outer_xy[0, 1] * outer_xy[1, 0] + outer_xy[1, 1] * outer_xy[2, 0]
                              + outer_xy[2, 1] * outer_xy[3, 0] + outer_xy[3, 1] * outer_xy[0, 0]))
    if count < n_all and hull_area(board_xy, idx) < 1e-6 * board_area:
        return COLLINEAR, G, features, inliers, np.nan, 0.0
    w = np.ones(count)
    G, ok = weighted_dlt(board_xy, pixels, idx, w)
    if not ok:
        return COINCIDENT, G, features, inliers, np.nan, 0.0
    r = residuals(G, board_xy, pixels, idx)
    scale = robust_scale_px
    if robust and np.any(r > scale):
        for _ in range(iterations):
            w_new = np.empty(count)
            close = True
            for k in range(count):
                w_new[k] = 1.0 if r[k] <= scale else np.sqrt(scale / max(r[k], 1e-300))
                if abs(w_new[k] - w[k]) > 1e-6 + 1e-5 * abs(w[k]):  # np.allclose(w_new, w, atol=1e-6)
                    close = False
            if close:
                break
            w = w_new
            G, ok = weighted_dlt(board_xy, pixels, idx, w)
            if not ok:
                return COINCIDENT, G, features, inliers, np.nan, 0.0
            r = residuals(G, board_xy, pixels, idx)
    inl = np.ones(count, dtype=np.bool_)
    n_in = count
    if robust:
        n_in = 0
        for k in range(count):
            inl[k] = r[k] <= 3.0 * scale
            n_in += inl[k]
    if robust and n_in < count and n_in >= 4:  # the final estimate: least squares on the inliers
        rows_in = idx[inl]
        G, ok = weighted_dlt(board_xy, pixels, rows_in, np.ones(n_in))
        if not ok:
            return COINCIDENT, G, features, inliers, np.nan, 0.0
        r = residuals(G, board_xy, pixels, idx)
    sq = 0.0
    for k in range(count):
        if inl[k]:
            inliers[idx[k]] = True
            sq += r[k] * r[k]
    residual = np.sqrt(sq / n_in) if n_in > 0 else np.inf
    if n_in == count and count == n_all:
        spread = 1.0
    else:
        spread = hull_area(board_xy, idx[inl]) / board_area if n_in >= 3 else 0.0
    for c in range(4):
        q0 = G[0, 0] * outer_xy[c, 0] + G[0, 1] * outer_xy[c, 1] + G[0, 2]
        q1 = G[1, 0] * outer_xy[c, 0] + G[1, 1] * outer_xy[c, 1] + G[1, 2]
        q2 = G[2, 0] * outer_xy[c, 0] + G[2, 1] * outer_xy[c, 1] + G[2, 2]
        features[2 * c], features[2 * c + 1] = q0 / q2, q1 / q2
    for k in range(8):
        if not np.isfinite(features[k]):
            return NOT_FINITE, G, features, inliers, residual, spread
    if n_in < need or spread < min_spread or residual > max_residual_px:
        return NEEDS_REFERENCE, G, features, inliers, residual, spread
    return OK, G, features, inliers, residual, spread


@njit
def board_pixels(ids, hamming, corners, slot_of_id, order, max_hamming, border_px, width, height):
    """The detector's selection (:meth:`~nfvs_drake.vision.apriltag_detection.TagBoardDetector.detect`,
    the reference): for the library's tags (``ids``, ``hamming``, ``corners`` (n, 4, 2) px in
    its corner order), those of the board (``slot_of_id[id]`` ≥ 0) decoded with at most
    ``max_hamming`` bit errors and no corner within ``border_px`` of the edge, reordered to
    the board's corner order (``order[j]``: the library's corner that is the board's j).
    Returns the corner pixels (4·count, 2; NaN where not seen), the tags seen (count) and
    their areas (count, px², shoelace)."""
    count = 0
    for i in range(slot_of_id.shape[0]):
        count = max(count, slot_of_id[i] + 1)
    pixels = np.full((4 * count, 2), np.nan)
    seen = np.zeros(count, dtype=np.bool_)
    areas = np.zeros(count)
    for i in range(ids.shape[0]):
        tag = ids[i]
        if tag < 0 or tag >= slot_of_id.shape[0] or slot_of_id[tag] < 0 or hamming[i] > max_hamming:
            continue
        k = slot_of_id[tag]
        inside = True
        for j in range(4):
            u, v = corners[i, order[j], 0], corners[i, order[j], 1]
            if u < border_px or v < border_px or u > width - border_px or v > height - border_px:
                inside = False
        if not inside:
            continue
        for j in range(4):
            pixels[4 * k + j, 0] = corners[i, order[j], 0]
            pixels[4 * k + j, 1] = corners[i, order[j], 1]
        seen[k] = True
        a = 0.0
        for j in range(4):
            jn = (j + 1) % 4
            a += pixels[4 * k + j, 0] * pixels[4 * k + jn, 1] - pixels[4 * k + j, 1] * pixels[4 * k + jn, 0]
        areas[k] = 0.5 * abs(a)
    return pixels, seen, areas


__all__ = ["board_pixels", "fit", "hull_area", "residuals", "weighted_dlt"]
