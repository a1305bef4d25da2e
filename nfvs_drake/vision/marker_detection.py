"""Detection of the four coloured target markers in an RGB image: sub-pixel centroids (px).

Pipeline for one 8-bit RGB frame (H×W×3):
1. Coarse pass on every ``stride``-th pixel: a pixel is a marker candidate when it is
   saturated ((max − min) > ``min_saturation`` · max, max ≥ ``min_value``); it is given
   to the marker whose chromaticity rgb/(r+g+b) is nearest (within ``max_chroma_distance``).
   The white board and the light background are unsaturated and never match.
2. Fine pass, per marker, on the full-resolution window around its coarse pixels (padded
   by 2 strides): the same classification gives a binary mask whose pixel-index mean, plus
   ``pixel_center_offset_px`` (0.5 for RenderEngineVtk, see :mod:`nfvs_drake.vision.rendering`),
   is the centroid in the paper's continuous pixel coordinates, comparable with
   p = A m̄/z (eq. 8).
3. Validity per marker: at least ``min_pixels`` pixels; the blob does not touch the image
   border (a cut blob has a biased centroid); the blob is a whole ellipse — its area agrees
   with 4π√det(Σ) of its second moments within ``max_ellipse_misfit`` (rejects several
   blobs of one colour) and no pixel lies beyond Mahalanobis distance 2 (+1.5 px) from the
   centroid (rejects discs cut by an occluder; reliable for discs ≥ about 10 px radius).
   An invalid marker never yields a centroid (NaN); the frame is valid only when all four are.

Remaining bias: the centroid of the projected disc is not the projection of the disc's
centre (perspective); for a disc of radius r at depth z tilted by θ the offset is of order
f·(r/z)²·tan θ px — below 0.1 px for the scenarios' 8 mm markers at 0.3–0.6 m.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from ..core.kernels import kernels_enabled, marker_kernel


@dataclasses.dataclass(frozen=True)
class MarkerDetection:
    """One frame's result: ``features`` (8, px: u1, v1, …, NaN where invalid), ``valid``
    (all four found), ``marker_valid`` (4 bool), ``pixel_counts`` (4), ``reasons`` (4 str,
    '' when valid)."""

    features: np.ndarray
    valid: bool
    marker_valid: np.ndarray
    pixel_counts: np.ndarray
    reasons: tuple[str, ...]


class MarkerDetector:
    """Finds the markers of colours ``colors`` (4 RGB triples in 0..1) in RGB frames."""

    def __init__(self, colors, *, stride: int = 4, min_pixels: int = 20, min_saturation: float = 0.5,
                 min_value: int = 40, max_chroma_distance: float = 0.12, max_ellipse_misfit: float = 0.2,
                 pixel_center_offset_px: float = 0.5, undistort=None):
        c = np.asarray(colors, dtype=float).reshape(-1, 3)
        if np.any(c.sum(axis=1) <= 0):
            raise ValueError("marker colours must not be black")
        self.chroma = c / c.sum(axis=1, keepdims=True)
        d = np.linalg.norm(self.chroma[:, None] - self.chroma[None], axis=2) + np.eye(len(c))
        if d.min() < 2 * max_chroma_distance:
            raise ValueError("marker colours are too similar to be told apart; use distinct hues")
        self.n = len(c)
        self.stride = int(stride)
        self.min_pixels = int(min_pixels)
        self.min_saturation = float(min_saturation)
        self.min_value = int(min_value)
        self.max_chroma_distance = float(max_chroma_distance)
        self.max_ellipse_misfit = float(max_ellipse_misfit)
        self.offset = float(pixel_center_offset_px)
        self.undistort = undistort  # pixels (N, 2) → pinhole pixels, applied to the centroids (or None)

    def classify(self, rgb: np.ndarray) -> np.ndarray:
        """Marker index (0..n−1) of every pixel of ``rgb`` (…×3 uint8), −1 for none."""
        r, g, b = (rgb[..., k].astype(np.int16) for k in range(3))
        mx = np.maximum(np.maximum(r, g), b)
        mn = np.minimum(np.minimum(r, g), b)
        cand = ((mx - mn) * 100 > int(100 * self.min_saturation) * mx) & (mx >= self.min_value)
        label = np.full(mx.shape, -1, dtype=np.int32)
        if not cand.any():
            return label
        px = np.column_stack([r[cand], g[cand], b[cand]]).astype(float)
        ch = px / px.sum(axis=1, keepdims=True)
        d2 = ((ch[:, None, :] - self.chroma[None]) ** 2).sum(axis=2)
        k = d2.argmin(axis=1)
        ok = d2[np.arange(len(k)), k] <= self.max_chroma_distance ** 2
        label[cand] = np.where(ok, k, -1)
        return label

    def detect(self, rgb: np.ndarray) -> MarkerDetection:
        rgb = np.asarray(rgb)
        if rgb.ndim != 3 or rgb.shape[2] < 3:
            raise ValueError(f"marker detection needs an H×W×3 (or ×4) image, got shape {rgb.shape}")
        compiled = kernels_enabled() and rgb.dtype == np.uint8  # core/kernels/marker_kernel.py
        # The compiled loops read channels 0–2 of an RGB or RGBA frame in place.
        rgb = np.ascontiguousarray(rgb) if compiled else rgb[:, :, :3]
        H, W = rgb.shape[:2]
        st = self.stride
        args = (self.chroma, int(100 * self.min_saturation), self.min_value, self.max_chroma_distance ** 2)
        boxes = marker_kernel.coarse_boxes(rgb, st, *args) if compiled else self._coarse_boxes(rgb)
        feats = np.full(2 * self.n, np.nan)
        valid = np.zeros(self.n, dtype=bool)
        counts = np.zeros(self.n, dtype=int)
        reasons = []
        for i in range(self.n):
            found, g0, g1, h0, h1 = boxes[i]
            if found < 0:
                reasons.append("not found")
                continue
            window = (max(g0 * st - 2 * st, 0), min(g1 * st + 3 * st, H), max(h0 * st - 2 * st, 0),
                      min(h1 * st + 3 * st, W))
            blob = self._compiled_blob(rgb, i, window, args) if compiled else self._numpy_blob(rgb, i, window)
            counts[i] = blob[0]
            reason = self._judge(*blob)
            if not reason:
                feats[2 * i:2 * i + 2] = (blob[2] + self.offset, blob[3] + self.offset)
                valid[i] = True
            reasons.append(reason)
        if self.undistort is not None and valid.any():
            feats = self.undistort(feats.reshape(-1, 2)).reshape(-1)
        return MarkerDetection(features=feats, valid=bool(valid.all()), marker_valid=valid, pixel_counts=counts,
                               reasons=tuple(reasons))

    def _coarse_boxes(self, rgb):
        """Per marker (found, row min, row max, col min, col max) on the stride grid (−1: none)."""
        coarse = self.classify(rgb[::self.stride, ::self.stride])
        boxes = np.full((self.n, 5), -1, dtype=np.int64)
        for i in range(self.n):
            rows, cols = np.nonzero(coarse == i)
            if len(rows):
                boxes[i] = (1, rows.min(), rows.max(), cols.min(), cols.max())
        return boxes

    def _numpy_blob(self, rgb, i, window):
        """(pixel count, touches the image border, μu, μv, Σ, Mahalanobis² bound) of marker i
        in ``window`` (rows r0:r1, cols c0:c1), from its mask."""
        r0, r1, c0, c1 = window
        vv, uu = np.nonzero(self.classify(rgb[r0:r1, c0:c1]) == i)
        if len(vv) < self.min_pixels:
            return len(vv), True, np.nan, np.nan, None, None
        H, W = rgb.shape[:2]
        touches = bool(vv.min() + r0 == 0 or uu.min() + c0 == 0 or vv.max() + r0 == H - 1 or uu.max() + c0 == W - 1)
        u, v = uu + c0, vv + r0
        mu, mv = u.mean(), v.mean()
        d = np.vstack([u - mu, v - mv])

        def max_mahalanobis2(lam, vec):
            return float(((d.T @ vec) ** 2 / np.maximum(lam, 1e-12)).sum(axis=1).max())

        return len(u), touches, mu, mv, d @ d.T / len(u), max_mahalanobis2

    def _compiled_blob(self, rgb, i, window, args):
        """:meth:`_numpy_blob` from the compiled pixel sums."""
        r0, r1, c0, c1 = window
        n, su, sv, suu, svv, suv, umin, umax, vmin, vmax = marker_kernel.blob_moments(rgb, i, r0, r1, c0, c1, *args)
        if n < self.min_pixels:
            return n, True, np.nan, np.nan, None, None
        H, W = rgb.shape[:2]
        mu, mv = su / n, sv / n
        S = np.array([[suu / n - mu * mu, suv / n - mu * mv], [suv / n - mu * mv, svv / n - mv * mv]])

        def max_mahalanobis2(lam, vec):
            S_inv = np.ascontiguousarray(vec @ np.diag(1.0 / np.maximum(lam, 1e-12)) @ vec.T)
            return marker_kernel.max_mahalanobis2(rgb, i, r0, r1, c0, c1, *args, mu, mv, S_inv)

        return n, bool(vmin == 0 or umin == 0 or vmax == H - 1 or umax == W - 1), mu, mv, S, max_mahalanobis2

    def _judge(self, n, touches_border, mu, mv, S, max_mahalanobis2) -> str:
        """'' for a valid marker blob, else why not (the validity rules of the module docstring)."""
        if n < self.min_pixels:
            return f"too small ({n} px)"
        if touches_border:
            return "touches the image border"
        lam, vec = np.linalg.eigh(S)  # second moments Σ
        det = float(lam[0] * lam[1])
        expected = 4.0 * np.pi * np.sqrt(det) if det > 0 else 0.0
        if expected <= 0 or abs(n / expected - 1.0) > self.max_ellipse_misfit:
            return f"not a single elliptical blob (area {n} px vs {expected:.0f} px)"
        # Every pixel of a uniform ellipse lies within Mahalanobis distance 2 of its
        # centroid; a cut (occluded) disc has pixels beyond (its corners: √6.6 for a half
        # disc). Tolerance: discretisation of about 1.5 px on the semi-minor axis.
        m2 = max_mahalanobis2(lam, vec)
        r_minor = 2.0 * np.sqrt(max(lam[0], 1e-12))
        if m2 > 4.0 * (1.0 + 1.5 / r_minor) ** 2:
            return f"not a whole elliptical blob (partly occluded? Mahalanobis² {m2:.1f} > 4)"
        return ""


__all__ = ["MarkerDetection", "MarkerDetector"]
