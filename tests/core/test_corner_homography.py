"""The AprilTag board geometry and the N-point homography fit, against independent truth:
the analytic projection of the board's corners at random camera poses."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from helpers import random_rotation
from nfvs_drake.core.camera_model import intrinsic_matrix, project_points
from nfvs_drake.core.corner_homography import CornerFitSettings, apply_homography, fit_board_homography, hull_area
from nfvs_drake.core.tag_board import TagBoardLayout

A = intrinsic_matrix()
BOARD = TagBoardLayout.make(2, 2, 0.0352, 0.0096)
BIG = TagBoardLayout.make(3, 4, 0.03, 0.01, first_id=10)


def _cross2(a, b) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


def _view(layout, R, p_CT):
    """Pixels (N, 2) of the board's corners and of its outer corners for a camera with the board
    frame at rotation R, position p_CT (m) in the camera frame."""
    xy = layout.corners_xy()
    P = np.column_stack([xy, np.zeros(len(xy))]) @ R.T + p_CT
    return project_points(A, P), P


def test_layout_geometry_corner_order_and_extent():
    xy = BOARD.corners_xy()
    assert xy.shape == (16, 2)
    np.testing.assert_allclose(BOARD.outer_corners()[:, :2], [[-0.04, -0.04], [0.04, -0.04], [0.04, 0.04], [-0.04, 0.04]])
    assert BOARD.width_m == pytest.approx(0.08) and BOARD.height_m == pytest.approx(0.08)
    for k in range(BOARD.count):  # each tag's corners: (−x, −y), (+x, −y), (+x, +y), (−x, +y) about its centre
        d = xy[4 * k:4 * k + 4] - BOARD.tag_center(k)
        np.testing.assert_allclose(np.sign(d), [[-1, -1], [1, -1], [1, 1], [-1, 1]])
        np.testing.assert_allclose(np.abs(d), 0.0176)
    assert BOARD.tag_center(0)[1] > BOARD.tag_center(2)[1] and BOARD.tag_center(0)[0] < BOARD.tag_center(1)[0]
    assert BIG.ids == tuple(range(10, 22)) and BIG.outer_corners().shape == (4, 3)


@given(st.integers(0, 10_000))
def test_outer_corners_inside_the_image_put_every_corner_inside(seed):
    """Convexity under perspective (module docstring of core/tag_board.py): for any camera with
    the 4 outer corners in front of it, every corner lies in the convex hull of the outer ones'
    images — so inside the image rectangle whenever they are."""
    rng = np.random.default_rng(seed)
    R = random_rotation(rng, 1.2)
    p = np.r_[rng.uniform(-0.2, 0.2, 2), rng.uniform(0.15, 1.0)]
    pix, P = _view(BIG, R, p)
    outer = BIG.outer_corner_rows()
    if np.any(P[outer, 2] <= 0):
        return
    assert np.all(P[:, 2] > 0)  # z is affine on the plane: positive at the corners, positive inside
    quad = pix[outer]
    for q in pix:  # q is inside the (convex) outer quadrilateral: same side of its 4 edges
        sides = [_cross2(quad[(i + 1) % 4] - quad[i], q - quad[i]) for i in range(4)]
        assert min(sides) >= -1e-6 * max(abs(x) for x in sides) or max(sides) <= 1e-6 * max(abs(x) for x in sides)


def test_fit_reproduces_the_analytic_outer_corners_from_every_subset_of_tags():
    rng = np.random.default_rng(3)
    for _ in range(30):
        pix, _ = _view(BIG, random_rotation(rng, 0.6), np.r_[rng.uniform(-0.05, 0.05, 2), rng.uniform(0.3, 0.8)])
        truth = pix[BIG.outer_corner_rows()].reshape(8)
        for seen in (np.ones(BIG.count, bool), rng.random(BIG.count) < 0.6):
            detected = np.repeat(seen, 4)
            fit = fit_board_homography(BIG.corners_xy(), np.where(detected[:, None], pix, np.nan), detected,
                                       BIG.corners_xy()[BIG.outer_corner_rows()], CornerFitSettings(min_spread=0.0))
            if detected.sum() >= 8:
                assert fit.valid and np.abs(fit.features - truth).max() < 1e-7
                assert fit.residual_px < 1e-7 and fit.inliers.sum() == detected.sum()


def test_noise_averages_over_the_corners():
    """16 corners instead of 4: the outer-corner error shrinks (≈ 1/√N of the 4-point one for a
    homography with 8 parameters over 2N coordinates)."""
    rng = np.random.default_rng(7)
    pix, _ = _view(BOARD, np.diag([1.0, -1.0, -1.0]), np.array([0.0, 0.0, 0.4]))
    outer = BOARD.outer_corner_rows()
    truth = pix[outer].reshape(8)
    errors = {4: [], 16: []}
    for _ in range(400):
        noisy = pix + 0.5 * rng.standard_normal(pix.shape)
        errors[16].append(fit_board_homography(BOARD.corners_xy(), noisy, np.ones(16, bool), BOARD.corners_xy()[outer]).features - truth)
        errors[4].append(noisy[outer].reshape(8) - truth)
    rms = {n: float(np.sqrt(np.mean(np.square(e)))) for n, e in errors.items()}
    assert rms[4] == pytest.approx(0.5, rel=0.1)
    assert rms[16] < 0.8 * rms[4]


def test_robust_reweighting_rejects_an_outlier_and_reports_it():
    pix, _ = _view(BOARD, np.diag([1.0, -1.0, -1.0]), np.array([0.01, -0.02, 0.45]))
    outer = BOARD.outer_corner_rows()
    bad = pix.copy()
    bad[5] += [9.0, -7.0]
    fit = fit_board_homography(BOARD.corners_xy(), bad, np.ones(16, bool), BOARD.corners_xy()[outer])
    assert fit.valid and not fit.inliers[5] and fit.inliers.sum() == 15
    assert np.abs(fit.features - pix[outer].reshape(8)).max() < 0.05
    plain = fit_board_homography(BOARD.corners_xy(), bad, np.ones(16, bool), BOARD.corners_xy()[outer],
                                 CornerFitSettings(robust=False))
    assert np.abs(plain.features - pix[outer].reshape(8)).max() > 3 * np.abs(fit.features - pix[outer].reshape(8)).max()


def test_validity_needs_enough_well_spread_corners_and_a_small_residual():
    pix, _ = _view(BOARD, np.diag([1.0, -1.0, -1.0]), np.array([0.0, 0.0, 0.4]))
    outer = BOARD.outer_corner_rows()
    one_tag = np.repeat([True, False, False, False], 4)
    fit = fit_board_homography(BOARD.corners_xy(), pix, one_tag, BOARD.corners_xy()[outer])
    assert not fit.valid and "cover" in fit.reason and fit.spread < 0.3
    assert not fit_board_homography(BOARD.corners_xy(), pix, np.arange(16) < 3, BOARD.corners_xy()[outer]).valid
    two_tags = np.repeat([True, False, False, True], 4)  # the diagonal pair spans the board
    assert fit_board_homography(BOARD.corners_xy(), pix, two_tags, BOARD.corners_xy()[outer]).valid
    scrambled = pix + np.random.default_rng(0).normal(0, 3.0, pix.shape)
    fit = fit_board_homography(BOARD.corners_xy(), scrambled, np.ones(16, bool), BOARD.corners_xy()[outer],
                               CornerFitSettings(robust=False))
    assert not fit.valid and "residual" in fit.reason


def test_hull_area_and_homography_application():
    assert hull_area([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5]]) == pytest.approx(1.0)
    assert hull_area([[0, 0], [1, 1], [2, 2]]) == 0.0
    G = np.array([[2.0, 0.1, 3.0], [0.0, 1.5, -1.0], [0.01, 0.02, 1.0]])
    xy = np.array([[0.3, -0.2]])
    q = G @ [0.3, -0.2, 1.0]
    np.testing.assert_allclose(apply_homography(G, xy)[0], q[:2] / q[2])
