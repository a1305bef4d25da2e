"""The fused free-flying loops: :class:`~nfvs_drake.systems.FreeFlyingServoLoop` (camera,
planner and NF controller in one LeafSystem) and :class:`~nfvs_drake.systems.FreeFlyingBaselineLoop`
(camera and a baseline law: IBVS, PBVS, 2.5D), with the ports and loggers of ``build_loop``.

    FreeFlying*Loop ─► camera.* (features_valid included), planner.*, controller.*, servo.camera_twist
                       log_record ─► one VectorLogSink

:func:`build_run_loop` is what :func:`~nfvs_drake.runs.run` builds by default: a fused loop
for a scenario one stands for (:func:`fused_loop_applies`: free-flying, ideal camera —
continuous, or sampled at its frame rate with pixel noise, a lens, a tag board's fit and tag
dropout —, a controller that needs no ground truth; the Kalman feature filter too),
``build_loop``
otherwise. Both give the same trajectories and logs (``tests/systems/test_fused_loop.py``
compares them sample for sample); the fused one costs one Python call per derivative
evaluation (NF: one compiled call inside it), the modular one about ten. Use ``run(scenario,
build=build_loop)`` for the modular diagram (its systems' own contexts, ports and events).
"""

from __future__ import annotations

import dataclasses

from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from ..kinds import CameraKind, ControllerKind, FilterKind, IbvsDepth, RobotKind
from ..scenarios import Scenario, validate
from ..systems import CameraKinematics, FreeFlyingBaselineLoop, FreeFlyingServoLoop
from ..systems.log_record import record_slices
from . import ports
from .free_flying_station import ideal_camera_measurement, make_free_camera
from .loop import RecordFieldLogger, build_loop, make_feature_filter
from .monitored_signals import MonitoredSample, MonitoredSignals
from .servo_controller import frame_rate_of, make_controller, make_planner


@dataclasses.dataclass
class FusedServoLoop:
    """A built fused loop: the Diagram, its one servo-loop system, the planner, controller and
    camera whose methods it computes with (libraries, not in the Diagram) and the loggers
    (``loggers[name].FindLog(context)`` as for :class:`~nfvs_drake.builders.ServoLoop`)."""

    diagram: Diagram
    system: FreeFlyingServoLoop | FreeFlyingBaselineLoop
    loggers: dict
    scenario: Scenario
    station = None  # no separate station: the camera is inside ``system``
    detector = None  # an ideal camera
    record_port_name = "loop.log_record"  # every logged signal in one vector (record_layout)

    @property
    def record_layout(self) -> list[tuple[str, int]]:
        """(field, size) of ``loop.log_record``: the log names of the camera signals and the
        applied twist, ``planner.<port>`` / ``controller.<port>`` for the two records."""
        return self.system.log_layout

    @property
    def planner(self):
        return self.system.planner

    @property
    def controller(self):
        return self.system.controller

    @property
    def camera(self) -> CameraKinematics:
        return self.system.camera

    def branch_log(self, context):
        """The controller's branch switches (BranchLog) in the root ``context``; None for a
        baseline (no branch is tracked)."""
        return self.system.FindLog(context)

    def monitored_signals(self) -> MonitoredSignals:
        """What the run monitor reads, from the one record (the value its sink logs)."""
        rows = record_slices(self.record_layout)
        record = self.diagram.GetOutputPort(self.record_port_name)
        features, depths, pose = rows["features"], rows["point_depths"], rows["camera_pose"]
        gamma_at = rows["controller.gamma"].start

        def read(root_context) -> MonitoredSample:
            rec = record.Eval(root_context)
            return MonitoredSample(rec[features], rec[depths].tolist(), rec, lambda: float(rec[gamma_at]),
                                   lambda: rec[pose])

        planner_fields = {k[len("planner."):]: v for k, v in rows.items() if k.startswith("planner.")}
        return MonitoredSignals(read, planner_fields)


