"""The servo controller against the hardware-interface station, joined by port name as in ``loop.py``.

    hardware station ─camera.features, camera.features_valid─► [filter] ─► servo controller
         ▲                                                                       │
         └──────────────────────────── camera_twist ◄────────────────────────────┘

The servo controller is the one :func:`~nfvs_drake.builders.loop.build_loop` uses (same
planner, controller and time scaling), fed by what the camera driver's images show; each
frame is compared with Υ_d at its capture time (``camera.image_stamp``, ``camera.capture_age``:
a real camera's frame is tens of ms old when it arrives). Logged
every control period: the servo's signals, what the camera measured (``measured_features``,
``features_valid``, ``frame_stamp``), the arm (``joint_state``, ``joint_position_command``)
and the link (``link``, ``mode``, ``hold_reason``).
"""

from __future__ import annotations

import dataclasses

from pydrake.systems.framework import Diagram, DiagramBuilder

from ..scenarios import Scenario, validate
from . import ports
from .hardware_station import HardwareStation, build_hardware_station
from .loop import add_loggers, insert_measurement_filter
from .servo_controller import ServoController, build_servo_controller

HARDWARE_LOGGED_SIGNALS = [
    ("measured_features", "station", ports.FEATURES),
    ("features_valid", "station", ports.FEATURES_VALID),
    ("marker_valid", "station", "camera.marker_valid"),
    ("frame_stamp", "station", "camera.frame_stamp"),
    ("joint_state", "station", "iiwa.state"),
    ("joint_position_command", "station", "iiwa.position_command"),
    ("link", "station", "hardware.link"),
    ("mode", "station", "hardware.mode"),
    ("hold_reason", "station", "hardware.hold_reason"),
]
# The servo's logged signals (ports.LOGGED_SIGNALS without the station's ground truth).
SERVO_LOGGED_SIGNALS = [entry for entry in ports.LOGGED_SIGNALS if entry[1] == "servo"]


@dataclasses.dataclass
class HardwareLoop:
    """A built hardware loop with handles (the ServoLoop's, without ground truth)."""

    diagram: Diagram
    station: HardwareStation
    servo: ServoController
    loggers: dict
    scenario: Scenario

    @property
    def planner(self):
        return self.servo.planner

    @property
    def controller(self):
        return self.servo.controller

    @property
    def detector(self):
        return self.station.detector

    def branch_log(self, context):
        return self.controller.FindLog(context) if hasattr(self.controller, "FindLog") else None


def build_hardware_loop(scenario: Scenario, lcm, *, clock, armed: bool) -> HardwareLoop:
    """The loop of the module docstring on ``lcm`` (see :func:`build_hardware_station`)."""
    s = validate(scenario)
    builder = DiagramBuilder()
    station = build_hardware_station(s, lcm, clock=clock, armed=armed)
    servo = build_servo_controller(s, capture_period_s=s.hardware.command_period_s)
    station_sys = builder.AddSystem(station.diagram)
    servo_sys = builder.AddSystem(servo.diagram)
    features, valid = insert_measurement_filter(builder, s, station_sys.GetOutputPort(ports.FEATURES),
                                                station_sys.GetOutputPort(ports.FEATURES_VALID), servo_sys)
    builder.Connect(features, servo_sys.GetInputPort(ports.SERVO_FEATURES))
    builder.Connect(valid, servo_sys.GetInputPort(ports.SERVO_FEATURES_VALID))
    builder.Connect(servo_sys.GetOutputPort(ports.SERVO_CAMERA_TWIST), station_sys.GetInputPort(ports.CAMERA_TWIST))
    builder.Connect(station_sys.GetOutputPort("camera.image_stamp"), servo_sys.GetInputPort("frame_stamp"))
    builder.Connect(station_sys.GetOutputPort("camera.capture_age"), servo_sys.GetInputPort("capture_age"))
    for i in range(station_sys.num_output_ports()):
        port = station_sys.get_output_port(i)
        builder.ExportOutput(port, port.get_name())
    builder.ExportOutput(servo_sys.GetOutputPort(ports.SERVO_CAMERA_TWIST), "servo.camera_twist")
    owners = {"station": station_sys, "servo": servo_sys}
    loggers = add_loggers(builder, SERVO_LOGGED_SIGNALS + HARDWARE_LOGGED_SIGNALS, owners, servo,
                          s.hardware.command_period_s)
    diagram = builder.Build()
    diagram.set_name(f"hardware_{s.name}")
    return HardwareLoop(diagram=diagram, station=station, servo=servo, loggers=loggers, scenario=s)


__all__ = ["HARDWARE_LOGGED_SIGNALS", "HardwareLoop", "build_hardware_loop"]
