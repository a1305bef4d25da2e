"""Drake LeafSystems of nfvs-drake: the paper's planner and controller, the baselines, the
cameras, the arm's twist-to-joint conversion, the frame-based camera's helpers and the
LCM interface to a real robot and camera (inbox, position commander, command publisher).

Each system has named ``snake_case`` ports and explicitly declared state; its docstring
lists them with units and the paper's equation numbers."""

from .arm_camera import ArmCamera
from .baseline_controller import BaselineController
from .camera_frame_pose import CameraFramePose
from .camera_kinematics import CameraKinematics
from .command_publisher import CommandPublisher
from .controller import AdaptiveHomographyController
from .feature_filter import FeatureKalmanFilter
from .frame_sample_hold import FrameSampleHold, frame_noise
from .free_flying_baseline_loop import FreeFlyingBaselineLoop
from .free_flying_servo_loop import FreeFlyingServoLoop
from .fused_servo_controller import FusedServoController
from .goal_reference import GoalReference
from .iiwa_position_commander import IiwaPositionCommander
from .lcm_inbox import LcmInbox
from .lens_warp import LensWarp
from .marker_feature_detector import DetectorLog, MarkerFeatureDetector, MarkerLossEvent
from .planner import NavigationFunctionPlanner, PlannerEvaluation
from .reference_at_capture import ReferenceAtCapture
from .twist_hold import TwistHold
from .twist_to_joint_velocity import CameraTwistToJointVelocity

__all__ = ["AdaptiveHomographyController", "ArmCamera", "BaselineController", "CameraFramePose", "CameraKinematics",
           "CameraTwistToJointVelocity", "CommandPublisher", "DetectorLog", "FeatureKalmanFilter", "FrameSampleHold",
           "FreeFlyingBaselineLoop", "FreeFlyingServoLoop", "FusedServoController", "GoalReference", "IiwaPositionCommander",
           "LcmInbox", "LensWarp",
           "MarkerFeatureDetector", "MarkerLossEvent", "NavigationFunctionPlanner", "PlannerEvaluation",
           "ReferenceAtCapture", "TwistHold", "frame_noise"]
