"""The n* estimator (core/normal_estimation) on synthetic frames with known n* and known pixel
noise: its uncertainty is calibrated, pure rotations change nothing, a wrong prior is
overturned by frames that determine the normal; and in the loop, noise near the goal makes no
re-plans (systems/branch_tracking)."""

import numpy as np
import pytest

from nfvs_drake.core.camera_model import project_points
from nfvs_drake.core.camera_pose import points_in_camera
from nfvs_drake.core.homography_estimator import HomographyEstimator
from nfvs_drake.core.normal_estimation import NormalEstimator
from nfvs_drake.core.normal_estimator_model import (
    CHI2_2_P95,
    FRAMES,
    TRACKS,
    USE,
    NormalEstimatorSettings,
    inverse2,
    track_info,
)
from nfvs_drake.core.rotations import angle_deg, rotation_from_axis_angle
from nfvs_drake.runs import run
from nfvs_drake.scenarios import apply_overlay, get_scenario

TILTED = "{target: {pose: {rotation: !Rpy {deg: [29.1937165357866, 19.30613671421965, 0.0]}}}}"


def _setup(overlay=None, **settings):
    s = get_scenario("task4") if overlay is None else apply_overlay(get_scenario("task4"), overlay)
    est = HomographyEstimator(s.goal_features().reshape(4, 2), s.A(), s.n_star_prior)
    # The calibration is exact here: the noise alone must explain the scatter.
    ne = NormalEstimator(est, s.n_star_prior, NormalEstimatorSettings(
        focal_uncertainty=0.0, principal_point_uncertainty_px=0.0, **settings))
    return s, ne, points_in_camera(s.X_WG(), s.target_points_world())


def _path(rng, frames, shift_m, turn_rad=0.05):
    """A smooth camera path in the goal frame: translations blending two random directions of
    length ``shift_m`` (m), a rotation decaying from a random one of ``turn_rad`` (rad)."""
    d0, d1, w = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3) * turn_rad
    d0, d1 = d0 / np.linalg.norm(d0), d1 / np.linalg.norm(d1)
    for k in range(frames):
        a = k / (frames - 1)
        d = (1 - a) * d0 + a * d1
        yield rotation_from_axis_angle(w * (1 - a)), shift_m * d / np.linalg.norm(d)


def _frame(s, P_G, R, t, rng, sigma):
    return project_points(s.A(), (R @ (P_G - t).T).T).reshape(-1) + rng.normal(scale=sigma, size=8)


@pytest.mark.parametrize("sigma", [0.05, 0.2])
def test_the_uncertainty_is_calibrated(sigma):
    """The true n* lies inside the estimate's 95 % region in about 95 % of trials (measured:
    0.96 at 0.05 px and 0.945 at 0.2 px over 200 trials; 0.90–0.93 at 0.5–1 px, where the
    decomposition's nonlinearity makes the linearised covariance slightly optimistic)."""
    rng = np.random.default_rng(11)
    hits, trials = 0, 120
    for _ in range(trials):
        s, ne, P_G = _setup(pixel_noise_px=sigma)
        x = ne.initial_state()
        for k, (R, t) in enumerate(_path(rng, 20, 0.05)):
            x = ne.step(x, _frame(s, P_G, R, t, rng, sigma), k / 30).state
        n, P, _ = ne.estimate(x)
        nu = ne.to_y(s.n_star_true()) - ne.to_y(n)
        hits += float(nu @ inverse2(P) @ nu) <= CHI2_2_P95
    assert 0.89 <= hits / trials <= 0.99, hits / trials


