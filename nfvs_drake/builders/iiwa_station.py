"""The iiwa station: the camera on a simulated KUKA LBR iiwa 14 (eye-in-hand).

    camera_twist ─► CameraTwistToJointVelocity ─desired_state─► InverseDynamicsController
        ─generalized_force─► MultibodyPlant (iiwa) ─body_poses─► ArmCamera (ground truth)
                                                  └─► RgbdSensor ─► [LensWarp] ─► MarkerFeatureDetector
                                                      (rendered camera only: rendered_camera.py)

The plant is continuous (``time_step = 0``) with full rigid-body dynamics (masses,
inertias, reflected rotor inertia); Drake's ``InverseDynamicsController`` (computed torque
+ PD, gains ``robot.kp``/``robot.kd``) tracks the joint reference produced every
``robot.control_period_s`` from the commanded camera twist. The initial posture comes from
inverse kinematics of the scenario's initial camera pose (seeded by the goal posture, so
the arm starts on the branch it ends on).

With ``camera.kind: rendered``, ``camera.features`` are what MarkerFeatureDetector measures in
the RgbdSensor's frames at ``camera.frame_rate_hz`` (held between frames) — the coloured
markers, or the AprilTag board's outer corners fitted to every detected corner — and
``camera.features_valid`` says whether they were measured; otherwise both come from the
analytic ArmCamera (through the measurement chain when sampled). Ports: see ``ports.py``.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.geometry import MeshcatVisualizer, MeshcatVisualizerParams, SceneGraph
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.controllers import InverseDynamicsController
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.sensors import RgbdSensor

from ..kinds import CameraKind
from ..robot.iiwa_model import ArmHandles, JointLimits, joint_limits
from ..scenarios import Scenario, validate
from ..systems import ArmCamera, CameraTwistToJointVelocity
from . import ports
from .arm_plant import initial_posture, make_arm_plants
from .free_flying_station import Station, ideal_measured_features
from .rendered_camera import add_rendered_camera


@dataclasses.dataclass(kw_only=True)
class IiwaStation(Station):
    """The iiwa station's Diagram and handles."""

    camera: ArmCamera
    plant: MultibodyPlant
    scene_graph: SceneGraph
    arm: ArmHandles
    control_plant: MultibodyPlant
    twist_to_joint: CameraTwistToJointVelocity
    arm_controller: InverseDynamicsController
    limits: JointLimits
    q_goal: np.ndarray  # rad, the goal camera pose's posture (IK)
    q_initial: np.ndarray  # rad, the initial posture (IK), the plant's default positions
    sensor: RgbdSensor | None = None  # rendered camera only


def build_iiwa_station(scenario: Scenario, *, meshcat=None, record_every: int = 0) -> IiwaStation:
    """The station of the module docstring. ``meshcat``: an optional
    ``pydrake.geometry.Meshcat`` to which a ``MeshcatVisualizer`` publishes;
    ``record_every`` > 0 keeps every n-th rendered frame in the detector's log (videos)."""
    s = validate(scenario)
    builder = DiagramBuilder()
    plants = make_arm_plants(s, builder)
    plant, arm = plants.plant, plants.arm
    plant.set_name("iiwa_plant")
    q_goal, q0 = initial_posture(s, plants.control_plant, plants.control_arm)
    plant.SetDefaultPositions(arm.model, q0)
    limits = joint_limits(plants.control_plant, plants.control_arm.model)

    body = arm.link7.body()
    X_BC = arm.camera_frame.GetFixedPoseInBodyFrame()
    camera = builder.AddSystem(ArmCamera(s.A(), s.target_points_world(), body.index(), X_BC))
    camera.set_name("camera")
    r = s.robot
    twist_to_joint = builder.AddSystem(CameraTwistToJointVelocity(
        plants.control_plant, plants.control_arm.camera_frame, limits, q0, period_s=r.control_period_s,
        velocity_fraction=r.joint_velocity_fraction, margin_rad=r.joint_limit_margin_rad, q_nominal=q_goal,
        posture_gain=r.posture_gain))
    twist_to_joint.set_name("twist_to_joint_velocity")
    n = plants.control_plant.num_positions()
    arm_controller = builder.AddSystem(InverseDynamicsController(
        plants.control_plant, kp=np.full(n, r.kp), ki=np.zeros(n), kd=np.full(n, r.kd),
        has_reference_acceleration=True))
    arm_controller.set_name("iiwa_controller")

    builder.Connect(plant.get_body_poses_output_port(), camera.GetInputPort("body_poses"))
    builder.Connect(plant.get_body_spatial_velocities_output_port(), camera.GetInputPort("body_spatial_velocities"))
    builder.Connect(twist_to_joint.GetOutputPort("desired_state"), arm_controller.get_input_port_desired_state())
    builder.Connect(twist_to_joint.GetOutputPort("desired_acceleration"),
                    arm_controller.get_input_port_desired_acceleration())
    builder.Connect(plant.get_state_output_port(arm.model), arm_controller.get_input_port_estimated_state())
    builder.Connect(arm_controller.get_output_port_control(), plant.get_actuation_input_port(arm.model))

    sensor = detector = None
    if s.camera.kind == CameraKind.RENDERED:
        rendered = add_rendered_camera(builder, plants.scene_graph, plant.GetBodyFrameIdOrThrow(body.index()), X_BC, s,
                                       record_every)
        sensor, detector = rendered.sensor, rendered.detector
    else:
        features, valid = ideal_measured_features(builder, s, camera.GetOutputPort("features"))
        builder.ExportOutput(features, ports.FEATURES)
        builder.ExportOutput(valid, ports.FEATURES_VALID)

    builder.ExportInput(twist_to_joint.GetInputPort("camera_twist"), ports.CAMERA_TWIST)
    builder.ExportOutput(camera.GetOutputPort("features"), ports.TRUE_FEATURES)
    builder.ExportOutput(camera.GetOutputPort("camera_pose"), ports.CAMERA_POSE)
    builder.ExportOutput(camera.GetOutputPort("point_depths"), ports.POINT_DEPTHS)
    builder.ExportOutput(camera.GetOutputPort("camera_twist"), "camera.realised_twist")
    builder.ExportOutput(plant.get_state_output_port(arm.model), "iiwa.state")
    builder.ExportOutput(arm_controller.get_output_port_control(), "iiwa.torque")
    for name in ("desired_state", "joint_velocity_command", "task_scale", "requested_joint_speed_fraction"):
        builder.ExportOutput(twist_to_joint.GetOutputPort(name), f"iiwa.{name}")
    if meshcat is not None:
        MeshcatVisualizer.AddToBuilder(builder, plants.scene_graph, meshcat,
                                       MeshcatVisualizerParams(publish_period=1 / 30))
    diagram = builder.Build()
    diagram.set_name("iiwa_station")
    return IiwaStation(diagram=diagram, camera=camera, frame_rate_hz=s.camera.frame_rate_hz if s.measures_at_frame_rate() else None,
                       detector=detector, plant=plant, scene_graph=plants.scene_graph, arm=arm,
                       control_plant=plants.control_plant, twist_to_joint=twist_to_joint,
                       arm_controller=arm_controller, limits=limits, q_goal=q_goal, q_initial=q0, sensor=sensor)


__all__ = ["IiwaStation", "build_iiwa_station"]
