"""The sections of a scenario (camera, target, calibration error, gains, speed limits,
baselines, robot): dataclasses loadable with ``pydrake.common.yaml.yaml_load_typed``, used by
:class:`~nfvs_drake.scenarios.schema.Scenario`.

No ``from __future__ import annotations``: ``yaml_load_typed`` reads the fields' types at run time.
"""

import dataclasses as dc
import math

import numpy as np
from pydrake.common.schema import Rotation, Transform

from ..core.camera_model import intrinsic_matrix
from ..core.lens_distortion import full_coefficients
from ..core.tag_board import TagBoardLayout
from ..core.time_scaling import SpeedLimits
from ..kinds import CameraKind, DistortionModel, IbvsDepth, IbvsInteraction, RobotKind, TargetKind
from ..robot.iiwa_model import CAMERA_MOUNT_RPY_DEG, CAMERA_MOUNT_XYZ_M, DEFAULT_IIWA_URL


@dc.dataclass
class CameraConfig:
    """Intrinsics of eq. (56) and the image size."""

    # Image width, px.
    width: int = 512
    # Image height, px.
    height: int = 512
    # Focal length f, mm.
    focal_length_mm: float = 12.5
    # Pixel scale factor k_u, px/mm.
    ku_px_per_mm: float = 101.4
    # Pixel scale factor k_v, px/mm.
    kv_px_per_mm: float = 101.4
    # Principal point u0, px.
    u0_px: float = 257.0
    # Principal point v0, px.
    v0_px: float = 253.0
    # Angle φ between the image axes, deg.
    phi_deg: float = 90.0
    # ``ideal``: features are the analytic projection (eq. 8); ``rendered``: an RgbdSensor
    # renders the marker board and MarkerFeatureDetector measures them (robot kind iiwa).
    kind: str = CameraKind.IDEAL.value
    # Frame rate of the rendered camera (sample-and-hold of the detected features), Hz.
    frame_rate_hz: float = 30.0
    # After the detector loses a marker the arm holds for this long, then the run ends, s.
    features_lost_hold_s: float = 0.5
    # Ideal camera: measure the features at frame_rate_hz with sample-and-hold (a sampled
    # camera, the rendered loop's structure) instead of continuously. Always on when
    # pixel_noise_px > 0: noise is drawn once per frame, never inside the integrator.
    sampled: bool = False
    # Ideal camera: standard deviation of zero-mean Gaussian noise added to each of the 8
    # measured coordinates of every frame (what the planner and controller see), px.
    pixel_noise_px: float = 0.0
    # Seed of that noise: frame k of a run draws from the generator seeded by (noise_seed, k).
    noise_seed: int = 0
    # A calibration file: ROS camera_info YAML or OpenCV FileStorage YAML (a relative path is
    # relative to the scenario file). When set, width, height, the intrinsics and the
    # distortion come from it (the file's cx, cy are OpenCV's, pixel centres at integers; the
    # principal point here is u0 = cx + 0.5 in the paper's u = column + 0.5).
    calibration_file: str = ""
    # Lens distortion model: none, plumb_bob or rational_polynomial (ROS camera_info names).
    distortion_model: str = DistortionModel.NONE.value
    # Distortion coefficients in OpenCV's order: k1, k2, p1, p2[, k3] (plumb_bob) or
    # k1, k2, p1, p2, k3, k4, k5, k6 (rational_polynomial).
    distortion_coefficients: list[float] = dc.field(default_factory=list)
    # Undistort the measured pixels (OpenCV undistortPoints) before anything geometric; false
    # feeds the distorted pixels on (to see what the lens does to the loop).
    undistort: bool = True
    # Ideal camera with an AprilTag board: probability that a tag is missed in a frame
    # (independently per tag and frame, drawn from the frame's noise generator), -.
    tag_dropout: float = 0.0

    def distortion(self) -> np.ndarray:
        """The lens's 8 OpenCV coefficients (zeros for ``none``); ValueError for a bad model or count."""
        return full_coefficients(self.distortion_model, self.distortion_coefficients)

    def intrinsic_matrix(self) -> np.ndarray:
        return intrinsic_matrix(self.focal_length_mm, self.ku_px_per_mm, self.kv_px_per_mm, self.u0_px,
                                self.v0_px, math.radians(self.phi_deg))


