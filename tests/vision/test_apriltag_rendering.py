"""The rendered AprilTag board against the analytic projection of its corners: RgbdSensor
(RenderEngineVtk) frames of the textured board from 200 random views, detected by the
AprilTag library, within 0.1 px RMS; distorted (remapped) frames within 0.15 px RMS after
undistortion; the tags where the layout says, in the printed orientation."""

import numpy as np
import pytest

from helpers import random_board_view
from nfvs_drake.builders import FreeCameraScene
from nfvs_drake.core.lens_distortion import distort_pixels, full_coefficients
from nfvs_drake.scenarios import get_scenario
from nfvs_drake.vision.apriltag_detection import TagBoardDetector
from nfvs_drake.vision.undistortion import DistortionWarp

LENS = full_coefficients("plumb_bob", [-0.35, 0.2, 0.0012, -0.0009, 0.0])


@pytest.fixture(scope="module")
def board():
    s = get_scenario("apriltag_free")
    layout = s.target.board.layout()
    X_WT = s.target.pose.GetDeterministicValue()
    corners_W = X_WT.multiply(np.column_stack([layout.corners_xy(), np.zeros(4 * layout.count)]).T).T
    return s, layout, corners_W, FreeCameraScene(s)


def test_rendered_corners_match_the_projection_within_a_tenth_of_a_pixel(board):
    s, layout, corners_W, scene = board
    detector = TagBoardDetector(layout)
    rng = np.random.default_rng(2026)
    errors, seen = [], 0
    for _ in range(200):
        X, p = random_board_view(rng, s, corners_W)
        det = detector.detect(scene.render(X))
        ok = det.extra["corner_valid"] > 0.5
        seen += int(det.extra["tags_seen"][0])
        errors.append((det.extra["corners"].reshape(-1, 2) - p)[ok])
        if det.valid:  # the features: the fitted outer corners
            assert np.abs(det.features - p[layout.outer_corner_rows()].reshape(8)).max() < 0.5
    e = np.concatenate(errors)
    rms = float(np.sqrt(np.mean(np.sum(e ** 2, axis=1))))
    assert seen >= 0.97 * 200 * layout.count, seen
    assert rms <= 0.1, rms
    assert np.abs(e.mean(axis=0)).max() < 0.03  # no half-pixel offset: the detector's u is the paper's u


def test_the_goal_view_shows_the_print_upright_with_its_ids(board):
    s, layout, corners_W, scene = board
    det = TagBoardDetector(layout).detect(scene.render(s.X_WG()))
    corners = det.extra["corners"].reshape(-1, 2)
    centres = [corners[4 * k:4 * k + 4].mean(axis=0) for k in range(layout.count)]
    # tag 0 top left, tag 1 top right, tag 2 bottom left (image v grows downwards)
    assert centres[0][0] < centres[1][0] and centres[0][1] < centres[2][1]
    assert det.valid and det.marker_valid.all()


def test_remapped_distorted_frames_give_the_pinhole_corners_after_undistortion(board):
    s, layout, corners_W, scene = board
    A = s.A()
    warp = DistortionWarp(A, LENS, s.camera.width, s.camera.height)
    undistorting = TagBoardDetector(layout, A, LENS)
    raw = TagBoardDetector(layout)
    rng = np.random.default_rng(7)
    errors, raw_errors = [], []
    for _ in range(60):
        X, p = random_board_view(rng, s, corners_W)
        if np.abs(distort_pixels(A, LENS, p) - p).max() > 40:  # keep the board inside the distorted frame
            continue
        frame = warp(scene.render(X))
        det = undistorting.detect(frame)
        ok = det.extra["corner_valid"] > 0.5
        errors.append((det.extra["corners"].reshape(-1, 2) - p)[ok])
        d_raw = raw.detect(frame)
        raw_errors.append((d_raw.extra["corners"].reshape(-1, 2) - p)[d_raw.extra["corner_valid"] > 0.5])
    e = np.concatenate(errors)
    rms = float(np.sqrt(np.mean(np.sum(e ** 2, axis=1))))
    rms_raw = float(np.sqrt(np.mean(np.sum(np.concatenate(raw_errors) ** 2, axis=1))))
    assert len(e) > 30 * 4 * layout.count * 0.9
    assert rms <= 0.15, rms
    assert rms_raw > 5 * rms  # without undistortion the corners are where the lens put them
