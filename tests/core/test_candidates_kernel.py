"""The compiled frame candidates (core/kernels/candidates_kernel) against the numpy code they
replace (FrameCandidates._reference_candidates): the same candidates, bit for bit, on noisy
frames along random camera paths — far from the goal, near it (no candidate), with the
calibration's stepped intrinsics and without — and numpy's products reproduced exactly
(core/kernels/blas_products)."""

import numpy as np
import pytest

from nfvs_drake.core.camera_model import project_points
from nfvs_drake.core.camera_pose import points_in_camera
from nfvs_drake.core.homography_estimator import HomographyEstimator
from nfvs_drake.core.kernels import blas_products, candidates_kernel
from nfvs_drake.core.normal_estimation import NormalEstimator
from nfvs_drake.core.normal_estimator_model import NormalEstimatorSettings
from nfvs_drake.core.rotations import rotation_from_axis_angle
from nfvs_drake.scenarios import get_scenario

FIELDS = ("n", "y", "C", "margin", "C_calibration", "translation_chi2")

needs_exact_products = pytest.mark.skipif(
    not blas_products.products_match_numpy(),
    reason="this machine's BLAS orders numpy's small products otherwise: the compiled candidates are not used here")


def _same(a, b) -> bool:
    if len(a) != len(b):
        return False
    for ca, cb in zip(a, b):
        for f in FIELDS:
            u, v = np.asarray(getattr(ca, f)), np.asarray(getattr(cb, f))
            if u.shape != v.shape or u.tobytes() != v.tobytes():
                return False
    return True


def test_products_equal_numpys_on_random_draws():
    """blas_dot / blas_norm / blas_matvec3 against numpy's @, dot and norm (a fresh seed, not
    the one products_match_numpy checks), or the machine says it does not match."""
    if not blas_products.products_match_numpy():
        pytest.skip("this machine's BLAS orders numpy's small products otherwise (the compiled candidates are off)")
    rng = np.random.default_rng(5)
    for _ in range(3000):
        a, b = rng.standard_normal(3) * 10.0 ** rng.uniform(-4, 4), rng.standard_normal(3)
        B = rng.standard_normal((3, 3)) * 10.0 ** rng.uniform(-4, 4)
        assert float(a @ b) == blas_products.blas_dot(a, b)
        assert float(np.linalg.norm(a)) == blas_products.blas_norm(a)
        assert (B @ a).tobytes() == blas_products.blas_matvec3(B, a).tobytes()


@needs_exact_products
@pytest.mark.parametrize("calibration", [True, False])
def test_compiled_candidates_equal_the_numpy_code(calibration):
    s = get_scenario("task4")
    est = HomographyEstimator(s.goal_features().reshape(4, 2), s.A(), s.n_star_prior)
    settings = NormalEstimatorSettings(pixel_noise_px=0.5) if calibration else NormalEstimatorSettings(
        pixel_noise_px=0.5, focal_uncertainty=0.0, principal_point_uncertainty_px=0.0)
    ne = NormalEstimator(est, s.n_star_prior, settings)
    P_G = points_in_camera(s.X_WG(), s.target_points_world())
    rng = np.random.default_rng(29)
    answered = {"candidates": 0, "empty": 0, "reference": 0}
    for _ in range(400):
        shift = rng.choice([0.002, 0.03, 0.15])  # near the goal (no candidate) to far
        d = rng.normal(size=3)
        R = rotation_from_axis_angle(rng.normal(size=3) * 0.15)
        p = project_points(s.A(), (R @ (P_G - shift * d / np.linalg.norm(d)).T).T).reshape(-1)
        p = p + rng.normal(scale=rng.choice([0.1, 0.5, 2.0]), size=8)
        compiled = ne._compiled_candidates(p)
        if compiled is None:
            answered["reference"] += 1
            continue
        answered["candidates" if compiled else "empty"] += 1
        assert _same(compiled, ne._reference_candidates(p)), p
        assert _same(ne.candidates(p), compiled)
    # Every case is exercised, and the kernel answers nearly every frame.
    assert answered["candidates"] > 150 and answered["empty"] > 50, answered
    assert answered["reference"] < 40, answered


def test_the_kernel_leaves_degenerate_frames_to_the_reference():
    """Coincident or non-finite pixels: the kernel answers NEEDS_REFERENCE (never a guess), and
    candidates() gives the numpy code's answer (no candidate)."""
    s = get_scenario("task4")
    est = HomographyEstimator(s.goal_features().reshape(4, 2), s.A(), s.n_star_prior)
    ne = NormalEstimator(est, s.n_star_prior, NormalEstimatorSettings(pixel_noise_px=0.5))
    for p in (np.full(8, 100.0), np.r_[np.nan, np.ones(7)]):
        status = candidates_kernel.frame_candidates(*ne._kernel_arguments, p)[0]
        assert status not in (candidates_kernel.EMPTY, 0)
        assert ne.candidates(p) == ne._reference_candidates(p) == []
