"""The servo controller: a Diagram from measured features to a commanded camera twist.

    features ─┬─► planner (Υ_d, eq. 28; or the baselines' GoalReference)
              │        │ upsilon_d ─[FrameSampleHold at the frame times]─┐
              │        ├ upsilon_d_dot ──────────────────────────────────┤
              │        └ n_star (the planner's plane normal) ────────────┤
              └─────────────────────────────────────────► controller (eqs. 40–42 or a baseline)
    features_valid ─────────────────────────► TwistHold ◄─ camera_twist ─┘
                                                  └─► camera_twist

Inputs ``features`` (8, px), ``features_valid`` (1), and ``point_depths`` (4, m) only for IBVS
with true depths; output ``camera_twist`` (6: v_c m/s, ω_c rad/s), zero while the features
are not valid. Every output of the planner and the controller is exported as
``planner.<port>`` / ``controller.<port>`` for loggers and monitors.
"""

from __future__ import annotations

import dataclasses

from pydrake.systems.framework import Diagram, DiagramBuilder, LeafSystem

from ..core.frame_rate_bound import (
    FRAME_IMAGE_STEP_PX,
    adaptation_normaliser,
    frame_rate_bound_report,
    frame_speed_limits,
)
from ..core.navigation_function import NavigationFunction
from ..core.normal_estimator_model import NormalEstimatorSettings
from ..core.time_scaling import SpeedLimits
from ..core.tracking_law import TrackingGains
from ..kinds import CameraKind, ControllerKind
from ..scenarios import Scenario, validate
from ..systems import (
    AdaptiveHomographyController,
    BaselineController,
    FrameSampleHold,
    FusedServoController,
    GoalReference,
    NavigationFunctionPlanner,
    TwistHold,
)
from ..systems.reference_at_capture import ReferenceAtCapture
from . import ports


@dataclasses.dataclass
class ServoController:
    """A built servo controller and named handles to its systems."""

    diagram: Diagram
    planner: LeafSystem  # NavigationFunctionPlanner, or GoalReference for a baseline
    controller: LeafSystem  # AdaptiveHomographyController or BaselineController
    twist_hold: TwistHold | None  # None in a fused servo (FusedServoController holds the twist)
    # Υ_d sampled at the camera's frame times (frame-based cameras only; at the capture times
    # for a camera driver's frames), else None.
    upsilon_d_hold: FrameSampleHold | ReferenceAtCapture | None = None
    # The one system of a fused servo (build_servo_controller's ``fused``), whose methods the
    # planner, controller and upsilon_d_hold above are (libraries, not in the Diagram); else None.
    fused: FusedServoController | None = None

    def branch_log(self, context):
        """The NF controller's branch switches (BranchLog) in the root ``context``; None for a
        baseline controller."""
        owner = self.fused if self.fused is not None else self.controller
        return owner.FindLog(context) if hasattr(owner, "FindLog") else None


def make_planner(s: Scenario, speed_limits: SpeedLimits | None = None) -> LeafSystem:
    """The scenario's planner; ``speed_limits`` defaults to the scenario's time scaling.
    For a baseline controller (``s.controller`` != ``nf``) a GoalReference with the
    planner's port names takes its place."""
    if s.controller != ControllerKind.NF:
        ref = GoalReference(s.goal_features(), s.n_star_prior)
        ref.set_name("planner")
        return ref
    if speed_limits is None:
        speed_limits = planner_limits_of(s)
    nav = NavigationFunction(s.goal_features(), s.gains.K, s.gains.kappa, s.image_bounds)
    planner = NavigationFunctionPlanner(s.A_estimated(), s.goal_features(), s.n_star_prior, nav, s.gains.k1, speed_limits,
                                        s.planner_phi_hold)
    planner.set_name("planner")
    return planner


def make_controller(s: Scenario, v_max=None, omega_max=None) -> LeafSystem:
    """The scenario's controller; the twist saturation defaults to the scenario's."""
    if v_max is None and omega_max is None:
        v_max, omega_max = s.speed_limits.twist_limits()
    if s.controller != ControllerKind.NF:
        b = s.baseline
        c = BaselineController(s.controller, s.A_estimated(), s.goal_features(), s.n_star_prior, gain=b.gain,
                               depth_m=b.depth_estimate_m, interaction=b.ibvs_interaction, depth=b.ibvs_depth,
                               v_max_mps=v_max, omega_max_radps=omega_max)
    else:
        # On a camera that delivers frames the adaptation is normalised (core/frame_rate_bound).
        rate = frame_rate_of(s)
        gains = TrackingGains(K_v=tuple(s.gains.K_v), K_omega=tuple(s.gains.K_omega), k2=s.gains.k2,
                              adaptation_normaliser=adaptation_normaliser(s.gains.K_v, 1.0 / rate) if rate else 0.0)
        c = AdaptiveHomographyController(s.A_estimated(), s.goal_features(), s.n_star_prior, gains, s.z1_hat_initial_m,
                                         v_max, omega_max, normal_estimation_of(s))
    c.set_name("controller")
    return c


