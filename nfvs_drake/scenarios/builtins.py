"""Built-in scenarios: the paper's four tasks (section 5, Gans, Hutchinson & Corke 2003),
the same tasks on the iiwa, stress cases for the baselines and the lab measurement chain's
(``lab_builtins.py``: AprilTag boards, a lab camera).

``nfvs-drake scenarios`` writes them to ``examples/scenarios/`` as YAML that lists only the
fields that differ from the schema's defaults.
"""

import copy
import math

import numpy as np
from pydrake.common.schema import Rotation, Transform
from pydrake.math import RigidTransform, RollPitchYaw

from ..kinds import RobotKind
from .lab_builtins import lab_scenarios
from .schema import GainsConfig, RobotConfig, Scenario, SpeedLimitsConfig

_K_A = [10.0, 10.0, 10.0, 18.0, 13.0, 15.0, 10.0, 10.0]  # tasks 1 and 4
_K_B = [30.0, 20.0, 10.0, 28.0, 33.0, 25.0, 10.0, 40.0]  # tasks 2 and 3
GOAL_DEPTH_M = 0.4


def _goal_pose() -> Transform:
    # Camera 0.4 m above the target, looking straight down (optical axis = −z_W).
    return Transform(translation=[0.0, 0.0, GOAL_DEPTH_M], rotation=Rotation(value=Rotation.Rpy(deg=[180.0, 0.0, 0.0])))


def transform_from_xyz_rpy(xyz, rpy_deg) -> Transform:
    """A schema Transform from a translation (m) and roll-pitch-yaw angles (deg)."""
    return Transform(translation=list(map(float, xyz)), rotation=Rotation(value=Rotation.Rpy(deg=list(map(float, rpy_deg)))))


def transform_from_rigid(X: RigidTransform) -> Transform:
    """The schema Transform (translation m, roll-pitch-yaw deg) of a RigidTransform."""
    rpy = RollPitchYaw(X.rotation()).vector()
    return transform_from_xyz_rpy([float(v) for v in X.translation()], [math.degrees(float(a)) for a in rpy])


def _task(name, description, X_GC0: Transform, k1, k2, K, duration) -> Scenario:
    return Scenario(name=name, description=description, goal_camera_pose=_goal_pose(), initial_camera_in_goal=X_GC0,
                    gains=GainsConfig(k1=k1, k2=k2, K=list(K)), duration_s=duration)


def max_y_rotation_deg(base: Scenario, margin_px: float = 10.0, step_deg: float = 0.1) -> float:
    """Largest pure rotation about the camera y-axis (deg, multiple of ``step_deg``) that
    keeps every point at least ``margin_px`` inside the image at t = 0."""
    s = copy.deepcopy(base)
    bounds = s.image_bounds
    angle = 0.0
    while True:
        s.initial_camera_in_goal = transform_from_xyz_rpy([0, 0, 0], [0, angle + step_deg, 0])
        if bounds.border_margin(s.initial_features()) < margin_px:
            return round(angle, 6)
        angle += step_deg


def builtin_scenarios() -> dict[str, Scenario]:
    """The paper's four tasks with its camera and per-task gains (section 5)."""
    t3 = _task("task3", "", transform_from_xyz_rpy([0, 0, 0], [0, 0, 0]), 1e6, 0.04, _K_B, 10.0)
    y_deg = max_y_rotation_deg(t3)
    t3.initial_camera_in_goal = transform_from_xyz_rpy([0, 0, 0], [0, y_deg, 0])
    t3.description = (f"Task 3, camera y-axis rotation: a pure rotation of {y_deg:.1f} deg about the camera y-axis, "
                      "the largest (0.1 deg steps) that keeps every point >= 10 px inside the image at t = 0. "
                      "Paper gains of section 5.3.")
    tasks = [
        _task("task1", "Task 1, optical-axis rotation: a pure rotation of 90 deg about the optical axis (camera z). "
              "Paper gains of section 5.1.", transform_from_xyz_rpy([0, 0, 0], [0, 0, 90]), 4e5, 0.04, _K_A, 10.0),
        _task("task2", "Task 2, optical-axis translation: the camera starts 0.2 m behind the goal along its optical "
              "axis (initial depth 0.6 m = 1.5 x the goal depth 0.4 m). Paper gains of section 5.2.",
              transform_from_xyz_rpy([0, 0, -0.2], [0, 0, 0]), 1e4, 0.0004, _K_B, 12.0),
        t3,
        _task("task4", "Task 4, general motion: relative to the goal camera, a rotation rpy (12, -10, 45) deg (about "
              "an oblique axis, 48 deg in all) and a translation (-0.011, 0.132, -0.082) m chosen so that the camera "
              "looks at the target centre from 0.5 m. Paper gains of section 5.4.",
              transform_from_xyz_rpy([-0.011, 0.132, -0.082], [12, -10, 45]), 2e5, 0.004, _K_A, 10.0),
    ]
    tasks += [iiwa_variant(t) for t in tasks]
    tasks += stress_scenarios()
    tasks += lab_scenarios({s.name: s for s in tasks})
    return {s.name: s for s in sorted(tasks, key=lambda s: s.name)}


def _looking_at_target(base: Scenario, rpy_deg, distance_m: float) -> Transform:
    """X_GC(0) with rotation rpy (relative to the goal camera) whose optical axis passes
    through the target centroid at ``distance_m``."""
    c = base.points_in_camera(base.X_WG()).mean(axis=0)
    R = RollPitchYaw(np.radians(rpy_deg)).ToRotationMatrix().matrix()
    return transform_from_xyz_rpy(c - R @ np.array([0.0, 0.0, distance_m]), rpy_deg)


