"""Rendered camera: pixel convention, marker detector accuracy and failure modes, and the
closed loop on rendered images (RgbdSensor + MarkerFeatureDetector on the iiwa)."""

import copy

import numpy as np
import pytest
from pydrake.geometry import Box
from pydrake.math import RigidTransform, RotationMatrix

from nfvs_drake.builders import FreeCameraScene, build_iiwa_station, build_loop
from nfvs_drake.core.camera_model import project_points
from nfvs_drake.runs import run
from nfvs_drake.runs.metrics import image_path_deviation_px, same_time_deviation_px
from nfvs_drake.scenarios import ScenarioError, get_scenario
from nfvs_drake.systems import NavigationFunctionPlanner
from nfvs_drake.vision.marker_detection import MarkerDetector
from nfvs_drake.vision.rendering import PIXEL_CENTER_OFFSET_PX, camera_info
from nfvs_drake.vision.target_board import MARKER_COLORS


@pytest.fixture(scope="module")
def scenario():
    return get_scenario("iiwa_task4")


@pytest.fixture(scope="module")
def scene(scenario):
    return FreeCameraScene(scenario)


def _look_at(centre, distance, tilt, azimuth, roll, offset):
    d = np.array([np.sin(tilt) * np.cos(azimuth), np.sin(tilt) * np.sin(azimuth), np.cos(tilt)])
    z = -d
    x = np.cross([0.0, 0.0, 1.0] if abs(z[2]) < 0.99 else [1.0, 0.0, 0.0], z)
    x /= np.linalg.norm(x)
    R = RotationMatrix(np.column_stack([x, np.cross(z, x), z])).multiply(RotationMatrix.MakeZRotation(roll))
    return RigidTransform(R, centre + distance * d).multiply(RigidTransform(np.r_[offset, 0.0]))


def _random_views(scenario, n, seed, margin_px=40):
    rng = np.random.default_rng(seed)
    centre = scenario.target_points_world().mean(axis=0)
    views = []
    while len(views) < n:
        X = _look_at(centre, rng.uniform(0.3, 0.6), rng.uniform(0, np.radians(30)), rng.uniform(0, 2 * np.pi),
                     rng.uniform(-np.pi, np.pi), rng.normal(size=2) * 0.03)
        p = project_points(scenario.A(), scenario.points_in_camera(X)).reshape(8)
        if np.all(p > margin_px) and np.all(p < 512 - margin_px):
            views.append((X, p))
    return views


def test_sensor_intrinsics_are_the_scenarios(scenario):
    info = camera_info(scenario.A(), 512, 512)
    assert (info.width(), info.height()) == (512, 512)
    assert info.focal_x() == pytest.approx(1267.5) and info.focal_y() == pytest.approx(1267.5)
    assert (info.center_x(), info.center_y()) == (257.0, 253.0)
    skewed = scenario.A().copy()
    skewed[0, 1] = 5.0
    with pytest.raises(ValueError, match="skewed"):
        camera_info(skewed, 512, 512)


def test_pixel_centre_convention_of_the_renderer(scenario, scene):
    """Rendered marker centroids sit 0.5 px (both axes) before the pinhole projection in
    pixel-index coordinates: pixel i covers [i, i+1). The detector adds that offset."""
    raw = MarkerDetector(MARKER_COLORS, pixel_center_offset_px=0.0)
    offsets = []
    for X, p in _random_views(scenario, 12, seed=7):
        det = raw.detect(scene.render(X))
        assert det.valid
        offsets.append((det.features - p).reshape(4, 2))
    mean = np.concatenate(offsets).mean(axis=0)
    np.testing.assert_allclose(mean, [-PIXEL_CENTER_OFFSET_PX, -PIXEL_CENTER_OFFSET_PX], atol=0.05)


def test_detector_accuracy_over_random_poses(scenario, scene):
    det = MarkerDetector(MARKER_COLORS)
    errors = []
    for X, p in _random_views(scenario, 60, seed=11):
        d = det.detect(scene.render(X))
        assert d.valid, d.reasons
        errors.append(np.linalg.norm((d.features - p).reshape(4, 2), axis=1))
    e = np.concatenate(errors)
    assert np.sqrt(np.mean(e ** 2)) < 0.5
    assert e.max() < 1.5


