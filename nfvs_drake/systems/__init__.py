"""Drake LeafSystems of nfvs-drake: the paper's planner and controller, the baselines, the
cameras, the arm's twist-to-joint conversion and the frame-based camera's helpers.

Each system has named ``snake_case`` ports and explicitly declared state; its docstring
lists them with units and the paper's equation numbers."""

from .arm_camera import ArmCamera
from .baseline_controller import BaselineController
from .camera_frame_pose import CameraFramePose
from .camera_kinematics import CameraKinematics
from .controller import AdaptiveHomographyController
from .feature_filter import FeatureKalmanFilter
from .frame_sample_hold import FrameSampleHold, frame_noise
from .free_flying_servo_loop import FreeFlyingServoLoop
from .goal_reference import GoalReference
from .lens_warp import LensWarp
from .marker_feature_detector import DetectorLog, MarkerFeatureDetector, MarkerLossEvent
from .planner import NavigationFunctionPlanner, PlannerEvaluation
from .twist_hold import TwistHold
from .twist_to_joint_velocity import CameraTwistToJointVelocity

__all__ = ["AdaptiveHomographyController", "ArmCamera", "BaselineController", "CameraFramePose", "CameraKinematics",
           "CameraTwistToJointVelocity", "DetectorLog", "FeatureKalmanFilter", "FrameSampleHold",
           "FreeFlyingServoLoop", "GoalReference", "LensWarp", "MarkerFeatureDetector", "MarkerLossEvent",
           "NavigationFunctionPlanner", "PlannerEvaluation", "TwistHold", "frame_noise"]