def fused_loop_applies(scenario: Scenario) -> bool:
    """Whether a fused loop stands for the scenario's loop: a free-flying ideal camera
    (continuous, or sampled: noise, a lens, a tag board's corners with tag dropout — an invalid
    frame held and the camera stopped, as the modular hold does), and the NF controller
    (:class:`~nfvs_drake.systems.FreeFlyingServoLoop`) or a baseline —
    IBVS, PBVS, 2.5D — whose law needs no ground truth
    (:class:`~nfvs_drake.systems.FreeFlyingBaselineLoop`; not IBVS with the true depths), which
    both with or without the Kalman feature filter."""
    s = scenario
    camera = s.robot.kind == RobotKind.FREE_FLYING and s.camera.kind == CameraKind.IDEAL
    filtered = s.measurement_filter.kind != FilterKind.NONE
    if s.controller == ControllerKind.NF:  # the Kalman filter needs a sampled camera's frames
        return camera and (not filtered or frame_rate_of(s) is not None)
    # A board's frame can be invalid (dropped tags, a noisy fit refused): both fused loops hold
    # the last valid frame and stop the camera, as the modular hold and TwistHold do (the
    # baselines' filter then predicts only).
    ground_truth = s.controller == ControllerKind.IBVS and s.baseline.ibvs_depth == IbvsDepth.TRUE
    return camera and not ground_truth


def build_fused_loop(scenario: Scenario, *, log: bool = True) -> FusedServoLoop:
    """The fused loop of the module docstring (``log``: add the sink, every step when
    ``scenario.log_period_s`` is 0). Raises ValueError for a scenario it does not stand for."""
    s = validate(scenario)
    if not fused_loop_applies(s):
        raise ValueError(f"scenario '{s.name}': a fused loop stands only for a free-flying ideal camera and a "
                         "controller that needs no ground truth; build it with "
                         "build_loop")
    return _fused_loop(s, log)


def _fused_loop(s: Scenario, log: bool) -> FusedServoLoop:
    """build_fused_loop for a validated scenario it stands for."""
    camera = make_free_camera(s)  # the free-flying station's camera, used as a library
    builder = DiagramBuilder()
    rate = frame_rate_of(s)  # a sampled camera (frames, noise), else None
    measurement = ideal_camera_measurement(s) if rate else None
    feature_filter = make_feature_filter(s) if s.measurement_filter.kind == FilterKind.KALMAN else None
    if s.controller == ControllerKind.NF:
        system = builder.AddSystem(FreeFlyingServoLoop(camera, make_planner(s), make_controller(s), rate, measurement,
                                                       feature_filter))
    else:
        system = builder.AddSystem(FreeFlyingBaselineLoop(camera, make_planner(s), make_controller(s), rate, measurement,
                                                          feature_filter))
    system.set_name("free_flying_servo_loop" if s.controller == ControllerKind.NF else "free_flying_baseline_loop")
    for i in range(system.num_output_ports()):
        port = system.get_output_port(i)
        builder.ExportOutput(port, FusedServoLoop.record_port_name if port.get_name() == "log_record"
                             else port.get_name())
    loggers = {}
    if log:
        sink = LogVectorOutput(system.GetOutputPort("log_record"), builder, s.log_period_s)
        sink.set_name("log_loop_record")
        rows = record_slices(system.log_layout)
        for name, _owner, port in logged_signals_of_fused(sampled=rate is not None):
            loggers[name] = RecordFieldLogger(sink, rows[port])
    diagram = builder.Build()
    diagram.set_name(f"{s.robot.kind}_{s.name}_fused")
    return FusedServoLoop(diagram=diagram, system=system, loggers=loggers, scenario=s)


def logged_signals_of_fused(sampled: bool):
    """The modular loop's ``logged_signals`` for this camera (``ports.LOGGED_SIGNALS``, and
    ``ports.SAMPLED_LOGGED_SIGNALS`` when sampled), each with its field of the fused record."""
    fields = {ports.TRUE_FEATURES: "features", ports.CAMERA_POSE: "camera_pose", ports.POINT_DEPTHS: "point_depths",
              ports.SERVO_CAMERA_TWIST: "applied_camera_twist", ports.FEATURES: "measured_features"}
    signals = ports.LOGGED_SIGNALS + (ports.SAMPLED_LOGGED_SIGNALS if sampled else [])
    return [(name, owner, fields.get(port, port)) for name, owner, port in signals]


def build_run_loop(scenario: Scenario, **kwargs):
    """The loop :func:`~nfvs_drake.runs.run` simulates: the fused loop when it applies (and no
    Meshcat view or frame recording is asked for), else :func:`build_loop`."""
    s = validate(scenario)  # once for the fused loop; build_loop validates again
    if not kwargs and fused_loop_applies(s):
        return _fused_loop(s, log=True)
    return build_loop(s, **kwargs)


__all__ = ["FusedServoLoop", "build_fused_loop", "build_run_loop", "fused_loop_applies"]