@dc.dataclass
class AprilTagBoardConfig:
    """A rows × cols grid of tag36h11 tags (``target.kind: apriltag_board``); see
    :mod:`nfvs_drake.core.tag_board` for the frame, the corner order and the outer corners."""

    # Rows of tags.
    rows: int = 2
    # Columns of tags.
    cols: int = 2
    # Edge of a tag's black square (the corners a detector reports), m.
    tag_size_m: float = 0.0352
    # White space between neighbouring tags' black squares, m (at least 2 tag cells, tag_size_m / 4).
    gap_m: float = 0.0096
    # Id of the top-left tag; the others follow row-major.
    first_id: int = 0
    # Explicit ids, row-major (rows × cols of them); empty = first_id, first_id + 1, ...
    ids: list[int] = dc.field(default_factory=list)
    # Tag family (the one the detector and the printed target use).
    family: str = "tag36h11"
    # White margin of the printed board beyond the outer tags' black squares, m (at least one tag cell).
    margin_m: float = 0.012
    # The detector's quad decimation: tag outlines are searched on an image this many times
    # smaller, corners then refined on the full frame. 3 keeps 0.07 px RMS corners on 512² frames;
    # 2 finds tags a third smaller in the image, and takes longer (the benchmarks page has both).
    quad_decimate: float = 3.0

    def layout(self) -> TagBoardLayout:
        return TagBoardLayout.make(self.rows, self.cols, self.tag_size_m, self.gap_m, self.first_id, self.ids)


@dc.dataclass
class TargetConfig:
    """The planar target: four coplanar, non-collinear points or an AprilTag board."""

    # ``points``: coloured discs at ``points`` (the paper's tasks); ``apriltag_board``: the
    # tag grid of ``board``, whose 4 outer corners are the target points of eq. (8) (then
    # ``points`` is derived from ``board``).
    kind: str = TargetKind.POINTS.value
    # The board of ``kind: apriltag_board``.
    board: AprilTagBoardConfig = dc.field(default_factory=AprilTagBoardConfig)
    # Points O_1..O_4 in the target frame T (m); their z must be 0 (the plane π).
    points: list[list[float]] = dc.field(default_factory=lambda: [
        [-0.040, -0.040, 0.0], [0.042, -0.036, 0.0], [0.045, 0.040, 0.0], [-0.036, 0.044, 0.0]])
    # Pose X_WT of the target frame in the world.
    pose: Transform = dc.field(default_factory=Transform)
    # Radius of the coloured marker discs centred on the points (rendered camera), m.
    marker_radius_m: float = 0.008


@dc.dataclass
class CalibrationErrorConfig:
    """Error of the intrinsics the planner and controller use (their A) against the
    camera's true A (which projects the points): A_est = A with f·k_u, f·k_v scaled by
    (1 + focal_length_error) and (u0, v0) shifted by principal_point_offset_px."""

    # Relative error of f·k_u and f·k_v (e.g. 0.05: the controller's focal lengths 5 % long), -.
    focal_length_error: list[float] = dc.field(default_factory=lambda: [0.0, 0.0])
    # Offset of the controller's (u0, v0) from the true principal point, px.
    principal_point_offset_px: list[float] = dc.field(default_factory=lambda: [0.0, 0.0])


