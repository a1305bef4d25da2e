"""The N-point homography of a planar target: board plane → image, from every detected corner.

For N ≥ 4 detected corners with board coordinates (x_i, y_i) (m, target frame T) and
pixels p_i (px), the homography G_T with p_i ∝ G_T [x_i, y_i, 1]ᵀ is the normalised DLT
least-squares solution (Hartley & Zisserman, alg. 4.2, both point sets normalised), with
optional robust reweighting: iteratively reweighted least squares with Huber weights on
the reprojection residual ‖p_i − π(G_T x_i)‖ (scale ``robust_scale_px``); a corner whose
residual exceeds 3 scales is an outlier, and the final G_T is the least-squares fit of the
inliers. The 4 features of eq. (8) are then the outer corners predicted by G_T — also where
their tags were not detected (partial occlusion).

Why this is the N-point homography of eq. (10): the homography the controller computes
from the goal features p̄* and these predicted features p̄ (four points determine it) is
G = G_T G_T*⁻¹ — the least-squares fit of all N corners, not of the four.

The fit is valid when at least 4 corners (``min_corners``) are inliers, they are well
spread — the convex hull of the inliers covers at least ``min_spread`` of the board's
outer quadrilateral (in board coordinates) — and the inliers' RMS residual is at most
``max_residual_px``.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from .homography import _normalising_transform, dlt_matrix
from .kernels import board_fit_kernel
from .kernels.jit import kernels_enabled
from .kernels.status_codes import OK


@dataclasses.dataclass(frozen=True)
class CornerFitSettings:
    """Validity and robustness of :func:`fit_board_homography`."""

    min_corners: int = 4
    min_spread: float = 0.3  # fraction of the board's outer quadrilateral the inliers' hull covers
    max_residual_px: float = 2.0  # RMS reprojection residual of the inliers, px
    robust: bool = True
    robust_scale_px: float = 2.0  # Huber scale of the reweighting, px (4 σ of 0.5 px noise)
    iterations: int = 5


@dataclasses.dataclass(frozen=True)
class CornerFit:
    """One frame's fit: ``G`` (3×3, board xy → px, ‖G‖_F = 1; NaN when no fit), ``features``
    (8, px: the predicted outer corners; NaN when no fit), ``valid``, ``inliers`` (N bool),
    ``residual_px`` (RMS over the inliers), ``spread`` (hull fraction) and ``reason`` ('' when valid)."""

    G: np.ndarray
    features: np.ndarray
    valid: bool
    inliers: np.ndarray
    residual_px: float
    spread: float
    reason: str


def normalised_board(board_xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Hartley's similarity T_b of the board points ``board_xy`` (N, 2) and the normalised
    homogeneous points (N, 3): the board side of :func:`weighted_dlt`, for a caller that fits
    the same points frame after frame."""
    Tb = _normalising_transform(board_xy)
    return Tb, np.column_stack([board_xy, np.ones(len(board_xy))]) @ Tb.T


def weighted_dlt(board_xy: np.ndarray, pixels: np.ndarray, weights: np.ndarray, board=None) -> np.ndarray:
    """G (‖G‖_F = 1, G[2, 2] ≥ 0) minimising Σ w_i² ‖algebraic error_i‖² in normalised
    coordinates (Hartley's normalisation of both point sets); ValueError when a set's points
    coincide. (The sign is free — G and −G project alike —; G[2, 2] ≥ 0 is the board origin's
    depth in front of the camera.) ``board``: :func:`normalised_board` of ``board_xy``, when
    the caller holds it (the same numbers)."""
    Tb, xb = normalised_board(board_xy) if board is None else board
    Tp = _normalising_transform(pixels)
    xp = np.column_stack([pixels, np.ones(len(pixels))]) @ Tp.T
    M = dlt_matrix(xb, xp) * np.repeat(weights, 2)[:, None]
    # The null vector of M: the eigenvector of MᵀM (9×9) with the smallest eigenvalue — the
    # last right singular vector of M, at a fraction of an SVD's cost (normalised coordinates
    # keep MᵀM well conditioned).
    _, V = np.linalg.eigh(M.T @ M)
    G = np.linalg.solve(Tp, V[:, 0].reshape(3, 3) @ Tb)
    G = G / np.linalg.norm(G)
    return -G if G[2, 2] < 0 else G  # the sign that puts the board's origin at a positive scale


