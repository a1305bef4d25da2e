"""The synthetic camera (hardware-sim --camera synthetic) against the rendered one: the same
views of the AprilTag board and of the disc target, drawn with OpenCV and rendered by
RgbdSensor, detected by the same detectors — corners and centroids agree within 0.15 px
RMS; a lens warps both alike; what the camera cannot see stays background; the frames it
sends are well-formed lcmt_image_array messages of what it drew."""

import zlib

import numpy as np
import pytest
from drake import lcmt_image, lcmt_image_array
from pydrake.systems.lcm import _Serializer_
from pydrake.systems.sensors import LcmImageArrayToImages

from helpers import random_board_view
from nfvs_drake.builders import FreeCameraScene
from nfvs_drake.builders.hardware_sim import SyntheticCameraRig
from nfvs_drake.scenarios import get_scenario
from nfvs_drake.systems.lcm_messages import check_image_array
from nfvs_drake.vision.apriltag_detection import TagBoardDetector
from nfvs_drake.vision.marker_detection import MarkerDetector
from nfvs_drake.vision.synthetic_camera import BACKGROUND_RGB, SyntheticCamera
from nfvs_drake.vision.target_board import MARKER_COLORS

VIEWS = 25


def _board_corners_W(s):
    layout = s.target.board.layout()
    return s.target.pose.GetDeterministicValue().multiply(
        np.column_stack([layout.corners_xy(), np.zeros(4 * layout.count)]).T).T


def _differences(s, corners_W, detect, seed):
    """Detected synthetic − detected rendered (px) over VIEWS random views, where both found it;
    and how many were found by each."""
    rendered, synthetic = FreeCameraScene(s), SyntheticCamera(s)
    rng = np.random.default_rng(seed)
    diffs, found = [], [0, 0]
    for _ in range(VIEWS):
        X, _ = random_board_view(rng, s, corners_W)
        a, b = detect(rendered.render(X)), detect(synthetic.image(X))
        found[0] += int(np.isfinite(a).all(axis=1).sum())
        found[1] += int(np.isfinite(b).all(axis=1).sum())
        d = b - a
        diffs.append(d[np.isfinite(d).all(axis=1)])
    return np.concatenate(diffs), found


def test_synthetic_tag_corners_agree_with_the_rendered_ones():
    s = get_scenario("apriltag_free")
    detector = TagBoardDetector(s.target.board.layout())
    d, found = _differences(s, _board_corners_W(s), lambda img: detector.detect(img).extra["corners"].reshape(-1, 2),
                            seed=11)
    assert found[1] >= 0.95 * found[0] and len(d) >= 0.9 * VIEWS * 16
    assert np.sqrt((d ** 2).sum(axis=1).mean()) <= 0.15
    assert np.abs(d).max() < 0.6


def test_synthetic_disc_centroids_agree_with_the_rendered_ones():
    s = get_scenario("task1")
    detector = MarkerDetector(MARKER_COLORS)
    d, found = _differences(s, s.target_points_world(), lambda img: detector.detect(img).features.reshape(-1, 2),
                            seed=12)
    assert found[1] >= found[0] - 2 and len(d) >= 0.9 * VIEWS * 4
    assert np.sqrt((d ** 2).sum(axis=1).mean()) <= 0.15
    assert np.abs(d).max() < 0.5


def test_a_lens_distorts_the_synthetic_image_as_the_rendered_chain_does():
    from nfvs_drake.scenarios import apply_overlay
    from nfvs_drake.vision.undistortion import DistortionWarp
    s = apply_overlay(get_scenario("apriltag_free"), "{camera: {distortion_model: plumb_bob, "
                      "distortion_coefficients: [-0.3, 0.1, 0.0, 0.0, 0.0]}}", "test")
    warp = DistortionWarp(s.A(), s.camera.distortion(), s.camera.width, s.camera.height)
    rendered, synthetic = FreeCameraScene(s), SyntheticCamera(s)
    detector = TagBoardDetector(s.target.board.layout(), s.A(), s.camera.distortion())  # undistorts
    rng = np.random.default_rng(13)
    diffs = []
    for _ in range(10):
        X, _ = random_board_view(rng, s, _board_corners_W(s))
        b = synthetic.image(X)
        assert not np.array_equal(b, SyntheticCamera(s, distort=False).image(X))
        d = (detector.detect(b).extra["corners"] - detector.detect(warp(rendered.render(X))).extra["corners"])
        d = d.reshape(-1, 2)
        diffs.append(d[np.isfinite(d).all(axis=1)])
    d = np.concatenate(diffs)
    assert len(d) >= 120 and np.sqrt((d ** 2).sum(axis=1).mean()) <= 0.15


def test_what_the_camera_cannot_see_is_background():
    s = get_scenario("task1")
    cam = SyntheticCamera(s)
    X_WG = s.X_WG()
    from pydrake.math import RigidTransform, RotationMatrix
    behind = X_WG.multiply(RigidTransform(RotationMatrix.MakeXRotation(np.pi), [0, 0, 0]))  # looking away
    img = cam.image(behind)
    assert (img == np.array(BACKGROUND_RGB, dtype=np.uint8)).all()
    assert not (cam.image(X_WG) == np.array(BACKGROUND_RGB, dtype=np.uint8)).all()


def test_the_rig_sends_what_it_drew_as_an_lcm_image_array():
    s = get_scenario("iiwa_task4")
    rig = SyntheticCameraRig(s)
    from nfvs_drake.builders.arm_plant import initial_posture
    _, q = initial_posture(s, rig.plant, rig.arm)
    data = rig.image_message(q, 123456)
    msg = check_image_array(data, s.camera.width, s.camera.height, s.hardware.max_image_bytes)
    assert msg.header.utime == 123456 and msg.images[0].header.utime == 123456
    image = msg.images[0]
    assert image.pixel_format == lcmt_image.PIXEL_FORMAT_RGBA  # as Drake's ImageToLcmImageArrayT sends a colour image
    rgba = np.frombuffer(zlib.decompress(image.data), dtype=np.uint8).reshape(image.height, image.width, 4)
    np.testing.assert_array_equal(rgba[:, :, :3], rig.image(q))
    assert (rgba[:, :, 3] == 255).all()
    # and the controller's decoder (Drake's LcmImageArrayToImages) unpacks the same pixels
    to_images = LcmImageArrayToImages()
    context = to_images.CreateDefaultContext()
    value = _Serializer_[lcmt_image_array]().CreateDefaultValue()
    _Serializer_[lcmt_image_array]().Deserialize(data, value)
    to_images.image_array_t_input_port().FixValue(context, value)
    np.testing.assert_array_equal(to_images.color_image_output_port().Eval(context).data, rgba)
    det = MarkerDetector(MARKER_COLORS).detect(rgba[:, :, :3])
    assert det.valid
    np.testing.assert_allclose(det.features, s.initial_features(), atol=0.5)


def test_a_skewed_camera_is_refused_with_the_field_named():
    from nfvs_drake.scenarios import apply_overlay
    s = apply_overlay(get_scenario("task1"), "{camera: {phi_deg: 80}}", "test")
    with pytest.raises(ValueError, match="phi_deg"):
        SyntheticCamera(s)
