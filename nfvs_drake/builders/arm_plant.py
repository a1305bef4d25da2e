"""The arm's plants and postures for a scenario: the simulated plant (with the target board
and the camera housing as visual geometry), a separate control plant for the controllers,
and the goal / initial postures by inverse kinematics."""

from __future__ import annotations

import dataclasses

import numpy as np
from pydrake.geometry import Box, SceneGraph
from pydrake.math import RigidTransform
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.systems.framework import DiagramBuilder

from ..robot.camera_pose_ik import UnreachablePoseError, solve_camera_pose
from ..robot.iiwa_model import ArmHandles, add_iiwa, joint_limits
from ..scenarios import Scenario, ScenarioError
from .scene_target import add_scenario_target


@dataclasses.dataclass
class ArmPlants:
    """What :func:`make_arm_plants` built."""

    plant: MultibodyPlant  # simulated, in the builder (continuous by default)
    scene_graph: SceneGraph
    arm: ArmHandles  # in ``plant``
    control_plant: MultibodyPlant  # stand-alone, finalised: for Jacobians, IK and the ID controller
    control_arm: ArmHandles  # in ``control_plant``


def _camera_visual(plant: MultibodyPlant, arm: ArmHandles) -> None:
    body = arm.link7.body()
    X_BC = arm.camera_frame.GetFixedPoseInBodyFrame()
    plant.RegisterVisualGeometry(body, X_BC.multiply(RigidTransform([0, 0, -0.03])), Box(0.05, 0.04, 0.05),
                                 "camera_housing", np.array([0.1, 0.1, 0.12, 1.0]))


def make_arm_plants(s: Scenario, builder: DiagramBuilder, time_step: float = 0.0) -> ArmPlants:
    """The scenario's robot model in ``builder`` (with the target board) and a separate
    finalised control plant. ``time_step`` > 0: a discrete plant (s)."""
    X_L7C = s.robot.camera_mount.GetDeterministicValue()
    kwargs = dict(model_url=s.robot.model_url, X_L7C=X_L7C, extra_packages=dict(s.robot.packages))
    plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=time_step)
    arm = add_iiwa(plant, **kwargs)
    add_scenario_target(plant, s)
    _camera_visual(plant, arm)
    plant.Finalize()
    control_plant = MultibodyPlant(0.0)
    control_arm = add_iiwa(control_plant, **kwargs)
    control_plant.Finalize()
    return ArmPlants(plant=plant, scene_graph=scene_graph, arm=arm, control_plant=control_plant,
                     control_arm=control_arm)


def initial_posture(s: Scenario, control_plant: MultibodyPlant, arm: ArmHandles) -> tuple[np.ndarray, np.ndarray]:
    """(q_goal, q_initial), rad, by inverse kinematics of the goal and initial camera poses
    (the initial one seeded by the goal posture); ScenarioError when a pose is unreachable."""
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


__all__ = ["ArmPlants", "initial_posture", "make_arm_plants"]
