"""The hardware-interface station: the iiwa station's ports, served by a real robot and camera over LCM.

As the manipulation course's ``MakeHardwareStation(..., hardware=True)`` swaps the
simulated station for an LCM interface with the same port names,
:func:`~nfvs_drake.builders.loop.build_station` with ``hardware=`` returns this station: it
exports the simulated iiwa station's ports (``camera.features``, ``camera.features_valid``,
``iiwa.state``, ``iiwa.desired_state``, …) without the ground truth (``camera.true_features``,
``camera.pose``, ``camera.point_depths``, ``camera.realised_twist``), plus the link's own:

    IIWA_STATUS ─► LcmInbox ─iiwa_state, position_measured─► iiwa.state, IiwaPositionCommander
       image    ─►  (checks, ─image_array─► LcmImageArrayToImages ─► MarkerFeatureDetector ─► camera.features
      channel       counts,                   (markers or AprilTag board, undistorted; a new frame each stamp)
                    one decode)
    camera_twist ─► IiwaPositionCommander (start guard, limits, watchdogs) ─position─► CommandPublisher
                        ─► IIWA_COMMAND (every control period, only when armed)

Every message is checked before use (``systems/lcm_messages.py``); the latencies of the
link are measured from the driver's echo of the commanded position in its status. All the
station reads from the bus goes through the run's MessageBus (``systems/message_bus.py``),
which can record it (``run --hardware --record``).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.sensors import LcmImageArrayToImages

from ..robot.camera_pose_ik import UnreachablePoseError, solve_camera_pose
from ..robot.iiwa_model import JointLimits, add_iiwa, joint_limits
from ..scenarios import Scenario, validate
from ..systems import MarkerFeatureDetector
from ..systems.command_publisher import CommandPublisher
from ..systems.iiwa_position_commander import IiwaPositionCommander
from ..systems.lcm_inbox import LcmInbox
from . import ports
from .rendered_camera import make_frame_detector


@dataclasses.dataclass(frozen=True)
class Watchdogs:
    """The hardware run's time limits (s), derived once from the scenario (:func:`watchdogs`)."""

    status_timeout_s: float  # hardware.status_timeout_periods × hardware.command_period_s
    image_timeout_s: float  # hardware.image_timeout_frames / camera.frame_rate_hz
    first_message_timeout_s: float  # hardware.first_message_timeout_s
    start_guard_s: float  # hardware.start_guard_s


def watchdogs(s: Scenario) -> Watchdogs:
    """The scenario's :class:`Watchdogs` (the commander, the run and its monitor all use these)."""
    h = s.hardware
    return Watchdogs(status_timeout_s=h.status_timeout_periods * h.command_period_s,
                     image_timeout_s=h.image_timeout_frames / s.camera.frame_rate_hz,
                     first_message_timeout_s=h.first_message_timeout_s, start_guard_s=h.start_guard_s)


@dataclasses.dataclass(frozen=True)
class HardwareInterface:
    """What :func:`~nfvs_drake.builders.loop.build_station` needs to serve the station over
    LCM instead of simulating it: the run's ``bus`` (a
    :class:`~nfvs_drake.systems.message_bus.MessageBus`, or a replay's) and whether commands
    are sent (``armed``; otherwise they are computed and counted)."""

    bus: object
    armed: bool


# The simulated station's outputs the interface cannot have: the ground truth.
GROUND_TRUTH_PORTS = (ports.TRUE_FEATURES, ports.CAMERA_POSE, ports.POINT_DEPTHS, "camera.realised_twist")


class CommandLatency:
    """Command → status latency: for each command sent, the first status whose
    ``joint_position_commanded`` echoes it (clock times, s)."""

    def __init__(self):
        self._sent: dict[tuple, float] = {}
        self.latencies_s: list[float] = []

    def on_publish(self, at: float, positions: tuple) -> None:
        self._sent.setdefault(positions, at)
        if len(self._sent) > 4000:  # keep the recent ones only
            for key in list(self._sent)[:2000]:
                del self._sent[key]

    def on_status(self, accepted) -> None:
        sent = self._sent.pop(tuple(accepted.message.joint_position_commanded), None)
        if sent is not None:
            self.latencies_s.append(accepted.received_at - sent)


@dataclasses.dataclass
class HardwareStation:
    """The interface Diagram and its handles (no ground truth: ``camera`` is None)."""

    diagram: Diagram
    inbox: LcmInbox
    commander: IiwaPositionCommander
    publisher: CommandPublisher
    detector: MarkerFeatureDetector
    control_plant: MultibodyPlant
    camera_frame: object  # the camera frame in control_plant
    limits: JointLimits
    latency: CommandLatency
    watchdogs: Watchdogs
    frame_rate_hz: float
    q_nominal: np.ndarray | None  # rad, the goal camera pose's posture (IK), for the null-space pull
    bus: object = None
    camera: None = None


def goal_posture(s: Scenario, control_plant, arm) -> np.ndarray | None:
    """The posture of the goal camera pose (IK), or None where the scenario's goal is not reachable."""
    lim = joint_limits(control_plant, arm.model)
    try:
        return solve_camera_pose(control_plant, arm.camera_frame, s.X_WG(), lim, np.radians(s.robot.ik_seed_deg),
                                 margin_rad=2 * s.robot.joint_limit_margin_rad, label="goal camera")
    except UnreachablePoseError:
        return None