def apply_homography(G: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """π(G [x, y, 1]ᵀ) for each row of ``xy`` (N, 2)."""
    q = np.column_stack([xy, np.ones(len(xy))]) @ G.T
    return q[:, :2] / q[:, 2:3]


def hull_area(xy: np.ndarray) -> float:
    """Area of the convex hull of 2-D points (monotone chain), in their units²."""
    pts = sorted(set(map(tuple, np.asarray(xy, dtype=float))))
    if len(pts) < 3:
        return 0.0

    def half(points):
        chain = []
        for p in points:
            while len(chain) >= 2 and ((chain[-1][0] - chain[-2][0]) * (p[1] - chain[-2][1])
                                       - (chain[-1][1] - chain[-2][1]) * (p[0] - chain[-2][0])) <= 0:
                chain.pop()
            chain.append(p)
        return chain

    hull = np.array(half(pts)[:-1] + half(pts[::-1])[:-1])
    x, y = hull[:, 0], hull[:, 1]
    return 0.5 * abs(float(x @ np.roll(y, -1) - y @ np.roll(x, -1)))


def fit_board_homography(board_xy, pixels, detected, outer_xy, settings: CornerFitSettings = CornerFitSettings()
                         ) -> CornerFit:
    """Fit G_T to the detected corners (see the module docstring): the compiled kernel
    (:mod:`~nfvs_drake.core.kernels.board_fit_kernel`) when it gives a valid fit, else — and
    with ``NFVS_DRAKE_KERNELS=numpy`` — the reference :func:`fit_board_homography_reference`,
    which words the reason of an invalid fit. Arguments as the reference's."""
    if kernels_enabled():
        board = np.ascontiguousarray(board_xy, dtype=float)
        px = np.ascontiguousarray(pixels, dtype=float).reshape(-1, 2)
        outer = np.ascontiguousarray(outer_xy, dtype=float)
        detected_rows = np.ascontiguousarray(detected, dtype=np.bool_)
        if board.ndim == 2 and board.shape[1] == 2 and px.shape == board.shape and outer.shape == (4, 2) \
                and detected_rows.shape == (len(board),):
            status, G, features, inliers, residual, spread = board_fit_kernel.fit(
                board, px, detected_rows, outer, int(settings.min_corners), float(settings.min_spread),
                float(settings.max_residual_px), bool(settings.robust), float(settings.robust_scale_px),
                int(settings.iterations))
            if status == OK:
                return CornerFit(G, features, True, inliers, float(residual), float(spread), "")
    return fit_board_homography_reference(board_xy, pixels, detected, outer_xy, settings)


def fit_board_homography_reference(board_xy, pixels, detected, outer_xy,
                                   settings: CornerFitSettings = CornerFitSettings()) -> CornerFit:
    """Fit G_T to the detected corners (see the module docstring): the numpy reference.

    ``board_xy`` (N, 2, m) and ``pixels`` (N, 2, px) row by row; ``detected`` (N bool: the
    corners the detector reported — rows not detected are ignored, their pixels may be NaN);
    ``outer_xy`` (4, 2, m): the board's outer corners O_1..O_4.
    """
    board_xy = np.asarray(board_xy, dtype=float)
    outer_xy = np.asarray(outer_xy, dtype=float)
    pixels = np.asarray(pixels, dtype=float).reshape(-1, 2)
    detected = np.asarray(detected, dtype=bool) & np.all(np.isfinite(pixels), axis=1)
    n_all = len(board_xy)
    none = np.full(8, np.nan)

    def fail(reason, G=np.full((3, 3), np.nan), inliers=np.zeros(n_all, bool), residual=np.nan, spread=0.0):
        return CornerFit(G, none, False, inliers, residual, spread, reason)

    ox, oy = outer_xy[:, 0], outer_xy[:, 1]  # the outer quadrilateral's area (corners in order): shoelace
    board_area = 0.5 * abs(float(ox @ oy[[1, 2, 3, 0]] - oy @ ox[[1, 2, 3, 0]]))
    if detected.sum() < max(settings.min_corners, 4):
        return fail(f"{int(detected.sum())} corners detected (need {max(settings.min_corners, 4)})")
    idx = np.flatnonzero(detected)
    bxy, px = board_xy[idx], pixels[idx]
    if len(idx) < n_all and hull_area(bxy) < 1e-6 * board_area:
        return fail("the detected corners are (nearly) collinear")
    w = np.ones(len(idx))
    try:
        G = weighted_dlt(bxy, px, w)
    except ValueError as err:  # every detected pixel at one place: not a view of the board
        return fail(f"the detected corners are degenerate ({err})")
    r = np.sqrt(((apply_homography(G, bxy) - px) ** 2).sum(axis=1))
    scale = settings.robust_scale_px
    if settings.robust and np.any(r > scale):
        for _ in range(settings.iterations):
            w_new = np.sqrt(np.where(r <= scale, 1.0, scale / np.maximum(r, 1e-300)))  # Huber (square-rooted: rows)
            if np.allclose(w_new, w, atol=1e-6):
                break
            w = w_new
            G = weighted_dlt(bxy, px, w)
            r = np.sqrt(((apply_homography(G, bxy) - px) ** 2).sum(axis=1))
    inl = r <= (3.0 * scale if settings.robust else np.inf)
    if settings.robust and not inl.all() and inl.sum() >= 4:  # the final estimate: least squares on the inliers
        G = weighted_dlt(bxy[inl], px[inl], np.ones(int(inl.sum())))
        r = np.sqrt(((apply_homography(G, bxy) - px) ** 2).sum(axis=1))
    inliers = np.zeros(n_all, bool)
    inliers[idx[inl]] = True
    residual = float(np.sqrt(np.mean(r[inl] ** 2))) if inl.any() else np.inf
    if inl.all() and len(idx) == n_all:  # every corner: the hull is the board's outer quadrilateral
        spread = 1.0
    else:
        spread = hull_area(bxy[inl]) / board_area if inl.sum() >= 3 else 0.0
    features = apply_homography(G, outer_xy).reshape(8)
    if not np.all(np.isfinite(features)):
        return fail("the fitted homography puts an outer corner at infinity", G, inliers, residual, spread)
    reason = ""
    if inl.sum() < max(settings.min_corners, 4):
        reason = f"{int(inl.sum())} inlier corners (need {max(settings.min_corners, 4)})"
    elif spread < settings.min_spread:
        reason = f"the inlier corners cover {spread:.0%} of the board (need {settings.min_spread:.0%})"
    elif residual > settings.max_residual_px:
        reason = f"RMS residual {residual:.2f} px > {settings.max_residual_px} px"
    return CornerFit(G, features, not reason, inliers, residual, spread, reason)


__all__ = ["CornerFit", "CornerFitSettings", "apply_homography", "fit_board_homography",
           "fit_board_homography_reference", "hull_area", "normalised_board", "weighted_dlt"]
