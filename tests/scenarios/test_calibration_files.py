"""Calibration files: ROS camera_info and OpenCV FileStorage YAML read into the scenario's
camera (and a hand-eye file into the mount), checked against OpenCV's own reader; every bad
file gives one line naming the field (exit code 2 on the command line)."""

import math

import cv2
import numpy as np
import pytest

from helpers import EXAMPLES
from nfvs_drake.cli.main import main
from nfvs_drake.scenarios import ScenarioError, get_scenario, load_scenario, validate
from nfvs_drake.scenarios.calibration_files import CalibrationFileError, read_camera_calibration, read_camera_mount

CAL = EXAMPLES / "calibration"


def test_ros_and_opencv_files_agree_with_opencvs_reader():
    ros = read_camera_calibration(CAL / "lab_camera_ros.yaml")
    ocv = read_camera_calibration(CAL / "lab_camera_opencv.yaml")
    assert ros == ocv
    fs = cv2.FileStorage(str(CAL / "lab_camera_opencv.yaml"), cv2.FILE_STORAGE_READ)
    K, D = fs.getNode("camera_matrix").mat(), fs.getNode("distortion_coefficients").mat().ravel()
    assert (ros.fx, ros.fy) == (K[0, 0], K[1, 1])
    assert (ros.u0, ros.v0) == pytest.approx((K[0, 2] + 0.5, K[1, 2] + 0.5))  # OpenCV's pixel centres → u = column + 0.5
    np.testing.assert_array_equal(ros.distortion_coefficients, D)
    assert ros.distortion_model == "plumb_bob" and (ros.width, ros.height) == (640, 480)
    wide = read_camera_calibration(CAL / "wide_angle_rational.yaml")
    assert wide.distortion_model == "rational_polynomial" and len(wide.distortion_coefficients) == 8


def test_a_scenario_takes_the_files_intrinsics_size_and_lens(tmp_path):
    path = tmp_path / "lab.yaml"
    path.write_text(f"name: lab\ncamera: {{calibration_file: {CAL / 'lab_camera_ros.yaml'}}}\n"
                    "image_bounds: {u_max: 640, v_max: 480}\ngoal_camera_pose:\n  translation: [0, 0, 0.4]\n"
                    "  rotation: !Rpy {deg: [180, 0, 0]}\ninitial_camera_in_goal: {translation: [0.01, 0, 0]}\n")
    s = load_scenario(path)
    A = s.A()
    np.testing.assert_allclose(A, [[615.2, 0, 320.1], [0, 614.7, 240.8], [0, 0, 1]], atol=1e-9)
    assert (s.camera.width, s.camera.height) == (640, 480)
    assert s.camera.distortion_model == "plumb_bob" and s.camera.distortion_coefficients[0] == -0.118
    relative = tmp_path / "sub"
    relative.mkdir()
    (relative / "cam.yaml").write_text((CAL / "lab_camera_ros.yaml").read_text())
    path.write_text(path.read_text().replace(str(CAL / "lab_camera_ros.yaml"), "sub/cam.yaml"))
    assert load_scenario(path).A()[0, 0] == 615.2  # relative to the scenario file


def test_skew_becomes_phi():
    from nfvs_drake.scenarios.calibration_files import apply_camera_calibration
    s = get_scenario("task1")
    c = read_camera_calibration(CAL / "lab_camera_ros.yaml")
    apply_camera_calibration(s.camera, c.__class__(**{**c.__dict__, "skew": -3.0}))
    A = s.camera.intrinsic_matrix()
    np.testing.assert_allclose(A[:2, :3], [[615.2, -3.0, 320.1], [0, 614.7, 240.8]], atol=1e-9)
    assert s.camera.phi_deg != 90.0


def test_the_mount_file_gives_x_fc(tmp_path):
    X = read_camera_mount(CAL / "camera_mount.yaml").GetDeterministicValue()
    np.testing.assert_allclose(X.translation(), [0.002, -0.001, 0.061])
    M = np.eye(4)
    M[:3, :3] = X.rotation().matrix()
    M[:3, 3] = X.translation()
    f = tmp_path / "handeye.yaml"
    f.write_text("%YAML:1.0\n---\nX_FC: !!opencv-matrix\n   rows: 4\n   cols: 4\n   dt: d\n   data: ["
                 + ", ".join(repr(float(v)) for v in M.ravel()) + "]\n")
    Y = read_camera_mount(f).GetDeterministicValue()
    np.testing.assert_allclose(Y.GetAsMatrix4(), M, atol=1e-9)
    s = get_scenario("iiwa_task4")
    s.robot.camera_mount_file = str(CAL / "camera_mount.yaml")
    validate(s)
    np.testing.assert_allclose(s.robot.camera_mount.GetDeterministicValue().translation(), [0.002, -0.001, 0.061])