def frame_speed_limits_of(s: Scenario) -> tuple[float, float] | None:
    """(v_max m/s, ω_max rad/s) of the plan on the scenario's camera when it delivers frames
    (core/frame_rate_bound.frame_speed_limits with the estimated focal length), else None."""
    rate = frame_rate_of(s)
    if not rate:
        return None
    A = s.A_estimated()
    return frame_speed_limits(min(A[0, 0], A[1, 1]), 1.0 / rate, s.speed_limits.z1_star_max_m)


def frame_rate_bound_of(s: Scenario) -> dict | None:
    """metrics.json's ``frame_rate_bound`` for the NF controller on a camera that delivers
    frames (the normalised adaptation and the plan's speed bound), else None."""
    rate = frame_rate_of(s)
    if s.controller != ControllerKind.NF or not rate:
        return None
    report = frame_rate_bound_report(s.gains.K_v, s.gains.k2, 1.0 / rate)
    v_f, w_f = frame_speed_limits_of(s)
    report.update(image_step_px=FRAME_IMAGE_STEP_PX, planner_v_max_mps=v_f, planner_omega_max_radps=w_f)
    return report


def planner_limits_of(s: Scenario) -> SpeedLimits | None:
    """The planner's time scaling: the scenario's speed limits and, on a camera that delivers
    frames, the frame-rate bound (:func:`frame_speed_limits_of`), whichever is lower."""
    limits = s.speed_limits.planner_limits()
    frame = frame_speed_limits_of(s)
    if frame is None:
        return limits
    v_f, w_f = frame
    if limits is None:
        return SpeedLimits(v_f, w_f, s.speed_limits.z1_star_max_m)
    return SpeedLimits(min(limits.v_max_mps, v_f), min(limits.omega_max_radps, w_f), limits.z1_star_max_m)


def normal_estimation_of(s: Scenario) -> NormalEstimatorSettings:
    """The n* estimator's settings for the scenario's camera: the ``normal_estimator`` section
    with the camera's pixel noise (0 for exact features: a noise-free ideal camera, whose
    decompositions are the truth; else the section's assumed σ) and the fusion interval (every
    frame of a frame camera)."""
    c, cam = s.normal_estimator, s.camera
    exact = cam.kind == CameraKind.IDEAL.value and cam.pixel_noise_px == 0
    return c.settings(cam.pixel_noise_px if cam.pixel_noise_px > 0 else (0.0 if exact else c.pixel_noise_px),
                      0.0 if s.measures_at_frame_rate() else c.continuous_frame_interval_s)


def frame_rate_of(s: Scenario) -> float | None:
    """The rate (Hz) at which the scenario's camera delivers features; None = continuously."""
    return s.camera.frame_rate_hz if s.measures_at_frame_rate() else None


