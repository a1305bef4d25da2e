"""Builder of the eye-in-hand loop on a KUKA LBR iiwa 14 (camera on ``iiwa_link_7``).

    ArmCamera(plant) ─features─► planner, controller ─camera_twist─► CameraTwistToJointVelocity
        ─desired_state─► InverseDynamicsController ─generalized_force─► MultibodyPlant (iiwa)

The plant is continuous (``time_step = 0``) with full rigid-body dynamics (masses,
inertias, reflected rotor inertia); Drake's ``InverseDynamicsController`` (computed torque
+ PD, gains ``robot.kp``/``robot.kd``) tracks the joint reference produced every
``robot.control_period_s`` from the commanded camera twist. The initial posture comes from
inverse kinematics of the scenario's initial camera pose (seeded by the goal posture, so
the arm starts on the branch it ends on).
"""

from __future__ import annotations

import numpy as np
from pydrake.geometry import Box, Cylinder
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.systems.controllers import InverseDynamicsController
from pydrake.systems.framework import DiagramBuilder

from .camera_pose_ik import UnreachablePoseError, solve_camera_pose
from .marker_detection import MarkerDetector
from .rendering import add_rgbd_sensor
from .free_flying_diagram import (LOGGED_SIGNALS, ServoLoop, add_loggers, connect_true_depths, make_controller,
                                  make_planner)
from .robot_model import ArmHandles, add_iiwa, joint_limits
from .scenario import Scenario, ScenarioError, validate
from .systems import ArmCamera, CameraTwistToJointVelocity
from .systems.marker_feature_detector import FrameSampleHold, MarkerFeatureDetector, TwistHold

ARM_LOGGED_SIGNALS = [
    ("joint_state", "plant_state", "state"),
    ("joint_torque", "arm_controller", "generalized_force"),
    ("joint_desired_state", "twist_to_joint", "desired_state"),
    ("task_scale", "twist_to_joint", "task_scale"),
    ("requested_joint_speed_fraction", "twist_to_joint", "requested_joint_speed_fraction"),
    ("realised_camera_twist", "camera", "camera_twist"),
]

DETECTOR_LOGGED_SIGNALS = [
    ("measured_features", "detector", "features"),
    ("features_valid", "detector", "valid"),
    ("marker_valid", "detector", "marker_valid"),
    ("marker_pixel_counts", "detector", "marker_pixel_counts"),
]

# Target board: white plate under the points, one coloured disc per point (RGB 0..1).
MARKER_COLORS = [(0.9, 0.1, 0.1), (0.1, 0.75, 0.1), (0.1, 0.2, 0.95), (0.95, 0.85, 0.1)]
BOARD_MARGIN_M = 0.03


def add_target_board(plant: MultibodyPlant, s: Scenario, marker_radius_m: float | None = None):
    """Visual geometry of the planar target: a white board and 4 coloured discs whose centres
    are the target points (for Meshcat and for rendering)."""
    X_WT = s.target.pose.GetDeterministicValue()
    pts = np.asarray(s.target.points, dtype=float)
    lo, hi = pts[:, :2].min(axis=0) - BOARD_MARGIN_M, pts[:, :2].max(axis=0) + BOARD_MARGIN_M
    centre = np.r_[(lo + hi) / 2, -0.0025]
    world = plant.world_body()
    plant.RegisterVisualGeometry(world, X_WT.multiply(RigidTransform(centre)), Box(*(hi - lo), 0.005), "target_board",
                                 np.array([0.95, 0.95, 0.95, 1.0]))
    marker_radius_m = s.target.marker_radius_m if marker_radius_m is None else marker_radius_m
    for i, (p, rgb) in enumerate(zip(pts, MARKER_COLORS)):
        plant.RegisterVisualGeometry(world, X_WT.multiply(RigidTransform(p + [0, 0, 0.0001])),
                                     Cylinder(marker_radius_m, 0.0002), f"target_marker_{i + 1}", np.array([*rgb, 1.0]))


def _camera_visual(plant: MultibodyPlant, arm: ArmHandles):
    body = arm.link7.body()
    X_BC = arm.camera_frame.GetFixedPoseInBodyFrame()
    plant.RegisterVisualGeometry(body, X_BC.multiply(RigidTransform([0, 0, -0.03])), Box(0.05, 0.04, 0.05),
                                 "camera_housing", np.array([0.1, 0.1, 0.12, 1.0]))


