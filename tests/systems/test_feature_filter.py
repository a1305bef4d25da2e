"""The Kalman feature filter: its motion model against finite differences of the true
projection, its depths against ground truth, and its noise reduction without lag."""

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw

from nfvs_drake.core.camera_model import project_points
from nfvs_drake.core.camera_pose import points_in_camera
from nfvs_drake.core.kernels import lapack_calls
from nfvs_drake.scenarios import get_scenario
from nfvs_drake.systems import FeatureKalmanFilter
from nfvs_drake.systems.feature_filter import plane_depths

S = get_scenario("task4")
A = S.A()
TARGET = np.asarray(S.target.points)


def _features(X_WC):
    return project_points(A, points_in_camera(X_WC, S.target_points_world())).reshape(8)


def _moved(X_WC, twist, dt):
    """The camera pose after moving with the body twist (v_c, ω_c) for dt (camera frame)."""
    return X_WC.multiply(RigidTransform(RollPitchYaw(np.asarray(twist[3:]) * dt).ToRotationMatrix(), np.asarray(twist[:3]) * dt))


def test_the_motion_model_is_the_derivative_of_the_projection():
    f = FeatureKalmanFilter(A, TARGET, 30.0, 1.0, 0.5)
    rng = np.random.default_rng(0)
    for _ in range(10):
        X = S.X_WC_initial().multiply(RigidTransform(RollPitchYaw(rng.uniform(-0.1, 0.1, 3)), rng.uniform(-0.03, 0.03, 3)))
        twist = rng.uniform(-0.2, 0.2, 6)
        h = 1e-6
        fd = (_features(_moved(X, twist, h)) - _features(_moved(X, twist, -h))) / (2 * h)
        np.testing.assert_allclose(f.feature_rate(_features(X), twist), fd, rtol=1e-5, atol=1e-4)
        np.testing.assert_allclose(plane_depths(A, TARGET[:, :2], _features(X)), points_in_camera(X, S.target_points_world())[:, 2],
                                   rtol=1e-9)


def test_the_compiled_feature_rate_is_the_references_bit_for_bit():
    f = FeatureKalmanFilter(A, TARGET, 30.0, 1.0, 0.5)
    if lapack_calls.addresses() is None:
        pytest.skip("numpy's OpenBLAS not found in this process: the reference serves feature_rate")
    assert f._compiled is not None  # the compiled path serves this process
    rng = np.random.default_rng(1)
    for _ in range(300):
        X = S.X_WC_initial().multiply(RigidTransform(RollPitchYaw(rng.uniform(-0.3, 0.3, 3)), rng.uniform(-0.1, 0.1, 3)))
        p, twist = _features(X) + rng.normal(0.0, 0.5, 8), rng.uniform(-0.3, 0.3, 6)
        assert np.array_equal(f.feature_rate(p, twist), f._feature_rate_reference(p, twist))


def test_the_filter_reduces_noise_and_follows_a_moving_camera_without_lag():
    f = FeatureKalmanFilter(A, TARGET, 30.0, 1.0, 0.5)
    rng = np.random.default_rng(1)
    X, twist = S.X_WG(), np.array([0.01, -0.008, 0.004, 0.02, -0.015, 0.05])
    est, var = _features(X), 0.25
    errors_raw, errors_filtered = [], []
    for k in range(300):
        X = _moved(X, twist, 1 / 30)
        z = _features(X) + 0.5 * rng.standard_normal(8)
        est, var = f.step(est, var, twist, twist, z, True)
        if k > 60:
            errors_raw.append(z - _features(X))
            errors_filtered.append(est - _features(X))
    raw, filtered = np.std(errors_raw), np.std(errors_filtered)
    bias = np.abs(np.mean(errors_filtered, axis=0)).max()
    assert raw == pytest.approx(0.5, rel=0.1)
    assert filtered < 0.45 * raw  # the steady gain K ≈ 0.31: std × √(K / (2 − K)) ≈ 0.43
    assert bias < 0.05  # the twist-driven prediction: no lag behind the moving features
    est2, var2 = f.step(est, var, twist, twist, np.full(8, np.nan), False)  # an invalid frame: predict only
    assert np.all(np.isfinite(est2)) and var2 > var


def test_in_the_loop_the_filter_lowers_the_noisy_steady_state_jitter():
    """A noisy board run (σ = 0.5 px per corner, 5 % focal error) with and without the filter:
    over the last 3 s the filter cuts the noise-driven commanded twist (RMS) by more than 40 %
    and does not raise the true error (whose floor is the focal error's bias: without re-plans
    from noise — the n* estimator — the unfiltered run's error is already small)."""
    from nfvs_drake.runs import run
    from nfvs_drake.scenarios import apply_overlay

    tails, jitter = {}, {}
    for kind in ("none", "kalman"):
        s = apply_overlay(get_scenario("task4"), "{gains: {k2: 4.0e-05}, speed_limits: {planner_v_max_mps: 0.15, "
                          "planner_omega_max_radps: 0.4, z1_star_max_m: 0.6, twist_v_max_mps: 0.3, "
                          "twist_omega_max_radps: 0.8}, target: {kind: apriltag_board}}")
        s.camera.pixel_noise_px, s.camera.noise_seed = 0.5, 4
        s.calibration.focal_length_error = [0.05, 0.05]
        s.measurement_filter.kind = kind
        s.duration_s = 12.0
        r = run(s, progress=False)
        t, e = r.logs["t"], np.abs(r.logs["features"] - s.goal_features()).max(axis=1)
        tails[kind] = float(np.median(e[t > 9.0]))
        jitter[kind] = float(np.sqrt(np.mean(r.logs["applied_camera_twist"][t > 9.0] ** 2)))
    assert jitter["kalman"] < 0.6 * jitter["none"], jitter
    assert tails["kalman"] <= tails["none"], tails