def build_servo_controller(scenario: Scenario, *, frame_rate_hz: float | None = None,
                           capture_period_s: float | None = None, fused: bool = False) -> ServoController:
    """The servo controller of the module docstring for ``scenario``. ``frame_rate_hz``:
    the camera's frame rate when features arrive frame by frame (Υ_d is then sampled at
    the same instants, so each frame is compared with the desired pose of its own time).
    ``capture_period_s``: frames from a camera driver instead, with their latency — Υ_d is
    recorded every ``capture_period_s`` and taken at each frame's capture time
    (:class:`~nfvs_drake.systems.reference_at_capture.ReferenceAtCapture`; extra inputs
    ``frame_stamp`` and ``capture_age``, 1 each, s). ``fused``: with ``capture_period_s`` and
    the NF controller, the same servo as one system
    (:class:`~nfvs_drake.systems.fused_servo_controller.FusedServoController`, the same ports
    and commands, fewer Python calls per control period); ignored otherwise."""
    s = validate(scenario)
    builder = DiagramBuilder()
    if fused and capture_period_s is not None and s.controller == ControllerKind.NF:
        return _fused_servo_controller(s, builder, capture_period_s)
    planner = builder.AddSystem(make_planner(s))
    controller = builder.AddSystem(make_controller(s))
    hold = builder.AddSystem(TwistHold())
    hold.set_name("twist_hold")
    builder.ExportInput(planner.GetInputPort("features"), ports.SERVO_FEATURES)
    builder.ConnectInput(ports.SERVO_FEATURES, controller.GetInputPort("features"))
    builder.ExportInput(hold.GetInputPort("valid"), ports.SERVO_FEATURES_VALID)
    if controller.HasInputPort("point_depths"):
        builder.ExportInput(controller.GetInputPort("point_depths"), ports.SERVO_POINT_DEPTHS)
    upsilon_d_hold = None
    if capture_period_s is not None:
        upsilon_d_hold = builder.AddSystem(ReferenceAtCapture(6, capture_period_s))
        upsilon_d_hold.set_name("upsilon_d_at_capture")
        builder.Connect(planner.GetOutputPort("upsilon_d"), upsilon_d_hold.GetInputPort("u"))
        builder.Connect(upsilon_d_hold.GetOutputPort("y"), controller.GetInputPort("upsilon_d"))
        for name in ("frame_stamp", "capture_age"):
            builder.ExportInput(upsilon_d_hold.GetInputPort(name), name)
    elif frame_rate_hz is not None:
        upsilon_d_hold = builder.AddSystem(FrameSampleHold(6, frame_rate_hz))
        upsilon_d_hold.set_name("upsilon_d_at_frame")
        builder.Connect(planner.GetOutputPort("upsilon_d"), upsilon_d_hold.GetInputPort("u"))
        builder.Connect(upsilon_d_hold.GetOutputPort("y"), controller.GetInputPort("upsilon_d"))
    else:
        builder.Connect(planner.GetOutputPort("upsilon_d"), controller.GetInputPort("upsilon_d"))
    builder.Connect(planner.GetOutputPort("upsilon_d_dot"), controller.GetInputPort("upsilon_d_dot"))
    if controller.HasInputPort("n_star"):  # one plane normal for the planner's Π and the decomposition
        builder.Connect(planner.GetOutputPort("n_star"), controller.GetInputPort("n_star"))
    if planner.HasInputPort("branch_normal"):  # re-plan when the data force the other branch
        builder.Connect(controller.GetOutputPort("branch_candidate"), planner.GetInputPort("branch_normal"))
        builder.Connect(controller.GetOutputPort("branch_switch_count"), planner.GetInputPort("branch_switch_count"))
    builder.Connect(controller.GetOutputPort("camera_twist"), hold.GetInputPort("camera_twist"))
    builder.ExportOutput(hold.GetOutputPort("camera_twist"), ports.SERVO_CAMERA_TWIST)
    for prefix, system in (("planner", planner), ("controller", controller)):
        for i in range(system.num_output_ports()):
            port = system.get_output_port(i)
            builder.ExportOutput(port, f"{prefix}.{port.get_name()}")
    diagram = builder.Build()
    diagram.set_name("servo_controller")
    return ServoController(diagram=diagram, planner=planner, controller=controller, twist_hold=hold,
                           upsilon_d_hold=upsilon_d_hold)


def _fused_servo_controller(s: Scenario, builder: DiagramBuilder, capture_period_s: float) -> ServoController:
    planner, controller = make_planner(s), make_controller(s)
    capture = ReferenceAtCapture(6, capture_period_s)
    servo = builder.AddSystem(FusedServoController(planner, controller, capture))
    servo.set_name("fused_servo_controller")
    for i in range(servo.num_input_ports()):
        builder.ExportInput(servo.get_input_port(i), servo.get_input_port(i).get_name())
    for i in range(servo.num_output_ports()):
        builder.ExportOutput(servo.get_output_port(i), servo.get_output_port(i).get_name())
    diagram = builder.Build()
    diagram.set_name("servo_controller")
    return ServoController(diagram=diagram, planner=planner, controller=controller, twist_hold=None,
                           upsilon_d_hold=capture, fused=servo)


__all__ = ["ServoController", "build_servo_controller", "frame_rate_bound_of", "frame_rate_of", "frame_speed_limits_of",
           "make_controller", "planner_limits_of",
           "make_planner", "normal_estimation_of"]
