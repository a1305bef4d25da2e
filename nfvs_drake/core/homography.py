"""Homography estimation and decomposition from pixels alone (section 2, eqs. 5, 6, 10).

Given the four goal-image pixels p_i* and current pixels p_i, this module computes
- the projective homography G with p_i = α_i G p_i* (eq. 10) by the normalised DLT
  (Hartley & Zisserman, alg. 4.2),
- the Euclidean homography H = A⁻¹ G A, scaled so that H = R + (x_f/d*) n*ᵀ (eq. 5),
  i.e. with unit middle singular value and positive depth ratios,
- the depth ratios α_i = z_i*/z_i (eq. 5) and the distance ratio γ = d/d* = det H (eq. 55),
- the decomposition of H into (R, x_f/d*, n*) (Faugeras; Ma, Soatto, Košecká & Sastry,
  "An Invitation to 3-D Vision", sec. 5.3.3). Of the four algebraic solutions the ones
  that put every point in front of both cameras are kept; of those (normally two) the one
  whose n* is closest to a prior normal is returned (paper, footnote 2).

Units: pixels in px; x_f/d* is dimensionless; rotations map goal-frame to current-frame
coordinates (eq. 1).
"""

from __future__ import annotations

import dataclasses
import math
from itertools import combinations

import numpy as np

from .camera_model import check_intrinsics

_DEGENERATE_AREA = 1e-6  # normalised triangle area below which 3 points count as collinear
_PURE_ROTATION_GAP = 1e-10  # σ1² − σ3² below which H is treated as a pure rotation
# σ1² − σ3² under which a noisy H with no valid branch is taken as a rotation: for H ≈ I + t nᵀ
# the gap is ≈ 2‖t‖, so 4e-2 ↔ ‖x_f/d*‖ ≈ 2 % — the translation below which the controller
# already treats n* as noise (BRANCH_MIN_TRANSLATION). Measured need: with σ = 0.5 px pixel
# noise a camera at the goal decomposes to ‖t‖ up to 0.7 % (gap 1.4e-2) with both branches'
# normals ⟂ the optical axis, failing the visibility tests (1e-2 was too tight for it).
_NEAR_ROTATION_GAP = 4e-2


