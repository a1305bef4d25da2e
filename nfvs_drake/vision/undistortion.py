"""Undistortion with OpenCV: detected (distorted) pixels back to the pinhole pixels of eq. (8),
and the image warp that makes a rendered pinhole image look like the lens's.

Pixel convention: the project's continuous coordinates (u = column + 0.5, see
:mod:`nfvs_drake.vision.rendering`). ``cv2.undistortPoints`` maps pixels through A⁻¹, so a
common offset of the pixels and the principal point cancels: it is used on the project's
coordinates with the project's A directly. ``cv2.remap`` indexes pixel centres at integers:
the warp's maps subtract the 0.5.
"""

from __future__ import annotations

import cv2
import numpy as np

from ..core.lens_distortion import distort_pixels, is_identity

# Stopping rule of the iterative undistortion: converged to round-off for the distortions of
# real lenses (tests: ≤ 1e-6 px round trip at the image corners of a strong barrel lens).
_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 200, 1e-14)


def undistort_pixels(A, d, pixels) -> np.ndarray:
    """Pinhole pixels (N, 2, px) of the distorted ``pixels`` (N, 2, px; NaN rows stay NaN).

    ``A``: the calibration's intrinsics (3×3, no skew), ``d``: its 8 distortion coefficients
    (:func:`~nfvs_drake.core.lens_distortion.full_coefficients`)."""
    p = np.asarray(pixels, dtype=float).reshape(-1, 2)
    if is_identity(d):
        return p.copy()
    out = np.full_like(p, np.nan)
    ok = np.all(np.isfinite(p), axis=1)
    if ok.any():
        A = np.asarray(A, dtype=float)
        src = np.ascontiguousarray(p[ok].reshape(-1, 1, 2))
        out[ok] = cv2.undistortPoints(src, A, np.asarray(d, dtype=float), None, None, A, _CRITERIA).reshape(-1, 2)
    return out


class DistortionWarp:
    """Warps a rendered pinhole image (RGBA/RGB uint8, H×W) into the image the lens makes:
    output pixel (row, col) samples the pinhole image at the undistorted position of its
    centre (bilinear). Built once per camera: the maps cost one undistortion per pixel."""

    def __init__(self, A, d, width: int, height: int):
        self.identity = is_identity(d)
        if self.identity:
            return
        cols, rows = np.meshgrid(np.arange(width, dtype=float), np.arange(height, dtype=float))
        centres = np.column_stack([cols.ravel() + 0.5, rows.ravel() + 0.5])
        ideal = undistort_pixels(A, d, centres) - 0.5
        self.map_x = ideal[:, 0].reshape(height, width).astype(np.float32)
        self.map_y = ideal[:, 1].reshape(height, width).astype(np.float32)
        # Check: distorting the undistorted centres gives the centres back (else the lens model
        # folds over inside the image and no warp exists).
        back = distort_pixels(np.asarray(A, dtype=float), d, ideal + 0.5)
        self.max_fold_px = float(np.nanmax(np.abs(back - centres)))

    def __call__(self, image: np.ndarray) -> np.ndarray:
        if self.identity:
            return image
        return cv2.remap(image, self.map_x, self.map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)


__all__ = ["DistortionWarp", "undistort_pixels"]
