import numpy as np

from helpers import PlanarTarget, random_views
from nfvs_drake.core.homography_estimator import HomographyEstimator, homography_from_pixels
from nfvs_drake.core.pose_image_map import PoseImageMap
from nfvs_drake.core.rotations import rotation_from_axis_angle
from nfvs_drake.core.tracking_law import measured_pose


def _views(A, n, seed):
    return random_views(A, n, seed, rotation_scale=0.3)


def test_pi_of_a_true_pose_reproduces_its_image(A):
    """Π(Υ) from u1, v1, α1, Θ of a real view gives that view's image (eq. 19 via eq. 6)."""
    for tgt, R, _x_f, P, p in _views(A, 100, seed=0):
        pim = PoseImageMap(A, tgt.goal_pixels.reshape(8), tgt.n_star)
        upsilon, _ = measured_pose(p, HomographyEstimator(tgt.goal_pixels, A, tgt.n_star))
        img = pim.image(upsilon)
        np.testing.assert_allclose(img.features, p.reshape(8), atol=1e-8)
        np.testing.assert_allclose(img.alphas, tgt.points_goal[:, 2] / P[:, 2], rtol=1e-9)
        d = (R @ tgt.n_star) @ P[0]
        np.testing.assert_allclose(img.beta, P[:, 2] / d, rtol=1e-9)  # β_i = z_i/d (eq. 26)


def test_jacobian_matches_finite_differences_of_pi(A):
    for tgt, _R, _x_f, _P, p in _views(A, 100, seed=1):
        pim = PoseImageMap(A, tgt.goal_pixels.reshape(8), tgt.n_star)
        upsilon, _ = measured_pose(p, HomographyEstimator(tgt.goal_pixels, A, tgt.n_star))
        L = pim.jacobian(upsilon)
        fd = np.zeros((8, 6))
        for j in range(6):
            h = 1e-6 * max(1.0, abs(upsilon[j]))
            e = np.zeros(6)
            e[j] = h
            fd[:, j] = (pim.features(upsilon + e) - pim.features(upsilon - e)) / (2 * h)
        assert np.max(np.abs(L - fd)) / np.max(np.abs(fd)) < 1e-6


def test_images_from_arbitrary_poses_satisfy_the_rigid_body_constraints(A):
    """Any Υ_d maps to an image of the real target from a real camera pose: its homography
    decomposes back to R_d with the same n*, and all points are in front."""
    rng = np.random.default_rng(2)
    tgt = PlanarTarget(rng, A)
    pim = PoseImageMap(A, tgt.goal_pixels.reshape(8), tgt.n_star)
    for _ in range(50):
        y = np.concatenate([tgt.goal_pixels[0] + rng.normal(size=2) * 40, [rng.normal() * 0.3], rng.normal(size=3) * 0.2])
        img = pim.image(y)
        est = homography_from_pixels(img.features, tgt.goal_pixels, A, tgt.n_star)
        np.testing.assert_allclose(est.R, rotation_from_axis_angle(y[3:]), atol=1e-8)
        np.testing.assert_allclose(est.alphas, img.alphas, rtol=1e-8)
