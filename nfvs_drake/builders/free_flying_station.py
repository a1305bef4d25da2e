"""The free-flying station: an ideal camera that moves with its commanded twist (eq. 14).

    camera_twist ─► CameraKinematics ─► camera.true_features, camera.pose, camera.point_depths
                         └─ features ─[FrameSampleHold: frames + noise, if sampled]─► camera.features
    constant 1 ─► camera.features_valid
"""

from __future__ import annotations

import dataclasses

from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from ..scenarios import Scenario, validate
from ..systems import CameraKinematics, FrameSampleHold, MarkerFeatureDetector, frame_noise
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
    """The port of what an ideal camera measures: ``true_features`` itself, or — when the
    scenario samples the camera (``camera.sampled`` or ``camera.pixel_noise_px`` > 0) — a
    FrameSampleHold's frames at ``camera.frame_rate_hz`` with the scenario's noise."""
    if not s.measures_at_frame_rate():
        return true_features
    sampler = builder.AddSystem(FrameSampleHold(8, s.camera.frame_rate_hz, noise=ideal_camera_noise(s)))
    sampler.set_name("sampled_camera")
    builder.Connect(true_features, sampler.GetInputPort("u"))
    return sampler.GetOutputPort("y")


def ideal_camera_noise(s: Scenario):
    """The sampled ideal camera's noise: frame k → its pixel noise (8, px), :func:`frame_noise`
    with the scenario's ``camera.noise_seed`` and ``camera.pixel_noise_px``."""
    sigma, seed = float(s.camera.pixel_noise_px), int(s.camera.noise_seed)
    return lambda k: frame_noise(seed, k, sigma)


def make_free_camera(s: Scenario) -> CameraKinematics:
    """The free-flying camera of a validated scenario, at its initial pose (true intrinsics)."""
    return CameraKinematics(s.A(), s.target_points_world(), s.X_WC_initial())


def build_free_flying_station(scenario: Scenario) -> FreeFlyingStation:
    """The station of the module docstring; the camera starts at the scenario's initial pose."""
    s = validate(scenario)
    builder = DiagramBuilder()
    camera = builder.AddSystem(make_free_camera(s))
    camera.set_name("camera")
    valid = builder.AddSystem(ConstantVectorSource([1.0]))
    valid.set_name("features_valid")
    builder.ExportInput(camera.GetInputPort("camera_twist"), ports.CAMERA_TWIST)
    builder.ExportOutput(ideal_measured_features(builder, s, camera.GetOutputPort("features")), ports.FEATURES)
    builder.ExportOutput(valid.get_output_port(), ports.FEATURES_VALID)
    builder.ExportOutput(camera.GetOutputPort("features"), ports.TRUE_FEATURES)
    builder.ExportOutput(camera.GetOutputPort("camera_pose"), ports.CAMERA_POSE)
    builder.ExportOutput(camera.GetOutputPort("point_depths"), ports.POINT_DEPTHS)
    diagram = builder.Build()
    diagram.set_name("free_flying_station")
    return FreeFlyingStation(diagram=diagram, camera=camera,
                             frame_rate_hz=s.camera.frame_rate_hz if s.measures_at_frame_rate() else None)


__all__ = ["FreeFlyingStation", "Station", "build_free_flying_station", "ideal_camera_noise", "ideal_measured_features",
           "make_free_camera"]
