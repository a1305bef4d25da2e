"""The free-flying station: an ideal camera that moves with its commanded twist (eq. 14).

    camera_twist ─► CameraKinematics ─► camera.true_features, camera.pose, camera.point_depths
                         └─ features ─[FrameSampleHold: frames + noise, if sampled]─► camera.features
    constant 1 ─► camera.features_valid
"""

from __future__ import annotations

import dataclasses

from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from ..kinds import TargetKind
from ..scenarios import Scenario, validate
from ..systems import CameraKinematics, FrameSampleHold, MarkerFeatureDetector
from ..vision.frame_measurement import FrameMeasurement
from . import ports


@dataclasses.dataclass(kw_only=True)
class Station:
    """What every station builder returns: the Diagram (ports in ``ports.py``) and handles."""

    diagram: Diagram
    # The analytic camera (ground truth): CameraKinematics or ArmCamera.
    camera: object
    # Rate (Hz) at which camera.features are measured; None = continuously (ideal camera).
    frame_rate_hz: float | None = None
    # The marker detector of a rendered camera, else None.
    detector: MarkerFeatureDetector | None = None


@dataclasses.dataclass(kw_only=True)
class FreeFlyingStation(Station):
    camera: CameraKinematics


def ideal_measured_features(builder: DiagramBuilder, s: Scenario, true_features):
    """The ports (features, valid) of what an ideal camera measures: ``true_features`` itself,
    or — when the scenario samples the camera (``camera.sampled``, pixel noise, a lens, an
    AprilTag board) — a FrameSampleHold's frames at ``camera.frame_rate_hz`` through the
    scenario's :func:`ideal_camera_measurement`; ``valid`` is the hold's when a frame can be
    invalid (a board: dropped tags, or a fit refused under noise), else a constant 1."""
    valid = None
    if s.measures_at_frame_rate():
        measurement = ideal_camera_measurement(s)
        sampler = builder.AddSystem(FrameSampleHold(8, s.camera.frame_rate_hz, measurement=measurement))
        sampler.set_name("sampled_camera")
        builder.Connect(true_features, sampler.GetInputPort("u"))
        true_features = sampler.GetOutputPort("y")
        valid = sampler.GetOutputPort("valid") if measurement.can_fail() else None
    if valid is None:
        always = builder.AddSystem(ConstantVectorSource([1.0]))
        always.set_name("features_valid")
        valid = always.get_output_port()
    return true_features, valid


def ideal_camera_measurement(s: Scenario) -> FrameMeasurement:
    """The sampled ideal camera's measurement chain (FrameMeasurement): the scenario's noise
    (``camera.pixel_noise_px``, ``camera.noise_seed``), lens (``camera.distortion_*``,
    undistorted with the planner's and controller's A when ``camera.undistort``), board and
    tag dropout."""
    c = s.camera
    board = s.target.board.layout() if s.target.kind == TargetKind.APRILTAG_BOARD else None
    return FrameMeasurement(s.A(), s.A_estimated(), c.distortion(),
                            undistort=c.undistort, sigma_px=c.pixel_noise_px, seed=c.noise_seed, board=board,
                            tag_dropout=c.tag_dropout)


def make_free_camera(s: Scenario) -> CameraKinematics:
    """The free-flying camera of a validated scenario, at its initial pose (true intrinsics)."""
    return CameraKinematics(s.A(), s.target_points_world(), s.X_WC_initial())


def build_free_flying_station(scenario: Scenario) -> FreeFlyingStation:
    """The station of the module docstring; the camera starts at the scenario's initial pose."""
    s = validate(scenario)
    builder = DiagramBuilder()
    camera = builder.AddSystem(make_free_camera(s))
    camera.set_name("camera")
    builder.ExportInput(camera.GetInputPort("camera_twist"), ports.CAMERA_TWIST)
    features, valid = ideal_measured_features(builder, s, camera.GetOutputPort("features"))
    builder.ExportOutput(features, ports.FEATURES)
    builder.ExportOutput(valid, ports.FEATURES_VALID)
    builder.ExportOutput(camera.GetOutputPort("features"), ports.TRUE_FEATURES)
    builder.ExportOutput(camera.GetOutputPort("camera_pose"), ports.CAMERA_POSE)
    builder.ExportOutput(camera.GetOutputPort("point_depths"), ports.POINT_DEPTHS)
    diagram = builder.Build()
    diagram.set_name("free_flying_station")
    return FreeFlyingStation(diagram=diagram, camera=camera,
                             frame_rate_hz=s.camera.frame_rate_hz if s.measures_at_frame_rate() else None)


__all__ = ["FreeFlyingStation", "Station", "build_free_flying_station", "ideal_camera_measurement", "ideal_measured_features",
           "make_free_camera"]