BAD = {
    "missing size": ("camera_matrix: {rows: 3, cols: 3, data: [600, 0, 320, 0, 600, 240, 0, 0, 1]}\n", "image_width"),
    "missing matrix": ("image_width: 640\nimage_height: 480\n", "missing field 'camera_matrix'"),
    "wrong size": ("image_width: 640\nimage_height: 480\ncamera_matrix: {rows: 3, cols: 3, data: [600, 0, 320, 0, 600, 240]}\n",
                   "camera_matrix.data: expected rows × cols = 3 × 3 numbers, got 6"),
    "not finite": ("image_width: 640\nimage_height: 480\ncamera_matrix: {rows: 3, cols: 3, data: [.nan, 0, 320, 0, 600, 240, 0, 0, 1]}\n",
                   "camera_matrix contains NaN or inf"),
    "size mismatch": ("image_width: 320\nimage_height: 240\ncamera_matrix: {rows: 3, cols: 3, data: [600, 0, 320, 0, 600, 240, 0, 0, 1]}\n",
                      "outside the 320×240 image"),
    "model": ("image_width: 640\nimage_height: 480\ncamera_matrix: {rows: 3, cols: 3, data: [600, 0, 320, 0, 600, 240, 0, 0, 1]}\n"
              "distortion_model: fisheye\ndistortion_coefficients: {rows: 1, cols: 4, data: [0.1, 0, 0, 0]}\n",
              "distortion_model must be one of none, plumb_bob, rational_polynomial; got 'fisheye'"),
    "count": ("image_width: 640\nimage_height: 480\ncamera_matrix: {rows: 3, cols: 3, data: [600, 0, 320, 0, 600, 240, 0, 0, 1]}\n"
              "distortion_model: rational_polynomial\ndistortion_coefficients: {rows: 1, cols: 5, data: [0.1, 0, 0, 0, 0.1]}\n",
              "model rational_polynomial takes 8 numbers, got 5"),
    "negative focal": ("image_width: 640\nimage_height: 480\n"
                       "camera_matrix: {rows: 3, cols: 3, data: [-600, 0, 320, 0, 600, 240, 0, 0, 1]}\n",
                       "fx and fy must be positive"),
    "not yaml": ("image_width: [640\n", "not YAML"),
    "list": ("- 1\n- 2\n", "expected a YAML mapping"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_a_bad_file_names_the_field(tmp_path, case, capsys):
    text, words = BAD[case]
    f = tmp_path / "bad.yaml"
    f.write_text(text)
    with pytest.raises(CalibrationFileError, match=None) as err:
        read_camera_calibration(f)
    assert words in str(err.value) and str(f) in str(err.value) and "\n" not in str(err.value)
    s = get_scenario("task1")
    s.camera.calibration_file = str(f)
    with pytest.raises(ScenarioError, match="calibration file"):
        validate(s)
    assert main(["run", "task1", "--camera-info", str(f), "--quiet", "--dry-run"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and words in lines[0]


def test_a_missing_file_and_a_bad_mount(tmp_path, capsys):
    assert main(["run", "task1", "--camera-info", str(tmp_path / "none.yaml"), "--quiet", "--dry-run"]) == 2
    assert "does not exist" in capsys.readouterr().err
    f = tmp_path / "mount.yaml"
    f.write_text("X_FC: {rows: 4, cols: 4, data: [1, 0, 0, 0, 0, 2, 0, 0, 0, 0, 1, 0.06, 0, 0, 0, 1]}\n")
    with pytest.raises(CalibrationFileError, match="not a rotation matrix"):
        read_camera_mount(f)
    f.write_text("rotation: {deg: [0, 0, 180]}\n")
    with pytest.raises(CalibrationFileError, match="missing field 'translation'"):
        read_camera_mount(f)
    assert math.isfinite(read_camera_calibration(CAL / "lab_camera_ros.yaml").fx)


def test_the_visibility_set_follows_the_calibrated_image_unless_given(capsys):
    s = get_scenario("task4")
    s.camera.calibration_file = str(CAL / "lab_camera_ros.yaml")
    validate(s)
    assert (s.image_bounds.u_max, s.image_bounds.v_max) == (640.0, 480.0)  # the default D: the whole image
    s = get_scenario("task4")
    s.image_bounds.u_max = 600.0
    with pytest.raises(ScenarioError, match="image_bounds .* exceed the camera's 512×512 image"):
        validate(s)
    assert main(["run", "task4", "--set", "image_bounds.v_max: 700", "--quiet", "--dry-run"]) == 2
    assert "exceed the camera's 512×512 image" in capsys.readouterr().err
