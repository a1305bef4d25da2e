"""The sampled ideal camera's measurement chain (FrameMeasurement): bit-identical to the noise
of earlier versions for 4 points, the board's fit exact without noise and better with it,
dropped tags, and the lens with and without undistortion."""

import numpy as np
import pytest

from nfvs_drake.core.kernels import board_view_kernel, lapack_calls
from nfvs_drake.core.lens_distortion import full_coefficients
from nfvs_drake.core.tag_board import TagBoardLayout
from nfvs_drake.scenarios import get_scenario
from nfvs_drake.vision.frame_measurement import FrameMeasurement

S = get_scenario("task4")
A = S.A()
BOARD = TagBoardLayout.make(2, 2, 0.0352, 0.0096)
LENS = full_coefficients("plumb_bob", [-0.25, 0.1, 0.001, -0.001, 0.0])
NO_LENS = full_coefficients("none", [])


def _board_features():
    s = get_scenario("task4")
    s.target.points = BOARD.outer_corners().tolist()
    return s.initial_features()


def test_four_points_without_a_lens_are_the_earlier_noise_draws():
    m = FrameMeasurement(A, A, NO_LENS, sigma_px=0.5, seed=11)
    u = S.initial_features()
    for k in (0, 1, 7):
        expected = u + 0.5 * np.random.default_rng([11, k]).standard_normal(8)
        value, valid = m(u, k)
        assert valid and np.array_equal(value, expected)


def test_the_board_chain_is_exact_without_noise_and_averages_noise():
    u = _board_features()
    exact = FrameMeasurement(A, A, NO_LENS, board=BOARD)
    assert np.abs(exact(u, 3)[0] - u).max() < 1e-9
    noisy4 = FrameMeasurement(A, A, NO_LENS, sigma_px=0.5, seed=2)
    noisy16 = FrameMeasurement(A, A, NO_LENS, sigma_px=0.5, seed=2, board=BOARD)
    e4 = np.array([noisy4(u, k)[0] - u for k in range(400)])
    e16 = np.array([noisy16(u, k)[0] - u for k in range(400)])
    assert np.sqrt(np.mean(e16 ** 2)) < 0.8 * np.sqrt(np.mean(e4 ** 2))


def test_dropped_tags_are_predicted_and_a_lost_board_is_invalid():
    u = _board_features()
    m = FrameMeasurement(A, A, NO_LENS, board=BOARD, tag_dropout=0.5, seed=5)
    results = [m(u, k) for k in range(1, 200)]
    valid = [v for _, v in results]
    assert 0 < sum(valid) < len(valid)  # some frames lose too many tags
    for value, ok in results:
        if ok:  # predicted outer corners, also of a missing tag
            assert np.abs(value - u).max() < 1e-8
    assert m(u, 0)[1]  # frame 0 drops nothing


def test_the_lens_round_trips_and_not_undistorting_is_biased():
    u = S.initial_features()
    with_undistortion = FrameMeasurement(A, A, LENS)
    without = FrameMeasurement(A, A, LENS, undistort=False)
    assert np.abs(with_undistortion(u, 0)[0] - u).max() < 1e-6
    assert np.abs(without(u, 0)[0] - u).max() > 0.3  # k1 = −0.25 on the paper camera's narrow view: ~0.5 px


def test_the_board_s_corners_come_from_the_plain_dlt_bit_for_bit():
    """corner_pixels holds the outer corners' normalisation and the corners' homogeneous
    coordinates across frames: the same numbers as the DLT and apply_homography computed whole."""
    from nfvs_drake.core.corner_homography import apply_homography, weighted_dlt
    layout = TagBoardLayout.make(3, 4, 0.03, 0.01)
    fm = FrameMeasurement(np.eye(3) * [1267.5, 1267.5, 1.0], np.eye(3) * [1267.5, 1267.5, 1.0], np.zeros(8),
                          board=layout)
    rng = np.random.default_rng(4)
    for _ in range(100):
        f = np.array([130.0, 380.0, 390.0, 367.0, 400.0, 127.0, 143.0, 114.0]) + rng.normal(0, 20, 8)
        whole = apply_homography(weighted_dlt(fm.outer_xy, f.reshape(4, 2), np.ones(4)), fm.corners_xy)
        np.testing.assert_array_equal(fm.corner_pixels(f), whole)


def test_any_board_frame_can_be_refused_and_the_station_holds_it():
    """A board's frame can be invalid without dropped tags: under heavy noise the N-point fit
    refuses it (residual, spread). So every board measurement says it can fail, and the
    free-flying station's ``camera.features_valid`` is the hold's (the servo's TwistHold then
    stops the camera on a refused frame, as the fused loops do), not a constant."""
    from pydrake.systems.primitives import ConstantVectorSource

    from nfvs_drake.builders import build_free_flying_station, ports
    from nfvs_drake.scenarios import apply_overlay

    assert FrameMeasurement(A, A, NO_LENS, board=BOARD).can_fail()
    assert not FrameMeasurement(A, A, NO_LENS, sigma_px=1.0, seed=1).can_fail()  # 4 points: always valid
    noisy = FrameMeasurement(A, A, NO_LENS, sigma_px=25.0, seed=3, board=BOARD)
    assert not all(noisy(_board_features(), k)[1] for k in range(40))  # refused without any dropout
    s = apply_overlay(get_scenario("task4"), "{target: {kind: apriltag_board}, camera: {sampled: true,"
                                             " pixel_noise_px: 1.0}}")
    station = build_free_flying_station(s)
    valid_source = station.diagram.GetOutputPort(ports.FEATURES_VALID)
    feeding = [sys for sys in station.diagram.GetSystems() if isinstance(sys, ConstantVectorSource)]
    assert not any(sys.get_name() == "features_valid" for sys in feeding) and valid_source.size() == 1


def test_the_compiled_corner_pixels_are_the_references_bit_for_bit_and_the_true_projection():
    if lapack_calls.addresses() is None:
        pytest.skip("numpy's OpenBLAS not found in this process: the reference serves corner_pixels")
    m = FrameMeasurement(A, A, NO_LENS, board=BOARD)
    assert m._board_view is not None  # the compiled path serves this process
    rng = np.random.default_rng(12)
    corners = BOARD.corners_xy()
    for _ in range(500):
        # a board seen from a random pose: the projection of its corners is the truth
        th = rng.normal(0.0, 0.5, 3)
        K = np.array([[0.0, -th[2], th[1]], [th[2], 0.0, -th[0]], [-th[1], th[0], 0.0]])
        R = np.eye(3) + np.sin(np.linalg.norm(th)) / np.linalg.norm(th) * K + (1 - np.cos(np.linalg.norm(th))) \
            / np.linalg.norm(th) ** 2 * K @ K
        t = np.array([rng.normal(0, 0.05), rng.normal(0, 0.05), rng.uniform(0.2, 1.0)])
        P = corners @ R[:, :2].T + t
        truth = (P @ A.T)[:, :2] / (P @ A.T)[:, 2:3]
        u = truth[BOARD.outer_corner_rows()].reshape(8)
        status, pixels = board_view_kernel.corner_pixels(*m._board_view, u)
        assert status == 0 and np.array_equal(pixels, m._corner_pixels_reference(u))
        np.testing.assert_allclose(pixels, truth, atol=1e-7)
    assert np.array_equal(m.corner_pixels(u), m._corner_pixels_reference(u))