def _cross(a, b) -> np.ndarray:
    """a × b for 3-vectors (np.cross is slow on single vectors)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def _as_pixels(name: str, pixels) -> np.ndarray:
    try:
        p = np.asarray(pixels, dtype=float)
    except (TypeError, ValueError) as err:
        raise ValueError(f"{name}: pixel coordinates must be numbers ({err})") from None
    if p.ndim == 1 and p.size % 2 == 0:
        p = p.reshape(-1, 2)
    if p.ndim != 2 or p.shape[1] != 2:
        raise ValueError(f"{name}: expected an (N, 2) array of pixel coordinates, got shape {p.shape}")
    if p.shape[0] < 4:
        raise ValueError(f"{name}: a homography needs at least 4 points, got {p.shape[0]}")
    if not np.all(np.isfinite(p)):
        raise ValueError(f"{name}: pixel coordinates contain NaN or inf (a marker was not detected?)")
    return p


def _normalising_transform(p: np.ndarray) -> np.ndarray:
    """Similarity T moving the centroid to 0 and the mean distance to √2 (Hartley)."""
    c = p.mean(axis=0)
    d = np.mean(np.linalg.norm(p - c, axis=1))
    if d <= 0.0:
        raise ValueError("homography: all points coincide")
    s = np.sqrt(2.0) / d
    return np.array([[s, 0.0, -s * c[0]], [0.0, s, -s * c[1]], [0.0, 0.0, 1.0]])


def _check_general_position(name: str, pn: np.ndarray) -> None:
    for i, j, k in combinations(range(len(pn)), 3):
        a = pn[j] - pn[i]
        b = pn[k] - pn[i]
        if abs(a[0] * b[1] - a[1] * b[0]) < _DEGENERATE_AREA:
            raise ValueError(
                f"{name}: points {i}, {j}, {k} are (nearly) collinear; the homography of eq. (10) "
                "needs four coplanar points with no three on a line"
            )


def _prepare(name: str, pixels):
    """Validated pixels, their Hartley transform and normalised homogeneous points."""
    p = _as_pixels(name, pixels)
    T = _normalising_transform(p)
    x = np.column_stack([p, np.ones(len(p))]) @ T.T
    _check_general_position(name, x[:, :2])
    return p, T, x


def dlt_matrix(xs: np.ndarray, x: np.ndarray) -> np.ndarray:
    """The 2N × 9 DLT system M vec(G) = 0 of x_i ∝ G xs_i (homogeneous (N, 3) point sets):
    two rows of x_i × (G xs_i) = 0 per point (Hartley & Zisserman, eq. 4.3)."""
    M = np.zeros((2 * len(x), 9))
    M[0::2, 3:6] = -x[:, 2:3] * xs
    M[0::2, 6:9] = x[:, 1:2] * xs
    M[1::2, 0:3] = x[:, 2:3] * xs
    M[1::2, 6:9] = -x[:, 0:1] * xs
    return M


def _dlt(prepared_goal, prepared_current) -> np.ndarray:
    _, Ts, xs = prepared_goal
    _, T, x = prepared_current
    if xs.shape != x.shape:
        raise ValueError(f"homography: {xs.shape[0]} goal points but {x.shape[0]} current points")
    _, _, Vt = np.linalg.svd(dlt_matrix(xs, x))
    G = np.linalg.solve(T, Vt[-1].reshape(3, 3) @ Ts)
    return G / np.linalg.norm(G)


def estimate_projective_homography(goal_pixels, pixels) -> np.ndarray:
    """Projective homography G with p_i ∝ G p_i* (eq. 10), by the normalised DLT.

    ``goal_pixels`` p_i* and ``pixels`` p_i are (N ≥ 4, 2) arrays in px with row i of
    each belonging to the same target point. G is returned with ‖G‖_F = 1 (its scale is
    fixed later by :func:`euclidean_homography`). Raises ``ValueError`` for fewer than 4
    points, NaN/inf, or three (nearly) collinear points in either image.
    """
    return _dlt(_prepare("goal_pixels", goal_pixels), _prepare("pixels", pixels))


def euclidean_homography(G, A, goal_normalized) -> tuple[np.ndarray, np.ndarray]:
    """H = A⁻¹ G A (eq. 10) scaled to H = R + (x_f/d*) n*ᵀ, and the depth ratios α_i.

    The scale is fixed by the unit middle singular value of a Euclidean homography and the
    sign by α_i = z_i*/z_i > 0 (eq. 5): α_i = 1 / (H m_i*)_z. ``goal_normalized`` holds
    the m_i* = A⁻¹ p_i* as (N, 3). Raises ``ValueError`` if the signs of (H m_i*)_z
    disagree, which means a point is behind a camera or the correspondences are wrong.
    """
    A = check_intrinsics(A)
    H = np.linalg.solve(A, np.asarray(G, dtype=float) @ A)
    sv = np.linalg.svd(H, compute_uv=False)
    if not np.all(np.isfinite(sv)) or sv[1] <= 0.0:
        raise ValueError("euclidean_homography: degenerate homography (rank < 2)")
    H = H / sv[1]
    q = np.asarray(goal_normalized, dtype=float) @ H.T
    zq = q[:, 2]
    if np.all(zq < 0):
        H, zq = -H, -zq
    if not np.all(zq > 0):
        raise ValueError(
            "euclidean_homography: the points cannot all be in front of the camera "
            "(inconsistent depth-ratio signs); check the correspondences and that no point "
            "is behind the camera"
        )
    return H, 1.0 / zq


@dataclasses.dataclass(frozen=True)
class HomographySolution:
    """One physically valid decomposition H = R + t n*ᵀ (eq. 5), t = x_f/d*."""

    R: np.ndarray  # rotation, goal → current frame (eq. 1)
    t: np.ndarray  # x_f / d*, dimensionless
    n_star: np.ndarray  # unit plane normal in the goal frame, n*ᵀ m_i* > 0
    # visibility_margin() of this solution for the image it was decomposed from (NaN: not known)
    margin: float = math.nan


def decompose_euclidean_homography(H, goal_normalized, current_normalized) -> list[HomographySolution]:
    """All physically valid solutions (R, x_f/d*, n*) of H = R + (x_f/d*) n*ᵀ.

    Implements the SVD construction of Ma et al. (2004, sec. 5.3.3) and keeps the
    solutions with n*ᵀ m_i* > 0 (points in front of the goal camera) and
    (R n*)ᵀ m_i > 0 (in front of the current camera). For a pure rotation (σ1 = σ3 = 1)
    a single solution with t = 0 and n* = NaN (undetermined) is returned; likewise when
    σ1² − σ3² < 4e-2 (‖t‖ ≲ 2 % of d*) and noise has made both branches fail the visibility
    tests, and whenever no candidate passes at all (an A with a calibration error: see the comment).
    """
    H = np.asarray(H, dtype=float)
    ms = np.asarray(goal_normalized, dtype=float)
    m = np.asarray(current_normalized, dtype=float)
    candidates = algebraic_solutions(H)
    if candidates is None:
        return [_nearest_rotation_solution(H)]
    margins = [visibility_margin(c, ms, m) for c in candidates]
    solutions = [dataclasses.replace(c, margin=g) for c, g in zip(candidates, margins) if g > 0.0]
    if not solutions and _eigen_gap(H) < _NEAR_ROTATION_GAP:
        # Measured (noisy) pixels of a camera almost at the goal: the translation is below
        # the noise and n* is undetermined, so the visibility tests can fail for both
        # branches. Treat it as the pure rotation it nearly is.
        return [_nearest_rotation_solution(H)]
    if not solutions:
        # No branch puts every point in front of both cameras: the A the homography was
        # computed with is wrong — an aspect-ratio error makes A_est⁻¹ A R A⁻¹ A_est non-rigid
        # (every real calibration has some) — or the correspondences are. With correct
        # correspondences the true branch is valid for the true A, so the data say only that
        # H is not Euclidean. Answer as for a rotation: R the nearest rotation to H, t = 0 and
        # n* undetermined (the prior), consistent with the calibration; the translation is then
        # servoed from the image (eq. 41 uses p_e1 and α_1, not the decomposition's t).
        # Tests: optical-axis turns with independent u/v focal errors up to 3 %.
        return [_nearest_rotation_solution(H)]
    return solutions


def _eigen_gap(H) -> float:
    evals = np.linalg.eigvalsh(H.T @ H)
    return float(max(evals.max(), 0.0) - max(evals.min(), 0.0))


def visibility_margin(solution: HomographySolution, goal_normalized, current_normalized) -> float:
    """min_i of n*ᵀ m_i* and (R n*)ᵀ m_i (normalised coordinates): positive when every point
    is in front of both cameras — the physical validity of a decomposition."""
    n, R = solution.n_star, solution.R
    return float(min(np.min(goal_normalized @ n), np.min(current_normalized @ (R @ n))))


def algebraic_solutions(H) -> list[HomographySolution] | None:
    """The four algebraic solutions (R, x_f/d*, ±n*) of H = R + t nᵀ (Ma et al. 2004,
    sec. 5.3.3), valid or not; None for a pure rotation (σ1 = σ3)."""
    evals, V = np.linalg.eigh(H.T @ H)
    order = np.argsort(evals)[::-1]
    s1, _, s3 = np.clip(evals[order], 0.0, None)
    V = V[:, order]
    if s1 - s3 < _PURE_ROTATION_GAP:
        return None
    v1, v2, v3 = V[:, 0], V[:, 1], V[:, 2]
    a = np.sqrt(max(1.0 - s3, 0.0))
    b = np.sqrt(max(s1 - 1.0, 0.0))
    c = np.sqrt(s1 - s3)
    Hv2 = H @ v2
    out = []
    for u in ((a * v1 + b * v3) / c, (a * v1 - b * v3) / c):
        N = _cross(v2, u)
        U = np.column_stack([v2, u, N])
        Hu = H @ u
        W = np.column_stack([Hv2, Hu, _cross(Hv2, Hu)])
        R = W @ U.T
        if np.abs(R.T @ R - np.eye(3)).max() > 1e-9:  # inconsistent data: project onto SO(3)
            Ur, _, Vr = np.linalg.svd(R)
            R = Ur @ np.diag([1.0, 1.0, np.linalg.det(Ur @ Vr)]) @ Vr
        N = N / np.sqrt(N @ N)
        T = (H - R) @ N
        out += [HomographySolution(R=R, t=sign * T, n_star=sign * N) for sign in (1.0, -1.0)]
    return out


def _nearest_rotation_solution(H) -> HomographySolution:
    """Pure-rotation solution: R = the rotation nearest to H (SVD), t = 0, n* undetermined."""
    U, _, Wt = np.linalg.svd(H)
    R = U @ np.diag([1.0, 1.0, np.linalg.det(U @ Wt)]) @ Wt
    return HomographySolution(R=R, t=np.zeros(3), n_star=np.full(3, np.nan))


__all__ = ["HomographySolution", "algebraic_solutions", "dlt_matrix", "decompose_euclidean_homography",
           "estimate_projective_homography", "euclidean_homography", "visibility_margin"]