def test_missing_occluded_or_cut_markers_are_invalid_never_garbage(scenario):
    centre = scenario.target_points_world().mean(axis=0)
    X = _look_at(centre, 0.4, 0.0, 0.0, 0.0, np.zeros(2))
    det = MarkerDetector(MARKER_COLORS)
    pts = scenario.target_points_world()
    grey = [0.5, 0.5, 0.5, 1.0]
    # Marker 2 fully covered; marker 3 half covered (a box over half of its disc).
    occluders = [(RigidTransform(pts[1] + [0, 0, 0.02]), Box(0.03, 0.03, 0.002), grey),
                 (RigidTransform(pts[2] + [0.01, 0, 0.02]), Box(0.02, 0.05, 0.002), grey)]
    d = det.detect(FreeCameraScene(scenario, occluders=occluders).render(X))
    assert not d.valid
    assert d.marker_valid.tolist() == [True, False, False, True]
    assert np.all(np.isnan(d.features[2:6])) and np.all(np.isfinite(d.features[[0, 1, 6, 7]]))
    assert "not found" in d.reasons[1] and "elliptical" in d.reasons[2]
    # A pose that puts marker 1's disc across the image border.
    scene = FreeCameraScene(scenario)
    for shift in np.linspace(0.0, 0.2, 81):
        Xs = X.multiply(RigidTransform([shift, 0.0, 0.0]))
        p = project_points(scenario.A(), scenario.points_in_camera(Xs))
        if p[:, 0].min() < 12:  # a disc (25 px radius) is cut, its centre still inside
            break
    d = det.detect(scene.render(Xs))
    i = int(np.argmin(p[:, 0]))
    assert not d.marker_valid[i] and "border" in d.reasons[i]
    assert np.all(np.isnan(d.features[2 * i:2 * i + 2]))
    with pytest.raises(ValueError, match="H×W×3"):
        det.detect(np.zeros((4, 4)))


def test_rendered_scenario_with_markers_cut_at_start_is_rejected():
    s = get_scenario("iiwa_task3")
    s.camera.kind = "rendered"
    s.target.marker_radius_m = 0.008
    with pytest.raises(ScenarioError, match="cut by the image border"):
        build_loop(s)


@pytest.fixture(scope="module")
def rendered_results():
    out = {}
    for name in ["iiwa_task1", "iiwa_task2", "iiwa_task3", "iiwa_task4"]:
        s = get_scenario(name)
        s.camera.kind = "rendered"
        out[name] = run(s, progress=False)
    return out


@pytest.mark.parametrize("name", ["iiwa_task1", "iiwa_task2", "iiwa_task3", "iiwa_task4"])
def test_rendered_closed_loop_converges_on_every_task(rendered_results, name):
    r = rendered_results[name]
    m = r.metrics
    assert m["status"] == "converged", m["message"]
    assert m["all_markers_valid_every_sample"] is True
    assert m["final_feature_error_px"] < 1.5  # analytic projection of the true pose
    assert m["peak_joint_speed_fraction"] <= 1.0 and m["joint_limit_reached"] is False
    # The planner starts from the detected first image — up to its rigid-body projection Π
    # with the kept prior normal, which by rule explains the image within 0.5 px — and the
    # detection is within detector accuracy of the truth.
    tol = NavigationFunctionPlanner.PRIOR_TOLERANCE_PX
    np.testing.assert_allclose(r.logs["desired_features"][0], r.logs["measured_features"][0], atol=tol)
    np.testing.assert_allclose(r.logs["measured_features"][0], r.logs["features"][0], atol=1.0)
    # Camera frames at 30 Hz: the held measurement lags the truth by at most one frame of
    # motion (fastest image speed × frame period) plus the detector's error.
    t, f = r.logs["t"], r.logs["features"]
    speed = np.max(np.abs(np.diff(f, axis=0)) / np.maximum(np.diff(t), 1e-9)[:, None])
    assert m["max_measured_vs_analytic_px"] < speed / r.scenario.camera.frame_rate_hz + 1.5


