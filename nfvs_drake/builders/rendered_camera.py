"""The rendered camera of a station: RgbdSensor (pinhole, the scenario's A) ─► LensWarp (when
the scenario's camera has lens distortion) ─► MarkerFeatureDetector (the coloured markers or
the AprilTag board, undistorted with the calibration when ``camera.undistort``)."""

from __future__ import annotations

import dataclasses

from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.sensors import RgbdSensor

from ..core.lens_distortion import is_identity
from ..kinds import TargetKind
from ..scenarios import Scenario
from ..systems import LensWarp, MarkerFeatureDetector
from ..vision.apriltag_detection import TagBoardDetector
from ..vision.marker_detection import MarkerDetector
from ..vision.rendering import add_rgbd_sensor
from ..vision.target_board import MARKER_COLORS
from ..vision.undistortion import DistortionWarp, undistort_pixels
from . import ports


@dataclasses.dataclass
class RenderedCamera:
    sensor: RgbdSensor
    detector: MarkerFeatureDetector
    warp: LensWarp | None  # None: a pinhole lens
    image_port: object  # the frame the detector reads (warped when there is a lens)


def make_frame_detector(s: Scenario):
    """The per-frame detector for ``s.target`` with the scenario's undistortion."""
    d = s.camera.distortion()
    undistorting = s.camera.undistort and not is_identity(d)
    A_cal = s.A_estimated()  # the calibration the lab measured
    if s.target.kind == TargetKind.APRILTAG_BOARD:
        return TagBoardDetector(s.target.board.layout(), A_cal if undistorting else None, d if undistorting else None,
                                quad_decimate=s.target.board.quad_decimate)
    undistort = (lambda p: undistort_pixels(A_cal, d, p)) if undistorting else None
    return MarkerDetector(MARKER_COLORS, undistort=undistort)


def add_rendered_camera(builder: DiagramBuilder, scene_graph, frame_id, X_PC, s: Scenario,
                        record_every: int = 0) -> RenderedCamera:
    """The chain of the module docstring on the geometry frame ``frame_id`` (camera at X_PC),
    exporting ``camera.features``, ``camera.features_valid``, ``camera.rgb_image`` and the
    detector's other outputs as ``camera.<name>``."""
    sensor = add_rgbd_sensor(builder, scene_graph, frame_id, X_PC, s.A(), s.camera.width, s.camera.height)
    image = sensor.color_image_output_port()
    d = s.camera.distortion()
    warp = None
    if not is_identity(d):
        warp = builder.AddSystem(LensWarp(DistortionWarp(s.A(), d, s.camera.width, s.camera.height)))
        warp.set_name("lens_warp")
        builder.Connect(image, warp.GetInputPort("color_image"))
        image = warp.GetOutputPort("color_image")
    detector = builder.AddSystem(MarkerFeatureDetector(make_frame_detector(s), s.camera.frame_rate_hz,
                                                       s.initial_features(), record_every=record_every))
    detector.set_name("marker_detector" if s.target.kind == TargetKind.POINTS else "apriltag_detector")
    builder.Connect(image, detector.GetInputPort("color_image"))
    builder.ExportOutput(detector.GetOutputPort("features"), ports.FEATURES)
    builder.ExportOutput(detector.GetOutputPort("valid"), ports.FEATURES_VALID)
    builder.ExportOutput(image, "camera.rgb_image")
    for name in ("marker_valid", "marker_pixel_counts", "frame_time", *detector.extra_outputs):
        builder.ExportOutput(detector.GetOutputPort(name), f"camera.{name}")
    return RenderedCamera(sensor=sensor, detector=detector, warp=warp, image_port=image)


__all__ = ["RenderedCamera", "add_rendered_camera", "make_frame_detector"]
