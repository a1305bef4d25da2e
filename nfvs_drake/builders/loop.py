"""The closed loop: a station and a servo controller joined by port name, plus loggers.

    station ─camera.features, camera.features_valid─► servo controller ─camera_twist─► station

:func:`build_loop` picks the station for ``scenario.robot.kind`` — or, with ``hardware=``,
the hardware-interface station (``hardware_station.py``: the same ports served by a real
robot and camera over LCM, without ground truth), as the manipulation course's
``MakeHardwareStation(hardware=True)`` does — and the servo controller
for ``scenario.controller``; it connects them only through the names of ``ports.py``, adds
one ``VectorLogSink`` for every logged signal, and re-exports the station's outputs and the
commanded twist (so monitors read ``loop.diagram.GetOutputPort("camera.true_features")``,
users ``loop.diagram.GetOutputPort("iiwa.state")`` and ``"servo.camera_twist"``).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput, Multiplexer, VectorLogSink

from ..kinds import CameraKind, FilterKind, RobotKind
from ..scenarios import Scenario, validate
from ..systems.feature_filter import FeatureKalmanFilter
from ..systems.log_record import LOG_RECORD_PORT, record_slices
from . import ports
from .free_flying_station import Station, build_free_flying_station
from .hardware_station import HardwareInterface, HardwareStation, build_hardware_station
from .iiwa_station import IiwaStation, build_iiwa_station
from .monitored_signals import MonitoredSample, MonitoredSignals
from .rendered_free_station import build_rendered_free_station
from .servo_controller import ServoController, build_servo_controller, frame_rate_of


@dataclasses.dataclass
class ServoLoop:
    """A built closed loop with typed handles to its parts and loggers."""

    diagram: Diagram
    station: Station  # FreeFlyingStation or IiwaStation
    servo: ServoController
    # log name (ports.LOGGED_SIGNALS) -> VectorLogSink, or RecordFieldLogger for a signal the
    # planner or controller logs in its log_record; both have FindLog(context).
    loggers: dict
    scenario: Scenario

    @property
    def planner(self):
        return self.servo.planner

    @property
    def controller(self):
        return self.servo.controller

    @property
    def hardware(self) -> bool:
        """Whether the station is the hardware interface (no ground truth)."""
        return isinstance(self.station, HardwareStation)

    @property
    def camera(self):
        """The analytic (ground-truth) camera system of the station (None on hardware)."""
        return self.station.camera

    @property
    def detector(self):
        """The rendered camera's marker detector, else None."""
        return self.station.detector

    def branch_log(self, context):
        """The NF controller's branch switches (BranchLog) in the root ``context``; None for a
        baseline controller."""
        return self.servo.branch_log(context)

    def monitored_signals(self) -> MonitoredSignals:
        """What the run monitor reads, from the exported ports: the planner's and controller's
        values from their log records (one evaluation of each per step, the loggers')."""
        d = self.diagram
        features, depths, pose = (d.GetOutputPort(n) for n in (ports.TRUE_FEATURES, ports.POINT_DEPTHS,
                                                                ports.CAMERA_POSE))
        planner, controller = d.GetOutputPort("planner.log_record"), d.GetOutputPort("controller.log_record")
        gamma_at = record_slices(self.controller.log_record_layout)["gamma"].start

        def read(root_context) -> MonitoredSample:
            return MonitoredSample(features.Eval(root_context), depths.Eval(root_context).tolist(),
                                   planner.Eval(root_context),
                                   lambda: float(controller.Eval(root_context)[gamma_at]),
                                   lambda: pose.Eval(root_context))

        return MonitoredSignals(read, record_slices(self.planner.log_record_layout))


def build_station(scenario: Scenario, *, hardware: HardwareInterface | None = None, meshcat=None,
                  record_every: int = 0) -> Station | HardwareStation:
    """The station for ``scenario.robot.kind`` and ``camera.kind``; with ``hardware`` (a
    :class:`~nfvs_drake.builders.hardware_station.HardwareInterface`), the hardware-interface
    station of an iiwa scenario instead. ``meshcat`` and ``record_every`` apply to the
    simulated stations that render (the ideal free-flying camera has no geometry to show and
    no frames)."""
    if hardware is not None:
        if scenario.robot.kind != RobotKind.IIWA:
            raise ValueError(f"the hardware station drives a KUKA iiwa; scenario '{scenario.name}' has robot.kind "
                             f"'{scenario.robot.kind}' (use robot.kind: iiwa)")
        return build_hardware_station(scenario, hardware)
    if scenario.robot.kind == RobotKind.IIWA:
        return build_iiwa_station(scenario, meshcat=meshcat, record_every=record_every)
    if scenario.camera.kind == CameraKind.RENDERED:
        return build_rendered_free_station(scenario, meshcat=meshcat, record_every=record_every)
    return build_free_flying_station(scenario)


