"""Drake LeafSystems of nfvs-drake."""

from .arm_camera import ArmCamera
from .camera_kinematics import CameraKinematics
from .controller import AdaptiveHomographyController
from .planner import NavigationFunctionPlanner
from .twist_to_joint_velocity import CameraTwistToJointVelocity

__all__ = ["AdaptiveHomographyController", "ArmCamera", "CameraKinematics", "CameraTwistToJointVelocity",
           "NavigationFunctionPlanner"]