def initial_posture(s: Scenario, control_plant: MultibodyPlant, arm: ArmHandles):
    """(q_goal, q_initial) by inverse kinematics; ScenarioError when a pose is unreachable."""
    lim = joint_limits(control_plant, arm.model)
    margin = s.robot.joint_limit_margin_rad
    try:
        q_goal = solve_camera_pose(control_plant, arm.camera_frame, s.X_WG(), lim, np.radians(s.robot.ik_seed_deg),
                                   margin_rad=2 * margin, label="goal camera")
        q0 = solve_camera_pose(control_plant, arm.camera_frame, s.X_WC_initial(), lim, q_goal,
                               margin_rad=2 * margin, label="initial camera")
    except UnreachablePoseError as err:
        raise ScenarioError(f"scenario '{s.name}': {err}") from None
    return q_goal, q0


def make_arm_plants(s: Scenario, builder: DiagramBuilder | None = None):
    """(plant, scene_graph, arm) in ``builder`` (with the target board) and a separate
    finalised control plant (control_plant, control_arm) for the controllers."""
    X_L7C = s.robot.camera_mount.GetDeterministicValue()
    kwargs = dict(model_url=s.robot.model_url, X_L7C=X_L7C, extra_packages=dict(s.robot.packages))
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
    arm = add_iiwa(plant, **kwargs)
    add_target_board(plant, s)
    _camera_visual(plant, arm)
    plant.Finalize()
    control_plant = MultibodyPlant(0.0)
    control_arm = add_iiwa(control_plant, **kwargs)
    control_plant.Finalize()
    return plant, scene_graph, arm, control_plant, control_arm