@dc.dataclass
class GainsConfig:
    """Planner and controller gains (section 5)."""

    # Planner gain k1 of K(Υ_d) = k1 (LᵀL)⁻¹ (eq. 28).
    k1: float = 400000.0
    # Diagonal of the NF gain K (eq. C.3), 8 entries.
    K: list[float] = dc.field(default_factory=lambda: [10.0, 10.0, 10.0, 18.0, 13.0, 15.0, 10.0, 10.0])
    # NF exponent κ (eq. C.4).
    kappa: float = 8.0
    # Diagonal of K_v (eq. 41).
    K_v: list[float] = dc.field(default_factory=lambda: [1.0, 1.0, 1.0])
    # Diagonal of K_ω (eq. 40).
    K_omega: list[float] = dc.field(default_factory=lambda: [0.3, 0.3, 0.3])
    # Adaptation gain k2 (eq. 42).
    k2: float = 0.04


@dc.dataclass
class SpeedLimitsConfig:
    """Speed bounds for running on a robot (0 = off). See ``nfvs_drake.time_scaling``."""

    # Time scaling of the planner (eq. 28 times s > 0): bound on ‖v_cd‖ of eq. (B.3), m/s; 0 = none.
    planner_v_max_mps: float = 0.0
    # Time scaling of the planner: bound on ‖ω_cd‖ of eq. (B.3), rad/s; 0 = none.
    planner_omega_max_radps: float = 0.0
    # Upper bound of the unknown goal depth z1* (m) used to evaluate eq. (B.3).
    z1_star_max_m: float = 1.0
    # Whole-vector saturation of the controller's commanded twist (direction kept): ‖v_c‖ bound, m/s; 0 = none.
    twist_v_max_mps: float = 0.0
    # The same for ‖ω_c‖, rad/s; 0 = none.
    twist_omega_max_radps: float = 0.0

    def planner_limits(self) -> SpeedLimits | None:
        if self.planner_v_max_mps <= 0 and self.planner_omega_max_radps <= 0:
            return None
        return SpeedLimits(self.planner_v_max_mps if self.planner_v_max_mps > 0 else math.inf,
                           self.planner_omega_max_radps if self.planner_omega_max_radps > 0 else math.inf,
                           self.z1_star_max_m)

    def twist_limits(self) -> tuple[float | None, float | None]:
        return (self.twist_v_max_mps if self.twist_v_max_mps > 0 else None,
                self.twist_omega_max_radps if self.twist_omega_max_radps > 0 else None)


@dc.dataclass
class BaselineConfig:
    """Settings of the baseline controllers (``controller: ibvs | pbvs | 2.5d``)."""

    # Gain λ of the exponential regulation, 1/s.
    gain: float = 1.0
    # Estimate of the goal depth z1* the baselines use (they do not adapt it), m.
    depth_estimate_m: float = 0.4
    # IBVS interaction matrix at the ``current``, ``desired`` or ``mean`` features.
    ibvs_interaction: str = IbvsInteraction.CURRENT.value
    # IBVS depths: ``goal`` (Z = Z*), ``estimated`` (Z*/α_i from the homography) or ``true``.
    ibvs_depth: str = IbvsDepth.ESTIMATED.value


