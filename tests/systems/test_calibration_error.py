"""A slightly wrong calibration must not end a run in error: an aspect-ratio error makes
H = A_est⁻¹ A R A⁻¹ A_est non-rigid (no physically valid branch at a pure rotation, lateral
fictitious normals after it). The estimator answers such images as rotations and ignores
implausible normals; the paper's optical-axis turns converge with u/v focal errors to 3 %."""

import numpy as np
import pytest

from nfvs_drake.core.homography_estimator import PLAUSIBLE_NORMAL_DEG, HomographyEstimator
from nfvs_drake.core.rotations import rotation_from_axis_angle
from nfvs_drake.runs import RunStatus, run
from nfvs_drake.scenarios import get_scenario

ERRORS = [(0.01, -0.01), (0.03, -0.03), (-0.03, 0.03), (0.03, 0.0), (0.0, -0.03), (-0.03, -0.01)]


def _estimator(error):
    s = get_scenario("task1")
    s.calibration.focal_length_error = list(error)
    return s, HomographyEstimator(s.goal_features().reshape(4, 2), s.A_estimated(), s.n_star_prior)


@pytest.mark.parametrize("error", ERRORS)
def test_a_pure_rotation_seen_with_a_wrong_aspect_ratio_is_a_rotation(error):
    s, est = _estimator(error)
    for angle in (0.3, 1.2, np.pi / 2, 2.8):  # about the optical axis: H = D R D⁻¹, not Euclidean
        s.initial_camera_in_goal.rotation.value.deg = [0.0, 0.0, float(np.degrees(angle))]
        e = est.estimate(s.initial_features())
        assert np.linalg.norm(e.t) < 1e-12 or min(float(x.n_star @ [0, 0, 1]) for x in e.solutions) >= np.cos(
            np.radians(PLAUSIBLE_NORMAL_DEG)) - 1e-12
        R_true = rotation_from_axis_angle(np.array([0.0, 0.0, 1.0]) * -angle)
        assert np.degrees(np.arccos(np.clip((np.trace(e.R.T @ R_true) - 1) / 2, -1, 1))) < 2.0


RUNS = [("task1", e) for e in ERRORS] + [("rot160", (0.03, -0.03)), ("rot160", (-0.03, 0.03))]


@pytest.mark.parametrize(("name", "error"), RUNS, ids=[f"{n}[{u:+.2f},{v:+.2f}]" for n, (u, v) in RUNS])
def test_optical_axis_turns_converge_with_independent_focal_errors(name, error):
    s = get_scenario(name)
    s.calibration.focal_length_error = list(error)
    r = run(s, progress=False)
    assert r.status == RunStatus.CONVERGED, (r.status, r.message)
    assert r.metrics["final_feature_error_px"] < 1.0
