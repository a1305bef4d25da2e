"""Lens distortion: the forward model against OpenCV's projectPoints, the undistortion round
trip (≤ 1e-6 px), the remap warp, and bad coefficients."""

import cv2
import numpy as np
import pytest

from nfvs_drake.core.lens_distortion import distort_pixels, full_coefficients
from nfvs_drake.vision.undistortion import DistortionWarp, undistort_pixels

A = np.array([[615.0, 0.0, 320.5], [0.0, 611.0, 240.5], [0.0, 0.0, 1.0]])
LENSES = {"plumb_bob": [-0.28, 0.09, 0.0012, -0.0008, -0.012],
          "rational_polynomial": [0.42, -0.08, 0.0009, 0.0004, 0.01, 0.71, -0.02, 0.03]}


@pytest.mark.parametrize("model", sorted(LENSES))
def test_forward_model_matches_opencv_projectpoints(model):
    d = full_coefficients(model, LENSES[model])
    rng = np.random.default_rng(1)
    P = np.column_stack([rng.uniform(-0.3, 0.3, (200, 2)), rng.uniform(0.5, 1.5, 200)])
    ideal = (P @ A.T)[:, :2] / P[:, 2:3]
    cv, _ = cv2.projectPoints(P, np.zeros(3), np.zeros(3), A, d)
    # OpenCV projects with pixel centres at integers: the same formula, so the same numbers
    np.testing.assert_allclose(distort_pixels(A, d, ideal), cv.reshape(-1, 2), atol=1e-9)


@pytest.mark.parametrize("model", sorted(LENSES))
def test_undistortion_round_trips_to_a_micro_pixel_over_the_whole_image(model):
    d = full_coefficients(model, LENSES[model])
    u, v = np.meshgrid(np.linspace(0, 640, 41), np.linspace(0, 480, 31))
    ideal = np.column_stack([u.ravel(), v.ravel()])
    back = undistort_pixels(A, d, distort_pixels(A, d, ideal))
    assert np.abs(back - ideal).max() <= 1e-6
    assert np.isnan(undistort_pixels(A, d, [[np.nan, 1.0], [100.0, 100.0]])[0]).all()


def test_no_lens_is_the_identity_and_bad_coefficients_name_the_problem():
    d = full_coefficients("none", [])
    p = np.array([[10.0, 20.0], [300.0, 100.0]])
    np.testing.assert_array_equal(distort_pixels(A, d, p), p)
    np.testing.assert_array_equal(undistort_pixels(A, d, p), p)
    with pytest.raises(ValueError, match="takes 4 or 5 coefficients, got 3"):
        full_coefficients("plumb_bob", [0.1, 0.2, 0.3])
    with pytest.raises(ValueError, match="finite"):
        full_coefficients("plumb_bob", [0.1, np.nan, 0, 0])
    with pytest.raises(ValueError, match="must be one of"):
        full_coefficients("fisheye", [0.1] * 4)


def test_the_warp_moves_a_rendered_point_to_its_distorted_pixel():
    d = full_coefficients("plumb_bob", LENSES["plumb_bob"])
    warp = DistortionWarp(A, d, 640, 480)
    assert warp.max_fold_px < 1e-6
    img = np.full((480, 640, 3), 255, np.uint8)
    ideal = np.array([[120.5, 90.5], [500.5, 400.5], [320.5, 240.5]])  # pixel centres
    for u, v in ideal:  # a 5×5 black square centred on the point: pixels u − 2.5 … u + 2.5
        img[int(v - 2.5):int(v + 2.5), int(u - 2.5):int(u + 2.5)] = 0
    out = warp(img)[:, :, 0].astype(float)
    for q in distort_pixels(A, d, ideal):  # the dark blob's centroid (pixel index + 0.5) is the distorted point
        r0, c0 = int(q[1]) - 8, int(q[0]) - 8
        w = 255.0 - out[r0:r0 + 17, c0:c0 + 17]
        rows, cols = np.mgrid[r0:r0 + 17, c0:c0 + 17]
        centroid = np.array([(w * (cols + 0.5)).sum(), (w * (rows + 0.5)).sum()]) / w.sum()
        assert np.abs(centroid - q).max() < 0.15