def build_hardware_station(scenario: Scenario, hardware: HardwareInterface) -> HardwareStation:
    """The station of the module docstring on ``hardware.bus`` (use
    :func:`~nfvs_drake.builders.loop.build_station` with ``hardware=``)."""
    s = validate(scenario)
    h, r = s.hardware, s.robot
    bus, period, limits_s = hardware.bus, h.command_period_s, watchdogs(s)
    builder = DiagramBuilder()
    control_plant = MultibodyPlant(0.0)
    arm = add_iiwa(control_plant, model_url=r.model_url, X_L7C=r.camera_mount.GetDeterministicValue(),
                   extra_packages=dict(r.packages))
    control_plant.Finalize()
    limits = joint_limits(control_plant, arm.model)
    q_nominal = goal_posture(s, control_plant, arm)
    latency = CommandLatency()

    inbox = builder.AddSystem(LcmInbox(bus, h.status_channel, h.image_channel, s.camera.width, s.camera.height,
                                       h.max_image_bytes, period, on_status=latency.on_status,
                                       look_again_s=limits_s.status_timeout_s))
    inbox.set_name("lcm_inbox")
    to_images = builder.AddSystem(LcmImageArrayToImages())
    to_images.set_name("lcm_image_array_to_images")
    builder.Connect(inbox.GetOutputPort("image_array"), to_images.image_array_t_input_port())
    detector = builder.AddSystem(MarkerFeatureDetector(make_frame_detector(s), s.camera.frame_rate_hz,
                                                       s.initial_features(), stamped=True, poll_period_s=period))
    detector.set_name("apriltag_detector" if s.target.kind != "points" else "marker_detector")
    builder.Connect(to_images.color_image_output_port(), detector.GetInputPort("color_image"))
    builder.Connect(inbox.GetOutputPort("frame_stamp"), detector.GetInputPort("frame_stamp"))

    commander = builder.AddSystem(IiwaPositionCommander(
        control_plant, arm.camera_frame, limits, period_s=period, clock=bus.clock,
        start_guard_s=limits_s.start_guard_s, status_timeout_s=limits_s.status_timeout_s,
        image_timeout_s=limits_s.image_timeout_s, acceleration_limit=h.joint_acceleration_limit_radps2,
        reach_periods=h.command_reach_periods, solve_every=int(round(r.control_period_s / period)),
        velocity_fraction=r.joint_velocity_fraction, margin_rad=r.joint_limit_margin_rad, q_nominal=q_nominal,
        posture_gain=r.posture_gain))
    commander.set_name("iiwa_position_commander")
    builder.Connect(inbox.GetOutputPort("position_measured"), commander.GetInputPort("position_measured"))
    builder.Connect(inbox.GetOutputPort("link"), commander.GetInputPort("link"))
    publisher = builder.AddSystem(CommandPublisher(bus, h.command_channel, period, armed=hardware.armed,
                                                   on_publish=latency.on_publish))
    publisher.set_name("iiwa_command_publisher")
    builder.Connect(commander.GetOutputPort("position"), publisher.GetInputPort("position"))
    builder.Connect(commander.GetOutputPort("publish"), publisher.GetInputPort("publish"))

    # The simulated station's ports (ports.py), without its ground truth.
    builder.ExportInput(commander.GetInputPort("camera_twist"), ports.CAMERA_TWIST)
    builder.ExportOutput(detector.GetOutputPort("features"), ports.FEATURES)
    builder.ExportOutput(detector.GetOutputPort("valid"), ports.FEATURES_VALID)
    builder.ExportOutput(to_images.color_image_output_port(), "camera.rgb_image")
    for name in ("marker_valid", "marker_pixel_counts", "frame_time", "frame_stamp", *detector.extra_outputs):
        builder.ExportOutput(detector.GetOutputPort(name), f"camera.{name}")
    builder.ExportOutput(inbox.GetOutputPort("iiwa_state"), "iiwa.state")
    builder.ExportOutput(inbox.GetOutputPort("torque_commanded"), "iiwa.torque")
    for name in ("desired_state", "joint_velocity_command", "task_scale", "requested_joint_speed_fraction"):
        builder.ExportOutput(commander.GetOutputPort(name), f"iiwa.{name}")
    # The link's own.
    builder.ExportOutput(commander.GetOutputPort("position"), "iiwa.position_command")
    builder.ExportOutput(inbox.GetOutputPort("link"), "hardware.link")
    builder.ExportOutput(inbox.GetOutputPort("frame_stamp"), "camera.image_stamp")
    builder.ExportOutput(inbox.GetOutputPort("capture_age"), "camera.capture_age")
    for name in ("mode", "hold_reason", "clamped"):
        builder.ExportOutput(commander.GetOutputPort(name), f"hardware.{name}")
    diagram = builder.Build()
    diagram.set_name("hardware_station")
    return HardwareStation(diagram=diagram, inbox=inbox, commander=commander, publisher=publisher, detector=detector,
                           control_plant=control_plant, camera_frame=arm.camera_frame, limits=limits, latency=latency,
                           watchdogs=limits_s, frame_rate_hz=s.camera.frame_rate_hz, q_nominal=q_nominal, bus=bus)


__all__ = ["CommandLatency", "GROUND_TRUTH_PORTS", "HardwareInterface", "HardwareStation", "Watchdogs",
           "build_hardware_station", "goal_posture", "watchdogs"]