def build_iiwa_loop(scenario: Scenario, *, log: bool = True, meshcat=None, record_every: int = 0) -> ServoLoop:
    """The eye-in-hand loop of the module docstring. ``meshcat``: an optional
    ``pydrake.geometry.Meshcat`` to which a ``MeshcatVisualizer`` publishes.

    With ``camera.kind: rendered`` the planner and controller see only what an RgbdSensor
    on the camera frame renders (512×512 by default) and MarkerFeatureDetector measures at
    ``camera.frame_rate_hz``; a TwistHold zeroes the commanded twist while a marker is
    missing, and the controller's Υ_d is sampled at the frame times (FrameSampleHold) so
    each frame is compared with the desired pose of its own instant. The analytic ArmCamera stays in the diagram as ground truth for metrics.
    ``record_every`` > 0 keeps every n-th camera frame for videos."""
    s = validate(scenario)
    builder = DiagramBuilder()
    plant, scene_graph, arm, control_plant, control_arm = make_arm_plants(s, builder)
    plant.set_name("iiwa_plant")
    q_goal, q0 = initial_posture(s, control_plant, control_arm)
    plant.SetDefaultPositions(arm.model, q0)
    limits = joint_limits(control_plant, control_arm.model)

    planner = builder.AddSystem(make_planner(s))
    controller = builder.AddSystem(make_controller(s))
    body = arm.link7.body()
    X_BC = arm.camera_frame.GetFixedPoseInBodyFrame()
    camera = builder.AddSystem(ArmCamera(s.A(), s.target_points_world(), body.index(), X_BC))
    camera.set_name("camera")
    r = s.robot
    twist_to_joint = builder.AddSystem(CameraTwistToJointVelocity(
        control_plant, control_arm.camera_frame, limits, q0, period_s=r.control_period_s,
        velocity_fraction=r.joint_velocity_fraction, margin_rad=r.joint_limit_margin_rad, q_nominal=q_goal,
        posture_gain=r.posture_gain))
    twist_to_joint.set_name("twist_to_joint_velocity")
    n = control_plant.num_positions()
    arm_controller = builder.AddSystem(InverseDynamicsController(
        control_plant, kp=np.full(n, r.kp), ki=np.zeros(n), kd=np.full(n, r.kd), has_reference_acceleration=True))
    arm_controller.set_name("iiwa_controller")

    builder.Connect(plant.get_body_poses_output_port(), camera.GetInputPort("body_poses"))
    builder.Connect(plant.get_body_spatial_velocities_output_port(), camera.GetInputPort("body_spatial_velocities"))
    extras = {}
    if s.camera.kind == "rendered":
        sensor = add_rgbd_sensor(builder, scene_graph, plant.GetBodyFrameIdOrThrow(body.index()), X_BC, s.A(),
                                 s.camera.width, s.camera.height)
        detector = builder.AddSystem(MarkerFeatureDetector(MarkerDetector(MARKER_COLORS), s.camera.frame_rate_hz,
                                                           s.initial_features(), record_every=record_every))
        detector.set_name("marker_detector")
        hold = builder.AddSystem(TwistHold())
        hold.set_name("twist_hold")
        builder.Connect(sensor.color_image_output_port(), detector.GetInputPort("color_image"))
        features_port = detector.GetOutputPort("features")
        builder.Connect(controller.GetOutputPort("camera_twist"), hold.GetInputPort("camera_twist"))
        builder.Connect(detector.GetOutputPort("valid"), hold.GetInputPort("valid"))
        twist_port = hold.GetOutputPort("camera_twist")
        sync = builder.AddSystem(FrameSampleHold(6, s.camera.frame_rate_hz))
        sync.set_name("upsilon_d_at_frame")
        builder.Connect(planner.GetOutputPort("upsilon_d"), sync.GetInputPort("u"))
        upsilon_d_port = sync.GetOutputPort("y")
        extras.update(sensor=sensor, detector=detector, twist_hold=hold, upsilon_d_sync=sync)
    else:
        features_port = camera.GetOutputPort("features")
        twist_port = controller.GetOutputPort("camera_twist")
        upsilon_d_port = planner.GetOutputPort("upsilon_d")
    builder.Connect(features_port, planner.GetInputPort("features"))
    builder.Connect(features_port, controller.GetInputPort("features"))
    builder.Connect(upsilon_d_port, controller.GetInputPort("upsilon_d"))
    builder.Connect(planner.GetOutputPort("upsilon_d_dot"), controller.GetInputPort("upsilon_d_dot"))
    builder.Connect(twist_port, twist_to_joint.GetInputPort("camera_twist"))
    connect_true_depths(builder, camera, controller)
    builder.Connect(twist_to_joint.GetOutputPort("desired_state"), arm_controller.get_input_port_desired_state())
    builder.Connect(twist_to_joint.GetOutputPort("desired_acceleration"),
                    arm_controller.get_input_port_desired_acceleration())
    builder.Connect(plant.get_state_output_port(arm.model), arm_controller.get_input_port_estimated_state())
    builder.Connect(arm_controller.get_output_port_control(), plant.get_actuation_input_port(arm.model))
    # Exported ports (hardware-station style) for users wiring against names.
    builder.ExportOutput(plant.get_state_output_port(arm.model), "iiwa.state")
    builder.ExportOutput(camera.GetOutputPort("features"), "camera.features")
    builder.ExportOutput(controller.GetOutputPort("camera_twist"), "controller.camera_twist")
    if "detector" in extras:
        builder.ExportOutput(extras["sensor"].color_image_output_port(), "camera.rgb_image")
        builder.ExportOutput(extras["detector"].GetOutputPort("features"), "detector.features")
        builder.ExportOutput(extras["detector"].GetOutputPort("valid"), "detector.valid")

    plant_state = _PortOwner(plant.get_state_output_port(arm.model))
    systems = {"camera": camera, "planner": planner, "controller": controller, "twist_to_joint": twist_to_joint,
               "arm_controller": _PortOwner(arm_controller.get_output_port_control(), "generalized_force"),
               "plant_state": plant_state}
    signals = LOGGED_SIGNALS + ARM_LOGGED_SIGNALS
    if "detector" in extras:
        systems["detector"] = extras["detector"]
        signals = signals + DETECTOR_LOGGED_SIGNALS
    loggers = add_loggers(builder, systems, s.log_period_s, signals) if log else {}
    if meshcat is not None:
        from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams
        MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat, MeshcatVisualizerParams(publish_period=1 / 30))
    diagram = builder.Build()
    diagram.set_name(f"iiwa_{s.name}")
    return ServoLoop(diagram=diagram, planner=planner, controller=controller, camera=camera, loggers=loggers,
                     scenario=s, extras={**extras, "plant": plant, "scene_graph": scene_graph, "arm": arm,
                                         "control_plant": control_plant, "twist_to_joint": twist_to_joint,
                                         "arm_controller": arm_controller, "limits": limits, "q_goal": q_goal,
                                         "q_initial": q0})


class _PortOwner:
    """Adapter so :func:`add_loggers` can log a port that is not looked up by name."""

    def __init__(self, port, name: str = "state"):
        self._port, self._name = port, name

    def GetOutputPort(self, name):
        return self._port


__all__ = ["ARM_LOGGED_SIGNALS", "MARKER_COLORS", "add_target_board", "build_iiwa_loop", "initial_posture",
           "make_arm_plants"]