def logged_signals(station: Station | HardwareStation) -> list[tuple[str, str, str]]:
    """The signals a loop with ``station`` logs (see ``ports.py``)."""
    if isinstance(station, HardwareStation):  # the servo's, without ground truth, and the link's
        return [entry for entry in ports.LOGGED_SIGNALS if entry[1] == "servo"] + ports.HARDWARE_LOGGED_SIGNALS
    signals = list(ports.LOGGED_SIGNALS)
    if isinstance(station, IiwaStation):
        signals += ports.ARM_LOGGED_SIGNALS
    if station.detector is not None:
        signals += ports.DETECTOR_LOGGED_SIGNALS
    elif station.frame_rate_hz is not None:  # a sampled ideal camera: what it measured (with its noise)
        signals += ports.SAMPLED_LOGGED_SIGNALS
    return signals


def make_feature_filter(s: Scenario) -> FeatureKalmanFilter:
    """The scenario's FeatureKalmanFilter (``measurement_filter.kind: kalman``), named ``feature_filter``."""
    f = s.measurement_filter
    feature_filter = FeatureKalmanFilter(s.A_estimated(), np.asarray(s.target.points)[:, :2], s.camera.frame_rate_hz,
                                         f.process_noise_px2_per_s, f.measurement_noise_px)
    feature_filter.set_name("feature_filter")
    return feature_filter


def insert_measurement_filter(builder: DiagramBuilder, s: Scenario, features, valid, servo_sys):
    """camera ─► FeatureKalmanFilter ─► servo when ``s.measurement_filter.kind`` is ``kalman``
    (driven by the servo's commanded twist, exported as ``filter.features``); returns the
    (features, valid) output ports the servo reads."""
    if s.measurement_filter.kind != FilterKind.KALMAN:
        return features, valid
    feature_filter = builder.AddSystem(make_feature_filter(s))
    builder.Connect(features, feature_filter.GetInputPort("features"))
    builder.Connect(valid, feature_filter.GetInputPort("valid"))
    builder.Connect(servo_sys.GetOutputPort(ports.SERVO_CAMERA_TWIST), feature_filter.GetInputPort("camera_twist"))
    builder.ExportOutput(feature_filter.GetOutputPort("features"), "filter.features")
    return feature_filter.GetOutputPort("features"), feature_filter.GetOutputPort("valid")


def build_loop(scenario: Scenario, *, hardware: HardwareInterface | None = None, log: bool = True, meshcat=None,
               record_every: int = 0, fused_servo: bool = True) -> ServoLoop:
    """The closed loop of the module docstring. ``hardware``: on the hardware-interface
    station (:func:`build_station`; the servo then compares each frame with Υ_d at its capture
    time, ``camera.image_stamp`` and ``camera.capture_age``, and logs every control period);
    ``log``: add the loggers (every integrator step when ``scenario.log_period_s`` is 0);
    ``meshcat`` / ``record_every``: see :func:`build_station`; ``fused_servo``: on hardware,
    the NF servo as one system (``build_servo_controller``'s ``fused``: the same commands) —
    False for the modular servo diagram."""
    s = validate(scenario)
    builder = DiagramBuilder()
    station = build_station(s, hardware=hardware, meshcat=meshcat, record_every=record_every)
    if hardware is not None:
        servo = build_servo_controller(s, capture_period_s=s.hardware.command_period_s, fused=fused_servo)
    else:
        servo = build_servo_controller(s, frame_rate_hz=frame_rate_of(s))
    station_sys = builder.AddSystem(station.diagram)
    servo_sys = builder.AddSystem(servo.diagram)
    features, valid = station_sys.GetOutputPort(ports.FEATURES), station_sys.GetOutputPort(ports.FEATURES_VALID)
    features, valid = insert_measurement_filter(builder, s, features, valid, servo_sys)
    builder.Connect(features, servo_sys.GetInputPort(ports.SERVO_FEATURES))
    builder.Connect(valid, servo_sys.GetInputPort(ports.SERVO_FEATURES_VALID))
    if servo_sys.HasInputPort(ports.SERVO_POINT_DEPTHS) and hardware is not None:
        raise ValueError("IBVS with the true point depths needs the simulator's ground truth; on hardware use "
                         "the estimated depths (baseline.ibvs_depth)")
    if servo_sys.HasInputPort(ports.SERVO_POINT_DEPTHS):  # IBVS with true depths: a ground-truth check
        builder.Connect(station_sys.GetOutputPort(ports.POINT_DEPTHS), servo_sys.GetInputPort(ports.SERVO_POINT_DEPTHS))
    builder.Connect(servo_sys.GetOutputPort(ports.SERVO_CAMERA_TWIST), station_sys.GetInputPort(ports.CAMERA_TWIST))
    if hardware is not None:  # a real camera's frame is tens of ms old when it arrives
        builder.Connect(station_sys.GetOutputPort("camera.image_stamp"), servo_sys.GetInputPort("frame_stamp"))
        builder.Connect(station_sys.GetOutputPort("camera.capture_age"), servo_sys.GetInputPort("capture_age"))
    # Re-export the station's outputs under their own names (camera.*, iiwa.*) and the
    # commanded twist as servo.camera_twist; the servo's diagnostics reach the loggers directly.
    for i in range(station_sys.num_output_ports()):
        port = station_sys.get_output_port(i)
        builder.ExportOutput(port, port.get_name())
    builder.ExportOutput(servo_sys.GetOutputPort(ports.SERVO_CAMERA_TWIST), "servo.camera_twist")
    for name in ports.MONITORED_SERVO_OUTPUTS:  # what the run monitor watches
        builder.ExportOutput(servo_sys.GetOutputPort(name), name)
    owners = {"station": station_sys, "servo": servo_sys}
    loggers = {}
    if log:
        loggers = add_loggers(builder, logged_signals(station), owners, servo,
                              s.hardware.command_period_s if hardware is not None else s.log_period_s)
    diagram = builder.Build()
    diagram.set_name(f"hardware_{s.name}" if hardware is not None else f"{s.robot.kind}_{s.name}")
    return ServoLoop(diagram=diagram, station=station, servo=servo, loggers=loggers, scenario=s)