def test_pure_rotation_frames_change_nothing():
    """A frame without translation determines no normal: the tracks, the evidence and the
    estimate stay as the prior left them."""
    rng = np.random.default_rng(3)
    s, ne, P_G = _setup(pixel_noise_px=0.5)
    x0 = ne.initial_state()
    x = x0
    for k in range(30):
        R = rotation_from_axis_angle(np.array([0.1, -0.2, 0.9]) * 0.03 * k)
        x = ne.step(x, _frame(s, P_G, R, np.zeros(3), rng, 0.5), k / 30).state
    assert x[FRAMES] == 0
    for k in (0, 1):
        np.testing.assert_array_equal(x[TRACKS[k]], x0[TRACKS[k]])
    assert angle_deg(ne.estimate(x)[0], s.n_star_prior) == 0.0


def test_a_wrong_prior_is_overturned():
    """The board is tilted 35° from the prior (the prior's 95 % cone is 30°): frames that
    translate the camera move the estimate in use to the true normal, within its own cone,
    while the prior falls far outside it."""
    rng = np.random.default_rng(5)
    sigma = 0.2
    s, ne, P_G = _setup(TILTED, pixel_noise_px=sigma)
    assert angle_deg(s.n_star_true(), s.n_star_prior) > 30.0
    x = ne.initial_state()
    for k, (R, t) in enumerate(_path(rng, 15, 0.04)):
        x = ne.step(x, _frame(s, P_G, R, t, rng, sigma), k / 30).state
    n, P, cone = ne.estimate(x)
    assert angle_deg(n, s.n_star_true()) <= cone < 5.0
    L, eta = track_info(x, int(x[USE]))
    nu = ne.to_y(s.n_star_prior) - ne.to_y(n)
    assert float(nu @ L @ nu) > 100 * CHI2_2_P95  # the prior is rejected by the frames


def test_noise_near_the_goal_makes_no_re_plans():
    """The lab camera with 0.5 px of noise from a 20° start (the cell where the per-frame rule
    re-planned tens of times): no re-plan at all, and the true error ends below IBVS's
    measured 0.14–0.18 px."""
    s = get_scenario("lab_board")
    s.initial_camera_in_goal.rotation.value.deg = [12.0, -10.0, 12.0]
    s.camera.pixel_noise_px, s.camera.noise_seed = 0.5, 7
    s.duration_s = 12.0
    r = run(s, progress=False)
    assert r.status == "converged", (r.status, r.message)
    assert r.metrics["branch_switches"] == []
    assert r.metrics["final_feature_error_px"] < 0.3


@pytest.mark.parametrize(("field", "value"), [("prior_cone_deg", -5.0), ("evidence_threshold", 0.0),
                                              ("min_replan_frames", -1), ("pixel_noise_px", -0.1)])
def test_a_bad_estimator_setting_is_refused_naming_the_field(field, value):
    from nfvs_drake.scenarios import validate
    from nfvs_drake.scenarios.schema import ScenarioError

    s = get_scenario("lab_board")
    setattr(s.normal_estimator, field, value)
    with pytest.raises(ScenarioError, match=f"normal_estimator.{field}"):
        validate(s)


def test_cone_above_answers_as_the_cone_does():
    """The closed-form cone test (FrameCandidates.cone_above) against cone_deg's eigenvalues
    of the 3 × 3 covariance: the same answer for bounds at, just above and just below the
    cone, and for far ones, over covariances from 1e-8 to 10 and priors off the axis."""
    s = get_scenario("task4")
    est = HomographyEstimator(s.goal_features().reshape(4, 2), s.A(), s.n_star_prior)
    rng = np.random.default_rng(8)
    for prior in ([0.0, 0.0, 1.0], [0.3, -0.4, 0.8]):
        ne = NormalEstimator(est, np.array(prior), NormalEstimatorSettings())
        for _ in range(3000):
            y = rng.normal(size=2) * rng.choice([0.01, 0.3, 2.0])
            g = rng.normal(size=(2, 8)) * 10.0 ** rng.uniform(-4, 0.5)
            P = g @ g.T
            cone = ne.cone_deg(y, P)
            for bound in (cone, cone * (1 + 1e-9), cone * (1 - 1e-9), cone * 1.01, cone * 0.99, 45.0):
                assert ne.cone_above(y, P, bound) == (cone > bound)
