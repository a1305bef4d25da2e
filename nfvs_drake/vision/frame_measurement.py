"""What a sampled ideal camera measures in frame k: the lab's measurement chain applied to
the analytic projection (eq. 8) of the target.

    true outer features p̄ (8, px) ─► every corner (the board's homography through p̄)
      ─► lens distortion ─► + noise σ per coordinate ─► tags dropped with probability p
      ─► undistortion (OpenCV) ─► N-point homography fit ─► predicted outer corners (8, px)

For the 4-point target there is no fit: the 4 points are distorted, noised and undistorted.
Frame k draws its noise (then its dropouts) from the generator seeded by (seed, k), so a
run's measurements do not depend on how often or in which process they are computed; with
no lens and 4 points, frame k is p̄ + σ·N(0, 1)⁸ exactly as before this module existed.
Frame 0 drops no tag: a run starts once the target is seen.
"""

from __future__ import annotations

import numpy as np

from ..core.corner_homography import CornerFitSettings, fit_board_homography, normalised_board, weighted_dlt
from ..core.kernels import board_view_kernel
from ..core.kernels.lapack_routines import checked_addresses
from ..core.kernels.status_codes import OK
from ..core.lens_distortion import distort_pixels, is_identity
from ..core.tag_board import TagBoardLayout
from .undistortion import undistort_pixels


def frame_noise(seed: int, frame: int, sigma_px: float, size: int = 8) -> np.ndarray:
    """The pixel noise (``size``, px) of frame ``frame``: zero-mean Gaussian, standard deviation
    ``sigma_px``, from the generator seeded by (``seed``, ``frame``)."""
    if sigma_px == 0.0:
        return np.zeros(size)
    return sigma_px * np.random.default_rng([int(seed), int(frame)]).standard_normal(size)


class FrameMeasurement:
    """``measure(p̄, k)`` → (measured features (8, px), valid) of frame k (module docstring).

    ``A``: the camera's true intrinsics (its lens distorts through them); ``A_calibrated``:
    the calibration's (what the undistortion uses); ``distortion``: 8 OpenCV coefficients;
    ``undistort``: whether the chain undistorts; ``sigma_px``, ``seed``: the noise;
    ``board``: a :class:`~nfvs_drake.core.tag_board.TagBoardLayout` or None (4 points);
    ``tag_dropout``: probability a tag is missed per frame; ``fit``: CornerFitSettings.
    """

    def __init__(self, A, A_calibrated, distortion, *, undistort: bool = True, sigma_px: float = 0.0, seed: int = 0,
                 board: TagBoardLayout | None = None, tag_dropout: float = 0.0,
                 fit: CornerFitSettings = CornerFitSettings()):
        self.A, self.A_calibrated = np.asarray(A, dtype=float), np.asarray(A_calibrated, dtype=float)
        self.d = np.asarray(distortion, dtype=float)
        self.lens = not is_identity(self.d)
        self.undistort = bool(undistort)
        self.sigma, self.seed = float(sigma_px), int(seed)
        self.board, self.dropout, self.fit = board, float(tag_dropout), fit
        if board is not None:
            self.corners_xy = board.corners_xy()
            self.outer_xy = self.corners_xy[board.outer_corner_rows()]
            # Constant every frame: the outer corners' side of the DLT, the corners homogeneous.
            self._outer_normalised = normalised_board(self.outer_xy)
            self._corners_h = np.column_stack([self.corners_xy, np.ones(len(self.corners_xy))])
            self._board_view = self._compiled_board_view()
        self.last_fit = None  # the CornerFit of the latest frame (diagnostics)

    @property
    def trivial(self) -> bool:
        """No lens, no board, no dropout: frame k is p̄ + noise."""
        return self.board is None and not self.lens

    def can_fail(self) -> bool:
        """Whether a frame can be invalid: any board's, whose N-point fit refuses a frame with
        too few tags, too small a spread or too large a residual — with dropped tags, and also
        under pixel noise alone."""
        return self.board is not None

    def _compiled_board_view(self):
        """The compiled corner_pixels' arguments (core/kernels/board_view_kernel.py: numpy's own
        LAPACK and BLAS, the same pixels bit for bit) where this process's checks say so, else None."""
        routines = board_view_kernel.routine_addresses(checked_addresses())
        if routines is None:
            return None
        Tb, xb = self._outer_normalised
        view = (*routines, np.ascontiguousarray(xb), np.ascontiguousarray(Tb), np.ascontiguousarray(self._corners_h))
        rng = np.random.default_rng(20261221)  # checked against the reference on a few frames of this board
        for _ in range(20):
            features = (self.outer_xy @ rng.normal(0.0, 1.0, (2, 2)) * 10.0 ** rng.uniform(2, 4)
                        + rng.uniform(0, 600, 2)).reshape(8)
            status, pixels = board_view_kernel.corner_pixels(*view, features)
            if status != OK or not np.array_equal(pixels, self._corner_pixels_reference(features)):
                return None
        return view

    def corner_pixels(self, features) -> np.ndarray:
        """The true (pinhole) pixels of every corner (N, 2, px) given the outer ones (8, px):
        compiled where :meth:`_compiled_board_view` holds, else the reference (the same numbers)."""
        if self._board_view is not None:
            status, pixels = board_view_kernel.corner_pixels(*self._board_view,
                                                             np.ascontiguousarray(features, dtype=float).reshape(8))
            if status == OK:
                return pixels
        return self._corner_pixels_reference(features)

    def _corner_pixels_reference(self, features) -> np.ndarray:
        G = weighted_dlt(self.outer_xy, np.asarray(features, dtype=float).reshape(4, 2), np.ones(4),
                         self._outer_normalised)
        q = self._corners_h @ G.T  # apply_homography(G, corners_xy)
        return q[:, :2] / q[:, 2:3]

    def __call__(self, features, k: int) -> tuple[np.ndarray, bool]:
        u = np.asarray(features, dtype=float).reshape(8)
        if self.trivial:
            return u + frame_noise(self.seed, k, self.sigma), True
        ideal = u.reshape(4, 2) if self.board is None else self.corner_pixels(u)
        n = len(ideal)
        pixels = distort_pixels(self.A, self.d, ideal) if self.lens else ideal.copy()
        rng = np.random.default_rng([self.seed, int(k)])
        if self.sigma > 0:
            pixels = pixels + self.sigma * rng.standard_normal(2 * n).reshape(n, 2)
        if self.lens and self.undistort:
            pixels = undistort_pixels(self.A_calibrated, self.d, pixels)
        if self.board is None:
            return pixels.reshape(8), True
        detected = np.ones(n, dtype=bool)
        if self.dropout > 0 and k > 0:
            detected = np.repeat(rng.random(self.board.count) >= self.dropout, 4)
        fit = fit_board_homography(self.corners_xy, pixels, detected, self.outer_xy, self.fit)
        self.last_fit = fit
        return fit.features, fit.valid


__all__ = ["FrameMeasurement", "frame_noise"]
