"""Built-in scenarios of the lab measurement chain: the AprilTag board seen by the rendered
camera on the iiwa (``iiwa_apriltag``) and on the free-flying camera (``apriltag_free``), and
a D435-like lab camera with a board that fits its view (``lab_board``, ideal camera)."""

import copy

from ..kinds import CameraKind, TargetKind
from .schema import Scenario, SpeedLimitsConfig
from .sections import AprilTagBoardConfig

# The planner's time scaling and the twist saturation of the campaigns and the iiwa tasks.
LAB_SPEED_LIMITS = dict(planner_v_max_mps=0.15, planner_omega_max_radps=0.4, z1_star_max_m=0.6,
                        twist_v_max_mps=0.3, twist_omega_max_radps=0.8)
# A D435-like colour camera (640 × 480, f = 615 px, principal point at the centre), and a
# 2 × 2 board over 16 cm: 246 px across at 0.4 m, as the paper camera's 8 cm board is.
LAB_CAMERA_PX = dict(width=640, height=480, focal_length_mm=12.5, ku_px_per_mm=615.0 / 12.5,
                     kv_px_per_mm=615.0 / 12.5, u0_px=320.5, v0_px=240.5)
LAB_BOARD = AprilTagBoardConfig(rows=2, cols=2, tag_size_m=0.07, gap_m=0.02, margin_m=0.02)


def _board(s: Scenario, description: str, name: str) -> Scenario:
    s = copy.deepcopy(s)
    s.name = name
    s.description = description
    s.target.kind = TargetKind.APRILTAG_BOARD.value
    s.target.board = AprilTagBoardConfig()  # 2 × 2 tag36h11, 35.2 mm tags, over the paper target's 8 cm
    s.target.points = [[-0.04, -0.04, 0.0], [0.04, -0.04, 0.0], [0.04, 0.04, 0.0], [-0.04, 0.04, 0.0]]
    return s


def lab_scenarios(tasks: dict[str, Scenario]) -> list[Scenario]:
    """The scenarios of the module docstring, made from the paper's task 4 (``tasks``: the built-ins so far)."""
    free = _board(tasks["task4"], "Task 4's start and goal, free-flying camera with an RgbdSensor: a rendered 2 x 2 "
                  "tag36h11 board over the paper target's 8 cm, detected by the AprilTag library, features from the "
                  "N-point homography of its 16 corners; 30 Hz; speed limits and k2 of the campaigns.", "apriltag_free")
    free.camera.kind = CameraKind.RENDERED.value
    free.gains.k2 = 4e-5
    free.speed_limits = SpeedLimitsConfig(**LAB_SPEED_LIMITS)
    free.duration_s = 15.0
    arm = _board(tasks["iiwa_task4"], "iiwa_task4 with the rendered camera on a 2 x 2 tag36h11 board over 8 cm "
                 "(16 corners, N-point homography) instead of the four coloured discs.", "iiwa_apriltag")
    arm.camera.kind = CameraKind.RENDERED.value
    lab = _board(tasks["task4"], "A D435-like lab camera (640 x 480, f = 615 px) 0.4 m above a 2 x 2 tag36h11 board "
                 "over 16 cm (246 px across, as the paper camera's 8 cm board); task 4's start; ideal camera sampled "
                 "at 30 Hz; speed limits and k2 of the campaigns.", "lab_board")
    for k, v in LAB_CAMERA_PX.items():
        setattr(lab.camera, k, v)
    lab.camera.sampled = True
    lab.image_bounds.u_max, lab.image_bounds.v_max = 640.0, 480.0
    lab.target.board = copy.deepcopy(LAB_BOARD)
    lab.target.points = [[-0.08, -0.08, 0.0], [0.08, -0.08, 0.0], [0.08, 0.08, 0.0], [-0.08, 0.08, 0.0]]
    lab.gains.k2 = 4e-5
    lab.speed_limits = SpeedLimitsConfig(**LAB_SPEED_LIMITS)
    lab.duration_s = 15.0
    return [free, arm, lab]


__all__ = ["LAB_BOARD", "LAB_CAMERA_PX", "LAB_SPEED_LIMITS", "lab_scenarios"]
