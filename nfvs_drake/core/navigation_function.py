"""Image-space navigation function φ(p̄_d) of Appendix C (eqs. C.1–C.9).

φ maps the open image box D = (u_min, u_max) × (v_min, v_max) (per point, 4 points) to
[0, 1): it is 0 only at the goal image p̄*, and tends to 1 as any point approaches the
image border. Pixel coordinates are in px; φ is dimensionless and ∇φ is in 1/px.

No ``from __future__ import annotations`` here: :class:`ImageBounds` is also a scenario
section, and ``yaml_load_typed`` reads its fields' types at run time.
"""

import dataclasses
import math

import numpy as np


@dataclasses.dataclass
class ImageBounds:
    """Pixel limits of the visibility set D (App. C), px. Also the scenario's
    ``image_bounds`` section (loadable with ``yaml_load_typed``)."""

    # Left edge of the image, px.
    u_min: float = 0.0
    # Right edge, px.
    u_max: float = 512.0
    # Top edge, px.
    v_min: float = 0.0
    # Bottom edge, px.
    v_max: float = 512.0

    def __post_init__(self):
        if not (self.u_max > self.u_min and self.v_max > self.v_min):
            raise ValueError(f"image bounds must satisfy u_max > u_min and v_max > v_min, got {self}")

    def border_margin(self, features) -> float:
        """Smallest distance (px) of any feature to the image border; negative when outside."""
        p = np.asarray(features, dtype=float).reshape(-1, 2)
        if p.shape[0] <= 8:  # a few points (the run monitor, every step): plain floats
            return self._few_points_margin(p.ravel().tolist())
        return float(
            np.min(
                np.concatenate(
                    [p[:, 0] - self.u_min, self.u_max - p[:, 0], p[:, 1] - self.v_min, self.v_max - p[:, 1]]
                )
            )
        )

    def _few_points_margin(self, values: list) -> float:
        """``border_margin`` of a flat list u1, v1, u2, ...: np.min's value, NaN included."""
        if any(x != x for x in values):
            return math.nan
        u, v = values[0::2], values[1::2]
        return min(min(u) - self.u_min, self.u_max - max(u), min(v) - self.v_min, self.v_max - max(v))


class NavigationFunction:
    """φ = φ̄/(1 + φ̄), φ̄ = ½ fᵀ K f, f_j = (ζ_j − ζ_j*)/(1 − ζ_j^{2κ})^{1/2κ} (C.2–C.5).

    Args:
        goal_features: p̄* (8,), px, strictly inside ``bounds``.
        K: 8×8 symmetric positive-definite gain (or its 8 diagonal entries).
        kappa: κ > 0 (paper: 8). Uses |ζ|^{2κ} so that non-integer κ stays real.
        bounds: image limits (C.1).
    """

    def __init__(self, goal_features, K, kappa: float = 8.0, bounds: ImageBounds = ImageBounds()):
        self.bounds = bounds
        K = np.asarray(K, dtype=float)
        if K.shape == (8,):
            K = np.diag(K)
        if K.shape != (8, 8) or not np.allclose(K, K.T):
            raise ValueError(f"navigation function: K must be a symmetric 8×8 matrix or 8 diagonal entries, got {K.shape}")
        if np.min(np.linalg.eigvalsh(K)) <= 0.0:
            raise ValueError("navigation function: K must be positive definite")
        if not kappa > 0:
            raise ValueError(f"navigation function: κ must be positive, got {kappa}")
        self.K = K
        self.kappa = float(kappa)
        lo = np.tile([bounds.u_min, bounds.v_min], 4)
        hi = np.tile([bounds.u_max, bounds.v_max], 4)
        self._scale = 2.0 / (hi - lo)  # ∂ζ/∂p̄ (C.7)
        self._offset = (hi + lo) / (hi - lo)
        self.goal_features = np.asarray(goal_features, dtype=float).reshape(8)
        self.zeta_star = self.zeta(self.goal_features)
        if np.any(np.abs(self.zeta_star) >= 1.0):
            raise ValueError("navigation function: the goal image p̄* must lie strictly inside the image bounds")

    def kernel_parameters(self) -> tuple:
        """(K, κ, ∂ζ/∂p̄, offset, ζ*) as the compiled planner kernel takes them."""
        return self.K, self.kappa, self._scale, self._offset, self.zeta_star

    def zeta(self, features) -> np.ndarray:
        """Model-space coordinates ζ(p̄) ∈ (−1, 1)^8 (C.1)."""
        return self._scale * np.asarray(features, dtype=float).reshape(8) - self._offset

    def _parts(self, features):
        z = self.zeta(features)
        az = np.abs(z)
        if not np.all(np.isfinite(z)):
            raise ValueError("navigation function: features contain NaN or inf")
        if np.any(az >= 1.0):
            raise ValueError(
                "navigation function: a feature lies on or outside the image border, where φ is not defined"
            )
        k2 = 2.0 * self.kappa
        den = 1.0 - az**k2
        f = (z - self.zeta_star) / den ** (1.0 / k2)
        phibar = 0.5 * f @ self.K @ f
        return z, az, den, f, phibar

    def value(self, features) -> float:
        """φ(p̄) ∈ [0, 1) (C.5). Raises ``ValueError`` outside the open image box."""
        *_, phibar = self._parts(features)
        return float(phibar / (1.0 + phibar))

    def gradient(self, features) -> np.ndarray:
        """∇φ(p̄) (8,), 1/px (C.6–C.9)."""
        return self.value_and_gradient(features)[1]

    def value_and_gradient(self, features) -> tuple[float, np.ndarray]:
        """(φ, ∇φ) in one evaluation."""
        z, az, den, f, phibar = self._parts(features)
        k2 = 2.0 * self.kappa
        dfdz = (1.0 - self.zeta_star * np.sign(z) * az ** (k2 - 1.0)) / den ** ((k2 + 1.0) / k2)  # (C.9)
        dphidz = (f @ self.K) * dfdz / (1.0 + phibar) ** 2  # (C.8)
        return float(phibar / (1.0 + phibar)), dphidz * self._scale  # (C.6, C.7)
