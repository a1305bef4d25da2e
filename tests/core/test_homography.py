import numpy as np
import pytest

from helpers import PlanarTarget, random_rotation, random_views
from nfvs_drake.core.camera_model import normalized_coordinates
from nfvs_drake.core.homography import decompose_euclidean_homography, estimate_projective_homography
from nfvs_drake.core.homography_estimator import homography_from_pixels
from nfvs_drake.core.rotations import axis_angle_from_rotation


def _random_views(A, n, seed):
    return random_views(A, n, seed)


def test_decomposition_against_ground_truth_on_500_random_poses(A):
    worst = np.zeros(5)
    for tgt, R, x_f, P, p in _random_views(A, 500, seed=11):
        est = homography_from_pixels(p, tgt.goal_pixels, A, tgt.n_star)
        rot_err = np.linalg.norm(axis_angle_from_rotation(est.R @ R.T))
        alpha_err = np.max(np.abs(est.alphas / (tgt.points_goal[:, 2] / P[:, 2]) - 1.0))
        t_err = np.linalg.norm(est.t - x_f / tgt.d_star)
        n_err = np.linalg.norm(est.n_star - tgt.n_star)
        d = (R @ tgt.n_star) @ P[0]  # distance of the current camera to the plane
        gamma_err = abs(est.gamma - d / tgt.d_star)
        worst = np.maximum(worst, [rot_err, alpha_err, t_err, n_err, gamma_err])
    assert worst[0] < 1e-6, f"rotation error {worst[0]:.2e} rad"
    assert worst[1] < 1e-6, f"depth-ratio relative error {worst[1]:.2e}"
    assert worst[2] < 1e-6 and worst[3] < 1e-6 and worst[4] < 1e-6, worst


def test_prior_picks_the_true_one_of_the_two_valid_solutions(A):
    """Both valid solutions reproduce H; a prior 15° off the true n* selects the true one
    whenever the two candidate normals are more than 30° apart."""
    from nfvs_drake.core.rotations import rotation_from_axis_angle

    rng = np.random.default_rng(5)
    two = checked = 0
    for tgt, R, _x_f, _P, p in _random_views(A, 200, seed=12):
        est = homography_from_pixels(p, tgt.goal_pixels, A, tgt.n_star)
        if len(est.solutions) != 2:
            continue
        two += 1
        n_a, n_b = (s.n_star for s in est.solutions)
        if np.degrees(np.arccos(np.clip(n_a @ n_b, -1, 1))) <= 30.0:
            continue
        axis = np.cross(tgt.n_star, rng.normal(size=3))
        prior = rotation_from_axis_angle(axis / np.linalg.norm(axis) * np.radians(15)) @ tgt.n_star
        est2 = homography_from_pixels(p, tgt.goal_pixels, A, prior)
        np.testing.assert_allclose(est2.R, R, atol=1e-6)
        checked += 1
    assert two > 100 and checked > 50  # the ambiguity is real and the test exercised it


def test_against_opencv_peer_oracle(A):
    cv2 = pytest.importorskip("cv2")
    for tgt, _R, _x_f, _P, p in _random_views(A, 60, seed=13):
        G = estimate_projective_homography(tgt.goal_pixels, p)
        G_cv, _ = cv2.findHomography(tgt.goal_pixels, p, 0)
        np.testing.assert_allclose(G / G[2, 2], G_cv / G_cv[2, 2], rtol=1e-4, atol=1e-7)
        # decompose the same G with OpenCV (its findHomography is only ~1e-6 accurate)
        ok, Rs, ts, ns = cv2.decomposeHomographyMat(G / G[2, 2], A)
        est = homography_from_pixels(p, tgt.goal_pixels, A, tgt.n_star)
        # our (R, x_f/d*, n*) is one of OpenCV's solutions
        match = [np.allclose(Rc, est.R, atol=1e-6) and np.allclose(tc.ravel(), est.t, atol=1e-6)
                 and np.allclose(nc.ravel(), est.n_star, atol=1e-6) for Rc, tc, nc in zip(Rs, ts, ns)]
        assert any(match)
        # every physically valid solution of ours is an OpenCV solution too
        for sol in est.solutions:
            assert any(np.allclose(Rc, sol.R, atol=1e-6) and np.allclose(nc.ravel(), sol.n_star, atol=1e-6)
                       for Rc, nc in zip(Rs, ns))


def test_pure_rotation_uses_the_prior_normal(A):
    rng = np.random.default_rng(6)
    tgt = PlanarTarget(rng, A)
    R = random_rotation(rng, 0.1)
    _, p = tgt.view(R, np.zeros(3))
    est = homography_from_pixels(p, tgt.goal_pixels, A, [0.0, 0.0, 1.0])
    np.testing.assert_allclose(est.R, R, atol=1e-9)
    np.testing.assert_allclose(est.t, 0.0, atol=1e-9)
    np.testing.assert_allclose(est.gamma, 1.0, atol=1e-9)