@dc.dataclass
class RobotConfig:
    """What carries the camera. World frame W = the robot base frame for ``iiwa``."""

    # ``free_flying``: the camera moves with its commanded twist (eq. 14);
    # ``iiwa``: the camera rides a simulated KUKA LBR iiwa 14 (nfvs_drake.builders.iiwa_station).
    kind: str = RobotKind.FREE_FLYING.value
    # Robot model URL; the default ships with nfvs-drake and loads offline.
    model_url: str = DEFAULT_IIWA_URL
    # Extra packages for model_url: name -> folder holding its package.xml.
    packages: dict[str, str] = dc.field(default_factory=dict)
    # X_L7C: the camera frame relative to iiwa_link_7 (flange), m / deg: 6 cm along the
    # flange axis, optical axis = z_L7, image x axis = -x_L7.
    camera_mount: Transform = dc.field(default_factory=lambda: Transform(
        translation=list(CAMERA_MOUNT_XYZ_M), rotation=Rotation(value=Rotation.Rpy(deg=list(CAMERA_MOUNT_RPY_DEG)))))
    # A hand-eye calibration file for camera_mount (X_L7C): a YAML mapping with ``translation``
    # (m) and ``rotation`` (Drake's !Rpy {deg: [...]} or a 3×3 ``matrix``), or an OpenCV
    # FileStorage YAML with a 4×4 ``X_FC`` / ``T_flange_camera`` matrix (m). Relative to the
    # scenario file; when set it replaces camera_mount.
    camera_mount_file: str = ""
    # Period of the camera-twist -> joint-velocity conversion (zero-order hold), s.
    control_period_s: float = 0.005
    # Joint position gain of Drake's InverseDynamicsController, 1/s^2.
    kp: float = 400.0
    # Joint velocity gain of Drake's InverseDynamicsController, 1/s.
    kd: float = 40.0
    # Fraction of the model's joint-velocity limits that commands may use.
    joint_velocity_fraction: float = 1.0
    # Commands keep every joint this far inside its position limits, rad.
    joint_limit_margin_rad: float = 0.05
    # Null-space pull of the redundant arm towards the goal posture, 1/s.
    posture_gain: float = 1.0
    # Seed posture for the inverse kinematics of the goal pose, deg (7 joints).
    ik_seed_deg: list[float] = dc.field(default_factory=lambda: [0.0, 30.0, 0.0, -90.0, 0.0, 60.0, 0.0])


@dc.dataclass
class HardwareConfig:
    """The LCM interface of ``run --hardware`` and ``hardware-sim`` (drake-iiwa-driver, a camera driver)."""

    # LCM bus; ``memq://`` only within one process (``--lcm`` overrides it).
    lcm_url: str = "udpm://239.241.129.92:20185?ttl=0"
    # drake-iiwa-driver's channels (lcmt_iiwa_status in, lcmt_iiwa_command out, position mode).
    status_channel: str = "IIWA_STATUS"
    command_channel: str = "IIWA_COMMAND"
    # The camera driver's lcmt_image_array channel (realsense2-lcm-driver: DRAKE_RGBD_CAMERA_IMAGES_<serial>).
    image_channel: str = "DRAKE_RGBD_CAMERA_IMAGES_nfvs"
    # Period of the commands and of the driver's status (drake-iiwa-driver: FRI at 200 Hz), s;
    # the control period of the hardware loop (robot.control_period_s is the simulated arm's).
    command_period_s: float = 0.005
    # No command within this long of the first status (drake-iiwa-driver aborts within 0.25 s), s.
    start_guard_s: float = 0.3
    # Watchdog: a status older than this many control periods ends the run (hardware_timeout).
    status_timeout_periods: float = 3.0
    # Watchdog: an image older than this many frame periods ends the run (features_lost).
    image_timeout_frames: float = 3.0
    # A command is at most this many control periods of the velocity limit from the measured
    # position. 3: the status is up to one period old when read, the command applies over the
    # next one, and a real link adds about one more (measured over two processes at 200 Hz: the
    # arm lags its command by ~2 periods of its speed, 10 mrad at 0.7 rad/s, against 4.7 mrad in
    # lockstep; with 2 the bound then capped joint 4 near 0.6 rad/s in iiwa_task4's fast phase
    # and 6 rehearsals in 9 lost a feature). 1 caps the joints near 2/3 of their limits.
    command_reach_periods: float = 3.0
    # Joint acceleration limit of the commanded positions, rad/s^2 (all joints).
    joint_acceleration_limit_radps2: float = 10.0
    # How long to wait for the first status and the first valid image before giving up, s.
    first_message_timeout_s: float = 10.0
    # Larger image messages are counted as oversized and dropped, bytes.
    max_image_bytes: int = 16_000_000


__all__ = ["AprilTagBoardConfig", "BaselineConfig", "CalibrationErrorConfig", "CameraConfig", "GainsConfig",
           "HardwareConfig", "RobotConfig", "SpeedLimitsConfig", "TargetConfig"]