class RecordFieldLog:
    """One signal's view of a ``log_record`` sink's log: ``sample_times()``, ``data()``."""

    def __init__(self, log, rows: slice):
        self._log, self._rows = log, rows

    def sample_times(self):
        return self._log.sample_times()

    def data(self):
        return self._log.data()[self._rows]

    def num_samples(self) -> int:
        return self._log.num_samples()


class RecordFieldLogger:
    """What ``ServoLoop.loggers[name]`` holds for a signal logged inside a system's
    ``log_record`` (one sink for all of them): ``FindLog(context)`` like a VectorLogSink's."""

    def __init__(self, sink: VectorLogSink, rows: slice):
        self.sink, self.rows = sink, rows

    def FindLog(self, context) -> RecordFieldLog:
        return RecordFieldLog(self.sink.FindLog(context), self.rows)


def add_loggers(builder, signals, owners, servo: ServoController, period: float) -> dict:
    """Every logged signal in one sink: the signals' ports (a servo signal its planner or
    controller holds in its ``log_record`` through that record) joined by one Multiplexer (C++),
    logged by one VectorLogSink — one publish per log time, not one per signal — and split
    into the signals' names (RecordFieldLogger: the same samples as a sink per signal)."""
    records = {}
    for prefix, system in (("planner", servo.planner), ("controller", servo.controller)):
        for field, rows in record_slices(getattr(system, "log_record_layout", [])).items():
            records[f"{prefix}.{field}"] = (prefix, rows)
    inputs, offsets, rows_of = [], {}, {}  # the Multiplexer's input ports; each one's first row in its output
    for name, owner, port in signals:
        if owner == "servo" and port in records:
            prefix, rows = records[port]
            out = owners["servo"].GetOutputPort(f"{prefix}.{LOG_RECORD_PORT}")
        else:
            out = owners[owner].GetOutputPort(port)
            rows = slice(0, out.size())
        key = (out.get_system().get_name(), out.get_name())
        if key not in offsets:
            offsets[key] = sum(p.size() for p in inputs)
            inputs.append(out)
        rows_of[name] = slice(offsets[key] + rows.start, offsets[key] + rows.stop)
    if not inputs:
        return {}
    mux = builder.AddSystem(Multiplexer([port.size() for port in inputs]))
    mux.set_name("logged_signals")
    for k, port in enumerate(inputs):
        builder.Connect(port, mux.get_input_port(k))
    sink = LogVectorOutput(mux.get_output_port(0), builder, period)
    sink.set_name("log_signals")
    return {name: RecordFieldLogger(sink, rows) for name, rows in rows_of.items()}


__all__ = ["RecordFieldLogger", "ServoLoop", "add_loggers", "build_loop", "build_station", "insert_measurement_filter",
           "logged_signals", "make_feature_filter"]
