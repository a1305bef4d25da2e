"""Drake LeafSystems of nfvs-drake."""

from .camera_kinematics import CameraKinematics
from .controller import AdaptiveHomographyController
from .planner import NavigationFunctionPlanner

__all__ = ["AdaptiveHomographyController", "CameraKinematics", "NavigationFunctionPlanner"]