@pytest.mark.parametrize("bad, match", [
    (lambda p: p[:3], "at least 4"),
    (lambda p: np.where(np.arange(8).reshape(4, 2) == 5, np.nan, p), "NaN"),
    (lambda p: np.array([[100, 100], [200, 200], [300, 300], [150, 400.0]]), "collinear"),
])
def test_degenerate_input_raises_value_error(A, bad, match):
    rng = np.random.default_rng(9)
    tgt = PlanarTarget(rng, A)
    _, p = tgt.view(np.eye(3), np.array([0.01, 0.0, 0.05]))
    with pytest.raises(ValueError, match=match):
        homography_from_pixels(bad(p), tgt.goal_pixels, A, tgt.n_star)


def test_point_behind_the_camera_raises(A):
    """A target point behind the camera (z < 0) still projects, through the centre; the
    depth-ratio signs of the exact homography then disagree."""
    from nfvs_drake.core.rotations import rotation_from_axis_angle

    rng = np.random.default_rng(10)
    tgt = PlanarTarget(rng, A, tilt=0.0)
    found = 0
    for _ in range(50):
        R = rotation_from_axis_angle(rng.normal(size=3) * 0.2 + [0.0, 1.3, 0.0])  # looking along the plane
        x_f = rng.normal(size=3) * 0.02
        P = tgt.points_goal @ R.T + x_f
        z = np.sort(P[:, 2])
        P[:, 2] -= 0.5 * (z[0] + z[1])  # shift so that exactly the nearest point is behind the camera
        x_f[2] -= 0.5 * (z[0] + z[1])
        if np.min(np.abs(P[:, 2])) < 0.005:
            continue
        assert np.sum(P[:, 2] < 0) == 1
        p = ((P / P[:, 2:3]) @ A.T)[:, :2]
        with pytest.raises(ValueError, match="in front|behind"):
            homography_from_pixels(p, tgt.goal_pixels, A, tgt.n_star)
        found += 1
    assert found > 10


def test_decompose_keeps_only_physical_solutions(A):
    for tgt, _R, _x_f, _P, p in _random_views(A, 50, seed=15):
        est = homography_from_pixels(p, tgt.goal_pixels, A, tgt.n_star)
        ms = normalized_coordinates(A, tgt.goal_pixels)
        m = normalized_coordinates(A, p)
        for sol in decompose_euclidean_homography(est.H, ms, m):
            assert np.all(ms @ sol.n_star > 0) and np.all(m @ (sol.R @ sol.n_star) > 0)
            np.testing.assert_allclose(sol.R + np.outer(sol.t, sol.n_star), est.H, atol=1e-9)



@pytest.mark.parametrize("kernels", ["compiled", "numpy"])
def test_noisy_pixels_near_the_goal_with_no_valid_branch_are_taken_as_a_rotation(kernels, monkeypatch):
    """Found by the noisy rotation-sweep campaign (σ = 0.5 px, focal lengths 5 % long): 13 of
    300 NF runs ended in "no physically valid solution" near the goal. One such image (frame
    at t = 6.3 s of sample 89): σ1² − σ3² = 1.4e-2, ‖x_f/d*‖ ≈ 0.7 %, both branches' normals
    ⟂ the optical axis and failing the visibility tests. Below ‖t‖ ≈ 2 % (gap 4e-2) the
    normal is noise (the controller's BRANCH_MIN_TRANSLATION), so the estimate is the
    rotation nearest to H, within the noise of the identity (the camera is at the goal)."""
    from nfvs_drake.core.homography_estimator import HomographyEstimator

    if kernels == "numpy":
        monkeypatch.setenv("NFVS_DRAKE_KERNELS", "numpy")
    goal = [130.25, 379.75, 390.0875, 367.075, 399.59375, 126.25, 142.925, 113.575]
    A_est = np.array([[1330.875, 0.0, 257.0], [0.0, 1330.875, 253.0], [0.0, 0.0, 1.0]])
    pixels = [129.251806345104, 380.190399556554, 389.77949317640645, 366.52794682185544, 399.68254569929513,
              126.11367889962523, 142.36385742840065, 114.40674430134851]
    e = HomographyEstimator(np.reshape(goal, (4, 2)), A_est, [0.0, 0.0, 1.0]).estimate(pixels)
    assert len(e.solutions) == 1 and np.isnan(e.solutions[0].n_star).all()
    np.testing.assert_array_equal(e.t, 0.0)
    assert np.degrees(np.arccos(np.clip((np.trace(e.R) - 1) / 2, -1, 1))) < 2.0
    np.testing.assert_allclose(e.R @ e.R.T, np.eye(3), atol=1e-12)