@pytest.mark.parametrize("name", ["iiwa_task1", "iiwa_task2", "iiwa_task3", "iiwa_task4"])
def test_rendered_run_follows_the_ideal_camera_run(rendered_results, iiwa_ideal_results, name):
    a, b = rendered_results[name], iiwa_ideal_results[name]
    path_dev = image_path_deviation_px(a.logs, b.logs)
    time_dev = same_time_deviation_px(a.logs, b.logs)
    print(f"{name}: rendered vs ideal: image-path deviation {path_dev:.2f} px, same-time deviation {time_dev:.2f} px")
    # Measured (50 Hz joint commands, see the README): tasks 2 and 4 within 1.1 px, task 1
    # 6 px (the 30 Hz frames add about 3 px to its early tracking error); task 3 about 26 px —
    # its adaptive loop rings (tracking errors of ~20 px even with the ideal camera) and the
    # frames' delay changes how.
    assert path_dev < 30.0
    assert time_dev < 45.0


def test_features_lost_holds_the_arm_and_ends_the_run():
    s = copy.deepcopy(get_scenario("iiwa_task4"))
    s.camera.kind = "rendered"
    s.z1_hat_initial_m = 5.0  # a wrong depth estimate drives the target out of the image
    # ... at most 0.1 m/s: about 8 px of image motion per 30 Hz frame, less than a marker's
    # 25 px radius, so the detector sees the disc touch the border before its centre leaves.
    s.speed_limits.twist_v_max_mps, s.speed_limits.twist_omega_max_radps = 0.1, 0.3
    r = run(s, progress=False)
    m = r.metrics
    assert r.status == "features_lost", r.message
    ev = m["features_lost_event"]
    assert ev is not None and len(ev["missing_markers"]) >= 1 and ev["time_s"] > 0
    assert m["features_always_in_fov"] is True  # stopped before any marker centre left the image
    for name, data in r.logs.items():
        assert np.all(np.isfinite(data)), name
    t = r.logs["t"]
    # The joint reference stops within one control period; the PD transient then decays.
    ref_speed = np.abs(r.logs["joint_desired_state"][:, 7:]).max(axis=1)
    assert ref_speed[t > ev["time_s"] + 2 * s.robot.control_period_s].max() < 1e-12
    held = t > ev["time_s"] + 0.4
    assert held.any()
    qd = np.abs(r.logs["joint_state"][:, 7:]).max(axis=1)
    assert qd[held].max() < 1e-3 and qd[-1] < 3e-4  # arm at rest
    assert np.abs(r.logs["realised_camera_twist"][held]).max() < 1e-3
    assert t[-1] == pytest.approx(ev["time_s"] + s.camera.features_lost_hold_s, abs=0.05)


def test_rendered_station_exports_the_camera_ports_and_renders_the_board():
    s = get_scenario("iiwa_task4")
    s.camera.kind = "rendered"
    station = build_iiwa_station(s)
    d = station.diagram
    names = [d.get_output_port(i).get_name() for i in range(d.num_output_ports())]
    assert names[:2] == ["camera.features", "camera.features_valid"]  # the detector's, not the truth
    assert {"camera.rgb_image", "camera.marker_valid", "camera.frame_time", "iiwa.state"} <= set(names)
    ctx = d.CreateDefaultContext()
    img = d.GetOutputPort("camera.rgb_image").Eval(ctx)
    assert (img.width(), img.height()) == (512, 512)
    det = MarkerDetector(MARKER_COLORS).detect(np.array(img.data))
    assert det.valid
    np.testing.assert_allclose(det.features, s.initial_features(), atol=0.5)  # the arm starts at the IK pose
    # Before the first frame the detector measures the current image: the measured features.
    np.testing.assert_allclose(d.GetOutputPort("camera.features").Eval(ctx), det.features, atol=1e-12)
    assert d.GetOutputPort("camera.features_valid").Eval(ctx)[0] == 1.0