def stress_scenarios() -> list[Scenario]:
    """Cases where classical visual servoing is known to misbehave (Chaumette 1998; Gans,
    Hutchinson & Corke 2003), free-flying camera: optical-axis rotations of 160° and 180°
    (task-1 gains) and a large general motion (task-4 gains)."""
    rot = [_task(f"rot{a}", f"Optical-axis rotation of {a} deg (camera z), no translation; task-1 gains. "
                 "IBVS retreats by 1/cos(theta/2) and diverges at 180 deg (Chaumette 1998).",
                 transform_from_xyz_rpy([0, 0, 0], [0, 0, a]), 4e5, 0.04, _K_A, 15.0) for a in (160, 180)]
    g = _task("general_large", "", transform_from_xyz_rpy([0, 0, 0], [0, 0, 0]), 2e5, 0.004, _K_A, 15.0)
    g.initial_camera_in_goal = _looking_at_target(g, [25.0, -20.0, 70.0], 0.45)
    g.description = ("Large general motion: relative to the goal camera a rotation rpy (25, -20, 70) deg, the camera "
                     "looking at the target centroid from 0.45 m; task-4 gains. PBVS's straight camera path pushes "
                     "features out of the image here.")
    return rot + [g]


# Eye-in-hand on the iiwa: the board lies on the table 0.6 m in front of the robot base
# (the world frame W is the base frame), the goal camera looks straight down from 0.4 m.
IIWA_TARGET_XYZ_M = [0.6, 0.0, 0.0]
# The whole free-flying task (board and cameras) is turned by this yaw about the vertical
# through the board, so that the paths' lateral excursions run across the robot's reach
# rather than towards its base (where the elbow would have to fold past its limit). Task 4
# keeps yaw 0: turned, its initial pose (0.13 m off the goal) would be out of reach.
IIWA_TASK_YAW_DEG = {"task1": 90.0, "task2": 90.0, "task3": 90.0, "task4": 0.0}
# Desired camera speed bounds of the time-scaled planner and the twist saturation: at the
# tasks' postures these keep every joint below its velocity limit (see tests/test_iiwa.py).
IIWA_PLANNER_LIMITS = dict(planner_v_max_mps=0.15, planner_omega_max_radps=0.4)
IIWA_TWIST_LIMITS = dict(twist_v_max_mps=0.3, twist_omega_max_radps=0.8)
# Adaptation gain divisor on the arm: with the paper's k2 the e_v-z~ adaptation loop rings at
# about 100 rad/s, faster than the arm's joint loop and the control period can follow.
IIWA_K2_DIVISOR = 100.0
IIWA_PHI_HOLD = 1e-14


def iiwa_variant(t: Scenario) -> Scenario:
    """The free-flying task ``t`` on the iiwa: same relative poses, camera and planner gains,
    board on the table, time scaling and twist saturation on, k2 / IIWA_K2_DIVISOR."""
    s = copy.deepcopy(t)
    yaw = IIWA_TASK_YAW_DEG.get(t.name, 0.0)
    s.name = f"iiwa_{t.name}"
    s.description = (f"{t.description} On the KUKA iiwa 14: board on the table at {IIWA_TARGET_XYZ_M} m in the base "
                     f"frame turned {yaw:g} deg about the vertical, camera 0.4 m above it looking down; planner time-scaled to "
                     f"{IIWA_PLANNER_LIMITS['planner_v_max_mps']} m/s and {IIWA_PLANNER_LIMITS['planner_omega_max_radps']}"
                     f" rad/s; adaptation gain k2 = paper / {IIWA_K2_DIVISOR:g}.")
    s.target.pose = transform_from_xyz_rpy(IIWA_TARGET_XYZ_M, [0.0, 0.0, yaw])
    s.goal_camera_pose = transform_from_xyz_rpy([IIWA_TARGET_XYZ_M[0], IIWA_TARGET_XYZ_M[1], GOAL_DEPTH_M],
                                    [180.0, 0.0, yaw])
    s.gains.k2 = t.gains.k2 / IIWA_K2_DIVISOR
    s.speed_limits = SpeedLimitsConfig(z1_star_max_m=1.5 * GOAL_DEPTH_M, **IIWA_PLANNER_LIMITS, **IIWA_TWIST_LIMITS)
    # Joint commands at 50 Hz (the camera runs at 30 Hz); error control at 1e-3 (the arm's
    # trajectories differ from 1e-4's by less than 0.01 px, at half the cost).
    s.robot = RobotConfig(kind=RobotKind.IIWA.value, control_period_s=0.02, joint_velocity_fraction=0.95)
    s.simulator.accuracy = 1e-3
    # The arm's built-ins keep the tighter arrival hold (IIWA_PHI_HOLD): their cost is set by
    # the 50 Hz command period, not by the planner's tail.
    s.planner_phi_hold = IIWA_PHI_HOLD
    if t.name == "task3":
        # Its points start 10 px from the border: 8 mm discs (25 px) would be cut there.
        s.target.marker_radius_m = 0.0025
    s.duration_s = 15.0
    return s


__all__ = ["GOAL_DEPTH_M", "builtin_scenarios", "iiwa_variant", "max_y_rotation_deg", "stress_scenarios",
           "transform_from_rigid", "transform_from_xyz_rpy"]
