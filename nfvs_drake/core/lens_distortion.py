"""Lens distortion of a calibrated camera: the forward model that maps ideal (pinhole, eq. 8)
pixels to the pixels a real lens produces.

Models (the coefficient order of OpenCV and ROS camera_info):
- ``plumb_bob``: (k1, k2, p1, p2[, k3]) — radial polynomial and tangential terms;
- ``rational_polynomial``: (k1, k2, p1, p2, k3, k4, k5, k6) — radial ratio
  (1 + k1 r² + k2 r⁴ + k3 r⁶) / (1 + k4 r² + k5 r⁴ + k6 r⁶).
For normalised coordinates (x, y) = A⁻¹ p̄ (eq. 9 without skew) and r² = x² + y²:
x_d = x·radial + 2 p1 x y + p2 (r² + 2 x²), y_d = y·radial + p1 (r² + 2 y²) + 2 p2 x y,
and the distorted pixel is A [x_d, y_d, 1]ᵀ. The inverse (undistortion) has no closed form;
:mod:`nfvs_drake.vision.undistortion` iterates it with OpenCV's ``undistortPoints``.
"""

from __future__ import annotations

import numpy as np

NONE, PLUMB_BOB, RATIONAL_POLYNOMIAL = "none", "plumb_bob", "rational_polynomial"
MODELS = (NONE, PLUMB_BOB, RATIONAL_POLYNOMIAL)
# Number of coefficients each model accepts (plumb_bob: 4 or 5).
COEFFICIENT_COUNTS = {NONE: (0,), PLUMB_BOB: (4, 5), RATIONAL_POLYNOMIAL: (8,)}


def full_coefficients(model: str, coefficients) -> np.ndarray:
    """The 8 OpenCV coefficients (k1, k2, p1, p2, k3, k4, k5, k6) of ``model`` (zeros padded)."""
    if model not in MODELS:
        raise ValueError(f"distortion model must be one of {', '.join(MODELS)}; got {model!r}")
    c = np.asarray(coefficients, dtype=float).reshape(-1)
    if len(c) not in COEFFICIENT_COUNTS[model]:
        counts = " or ".join(map(str, COEFFICIENT_COUNTS[model]))
        raise ValueError(f"distortion model {model!r} takes {counts} coefficients, got {len(c)}")
    if not np.all(np.isfinite(c)):
        raise ValueError("distortion coefficients must be finite numbers")
    out = np.zeros(8)
    out[:len(c)] = c
    return out


def is_identity(coefficients8) -> bool:
    return not np.any(np.asarray(coefficients8) != 0.0)


def distort_normalized(xy: np.ndarray, d: np.ndarray) -> np.ndarray:
    """Distorted normalised coordinates (N, 2) of ideal ones ``xy`` (N, 2); ``d``: 8 coefficients."""
    k1, k2, p1, p2, k3, k4, k5, k6 = d
    x, y = xy[:, 0], xy[:, 1]
    r2 = x * x + y * y
    radial = (1 + r2 * (k1 + r2 * (k2 + r2 * k3))) / (1 + r2 * (k4 + r2 * (k5 + r2 * k6)))
    xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
    yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
    return np.column_stack([xd, yd])


def distort_pixels(A: np.ndarray, d: np.ndarray, pixels) -> np.ndarray:
    """The pixels (N, 2, px) the lens makes of ideal pixels ``pixels`` (N, 2 or 2N, px)."""
    p = np.asarray(pixels, dtype=float).reshape(-1, 2)
    if is_identity(d):
        return p.copy()
    m = np.column_stack([p, np.ones(len(p))]) @ np.linalg.inv(A).T
    md = distort_normalized(m[:, :2] / m[:, 2:3], d)
    return (np.column_stack([md, np.ones(len(md))]) @ np.asarray(A, dtype=float).T)[:, :2]


__all__ = ["COEFFICIENT_COUNTS", "MODELS", "NONE", "PLUMB_BOB", "RATIONAL_POLYNOMIAL", "distort_normalized",
           "distort_pixels", "full_coefficients", "is_identity"]
