"""Marker-detection kernel: the pixel classification, the coarse pass and the per-marker
blob moments of :class:`~nfvs_drake.vision.marker_detection.MarkerDetector` (the
reference) in compiled loops — one pass over the strided frame, one over each marker's
window — with the same integer saturation test and chromaticity rule. The validity
decisions (size, border, ellipse fit, Mahalanobis bound) stay in the detector, on these
sums."""

from __future__ import annotations

import numpy as np

from .jit import njit


@njit
def _label(r, g, b, chroma, sat_percent, min_value, max_d2):
    """Marker index of one pixel (−1: none), as MarkerDetector.classify."""
    mx = max(r, g, b)
    mn = min(r, g, b)
    if not ((mx - mn) * 100 > sat_percent * mx and mx >= min_value):
        return -1
    s = float(r + g + b)
    cr, cg, cb = r / s, g / s, b / s
    best, best_d2 = -1, np.inf
    for k in range(chroma.shape[0]):
        d2 = (cr - chroma[k, 0]) ** 2 + (cg - chroma[k, 1]) ** 2 + (cb - chroma[k, 2]) ** 2
        if d2 < best_d2:
            best, best_d2 = k, d2
    return best if best_d2 <= max_d2 else -1


@njit
def coarse_boxes(rgb, stride, chroma, sat_percent, min_value, max_d2):
    """Per marker: (found, row min, row max, col min, col max) of its pixels on the
    ``stride`` grid, in grid units."""
    n = chroma.shape[0]
    box = np.full((n, 5), -1, dtype=np.int64)
    H, W = rgb.shape[0], rgb.shape[1]
    for gi in range((H + stride - 1) // stride):
        i = gi * stride
        for gj in range((W + stride - 1) // stride):
            j = gj * stride
            k = _label(np.int64(rgb[i, j, 0]), np.int64(rgb[i, j, 1]), np.int64(rgb[i, j, 2]), chroma, sat_percent,
                       min_value, max_d2)
            if k < 0:
                continue
            if box[k, 0] < 0:
                box[k, 0], box[k, 1], box[k, 2], box[k, 3], box[k, 4] = 1, gi, gi, gj, gj
            else:
                box[k, 1] = min(box[k, 1], gi)
                box[k, 2] = max(box[k, 2], gi)
                box[k, 3] = min(box[k, 3], gj)
                box[k, 4] = max(box[k, 4], gj)
    return box


@njit
def blob_moments(rgb, k, r0, r1, c0, c1, chroma, sat_percent, min_value, max_d2):
    """Pixels of marker ``k`` in rows r0:r1, cols c0:c1: (count, Σu, Σv, Σuu, Σvv, Σuv,
    u min, u max, v min, v max) with u, v the image column and row."""
    cnt = 0
    su = sv = suu = svv = suv = 0.0
    umin, umax, vmin, vmax = 1 << 30, -1, 1 << 30, -1
    for v in range(r0, r1):
        for u in range(c0, c1):
            if _label(np.int64(rgb[v, u, 0]), np.int64(rgb[v, u, 1]), np.int64(rgb[v, u, 2]), chroma, sat_percent,
                      min_value, max_d2) != k:
                continue
            cnt += 1
            su += u
            sv += v
            suu += u * u
            svv += v * v
            suv += u * v
            umin, umax, vmin, vmax = min(umin, u), max(umax, u), min(vmin, v), max(vmax, v)
    return cnt, su, sv, suu, svv, suv, umin, umax, vmin, vmax


@njit
def max_mahalanobis2(rgb, k, r0, r1, c0, c1, chroma, sat_percent, min_value, max_d2, mu, mv, S_inv):
    """max over marker ``k``'s pixels of dᵀ Σ⁻¹ d, d = (u − μu, v − μv)."""
    best = 0.0
    for v in range(r0, r1):
        for u in range(c0, c1):
            if _label(np.int64(rgb[v, u, 0]), np.int64(rgb[v, u, 1]), np.int64(rgb[v, u, 2]), chroma, sat_percent,
                      min_value, max_d2) != k:
                continue
            du, dv = u - mu, v - mv
            q = S_inv[0, 0] * du * du + 2.0 * S_inv[0, 1] * du * dv + S_inv[1, 1] * dv * dv
            best = max(best, q)
    return best


__all__ = ["blob_moments", "coarse_boxes", "max_mahalanobis2"]
