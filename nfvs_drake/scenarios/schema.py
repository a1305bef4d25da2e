"""Scenario schema: dataclasses loadable with ``pydrake.common.yaml.yaml_load_typed``.

A scenario fixes the camera (eq. 56), the image bounds of the visibility set D (App. C),
the planar 4-point target, the goal and initial camera poses, the gains of the planner
(k1, K, κ; eqs. 28, C.3–C.4) and controller (K_v, K_ω, k2; eqs. 40–42), ẑ1*(0), the
duration and Drake's ``SimulatorConfig``.

Frames: W is the world; the target points are given in the target frame T (on its
z = 0 plane) placed at ``target.pose`` (X_WT). Camera frames follow Drake and the paper:
+z along the optical axis, +x right, +y down. ``goal_camera_pose`` is X_WG (the frame
F*) and ``initial_camera_in_goal`` is X_GC(0), the initial camera pose relative to the
goal camera, which is how the paper's tasks are stated.

Kind fields (``controller``, ``camera.kind``, ``robot.kind``, ``baseline.ibvs_*``) hold the
spellings of the enums in :mod:`nfvs_drake.kinds`; :func:`~nfvs_drake.scenarios.validate`
checks and normalises them. Checks live in ``validation.py``, YAML I/O and overlays in
``io.py``, the built-in scenarios in ``builtins.py``.

The module does not use ``from __future__ import annotations``: ``yaml_load_typed`` reads
the fields' types at run time.
"""

import dataclasses as dc

import numpy as np
from pydrake.common.schema import Transform
from pydrake.math import RigidTransform
from pydrake.systems.analysis import SimulatorConfig

from ..core.camera_model import project_points
from ..core.camera_pose import points_in_camera
from ..core.navigation_function import ImageBounds
from ..kinds import CameraKind, ControllerKind, DistortionModel, TargetKind
from .measurement_sections import MeasurementFilterConfig, NormalEstimatorConfig
from .sections import (
    BaselineConfig,
    CalibrationErrorConfig,
    CameraConfig,
    GainsConfig,
    HardwareConfig,
    RobotConfig,
    SpeedLimitsConfig,
    TargetConfig,
)


@dc.dataclass
class Scenario:
    """One visual-servo run (see the module docstring for frames and units)."""

    # Short name used for output folders and tables.
    name: str = "custom"
    # Free text: what the task is and how its poses were chosen.
    description: str = ""
    camera: CameraConfig = dc.field(default_factory=CameraConfig)
    # Intrinsic calibration error of the planner's and controller's A (the camera keeps its own).
    calibration: CalibrationErrorConfig = dc.field(default_factory=CalibrationErrorConfig)
    # The visibility set D of the navigation function (C.1), px.
    image_bounds: ImageBounds = dc.field(default_factory=ImageBounds)
    target: TargetConfig = dc.field(default_factory=TargetConfig)
    # X_WG: the goal camera pose F* in the world.
    goal_camera_pose: Transform = dc.field(default_factory=Transform)
    # X_GC(0): the initial camera pose relative to the goal camera.
    initial_camera_in_goal: Transform = dc.field(default_factory=Transform)
    # A filter on the measured features before the servo controller (none by default).
    measurement_filter: MeasurementFilterConfig = dc.field(default_factory=MeasurementFilterConfig)
    gains: GainsConfig = dc.field(default_factory=GainsConfig)
    # Initial depth estimate ẑ1*(0), m (eq. 42).
    z1_hat_initial_m: float = 0.3
    # Prior (best guess) of the plane normal n* in the goal camera frame (footnote 2).
    n_star_prior: list[float] = dc.field(default_factory=lambda: [0.0, 0.0, 1.0])
    # The estimate of n* fused over frames, which decides the re-plans (NF controller).
    normal_estimator: NormalEstimatorConfig = dc.field(default_factory=NormalEstimatorConfig)
    # Simulated time, s.
    duration_s: float = 10.0
    # Drake integrator settings (error-controlled RK3 by default).
    simulator: SimulatorConfig = dc.field(default_factory=lambda: SimulatorConfig(
        integration_scheme="runge_kutta3", accuracy=1e-4, max_step_size=0.05, use_error_control=True))
    # Period of the logged signals, s; 0 logs at every integrator step (no extra steps).
    log_period_s: float = 0.0
    # Feature error (px, max over the 8 coordinates) under which the run counts as converged.
    convergence_threshold_px: float = 1.0
    # The planner holds Υ_d once φ falls below this, sparing the integrator the stiff tail of
    # eq. (28) after arrival; φ scales with the squared image error (paper gains: 1e-10 ↔
    # p̄_d within about 1e-3 px of p̄*, 1e-14 ↔ 1e-5 px). 0 = never hold.
    planner_phi_hold: float = 1e-10
    # Speed limits (time scaling of the planner, saturation of the commanded twist).
    speed_limits: SpeedLimitsConfig = dc.field(default_factory=SpeedLimitsConfig)
    # What carries the camera (free-flying or the iiwa arm).
    robot: RobotConfig = dc.field(default_factory=RobotConfig)
    # The LCM interface to a real (or rehearsal) robot and camera: ``run --hardware``, ``hardware-sim``.
    hardware: HardwareConfig = dc.field(default_factory=HardwareConfig)
    # ``nf``: the paper's planner + adaptive controller; ``ibvs``, ``pbvs``, ``2.5d``: the
    # baselines of nfvs_drake.core.baseline_laws, regulating straight to the goal image.
    controller: str = ControllerKind.NF.value
    baseline: BaselineConfig = dc.field(default_factory=BaselineConfig)
    # A run ends as ``diverged`` when a target point gets this many times z1* away, -.
    divergence_depth_factor: float = 20.0
    # A run ends as ``self_occlusion`` when the desired (planner) or the actual camera gets
    # this close to the target plane: γ = d/d* (eq. 55) below it, -.
    self_occlusion_gamma: float = 0.1
    # A run ends as ``planner_local_minimum`` when φ stays above planner_stall_phi while
    # ‖L_Υdᵀ∇φ‖/(‖L_Υd‖‖∇φ‖) stays below planner_stall_ratio for planner_stall_time_s (s).
    planner_stall_phi: float = 1e-3
    # The stall measure ‖L_Υdᵀ∇φ‖/(‖L_Υd‖‖∇φ‖) below which the planner counts as stalled (Remark 2), -.
    planner_stall_ratio: float = 1e-6
    # How long the stall must last before the run ends as ``planner_local_minimum``, s.
    planner_stall_time_s: float = 0.5
    # A lab's workspace: a run ends as ``workspace_exceeded`` when the camera gets farther
    # than this from the goal camera position (m); 0 = no bound.
    workspace_max_distance_m: float = 0.0

    # ----- derived quantities -----
    def A(self) -> np.ndarray:
        """The camera's true intrinsics (eq. 9): they project the points."""
        return self.camera.intrinsic_matrix()

    def A_estimated(self) -> np.ndarray:
        """The intrinsics the planner and controller use: A with ``calibration``'s error."""
        A = self.A().copy()
        c = self.calibration
        A[0, :2] *= 1.0 + c.focal_length_error[0]  # f k_u (and the skew term f k_u cot φ)
        A[1, 1] *= 1.0 + c.focal_length_error[1]  # f k_v / sin φ
        A[0, 2] += c.principal_point_offset_px[0]
        A[1, 2] += c.principal_point_offset_px[1]
        return A

    def measures_at_frame_rate(self) -> bool:
        """Whether the features arrive frame by frame: rendered, or a sampled ideal camera
        (``camera.sampled``, pixel noise, a lens or an AprilTag board: a measurement chain)."""
        c = self.camera
        return (c.kind == CameraKind.RENDERED or c.sampled or c.pixel_noise_px > 0
                or c.distortion_model != DistortionModel.NONE or self.target.kind == TargetKind.APRILTAG_BOARD)

    def target_points_world(self) -> np.ndarray:
        X_WT = self.target.pose.GetDeterministicValue()
        return X_WT.multiply(np.asarray(self.target.points, dtype=float).T).T

    def X_WG(self) -> RigidTransform:
        return self.goal_camera_pose.GetDeterministicValue()

    def X_WC_initial(self) -> RigidTransform:
        return self.X_WG().multiply(self.initial_camera_in_goal.GetDeterministicValue())

    def initial_goal_distance_m(self) -> float:
        """Distance of the initial camera from the goal camera, m (what the workspace bound limits)."""
        return float(np.linalg.norm(self.initial_camera_in_goal.GetDeterministicValue().translation()))

    def height_above_board_m(self, X_WC: RigidTransform) -> float:
        """Height of the camera at X_WC above the board plane, on the printed (+z_T) side, m:
        the z of its position in the target frame T (≤ 0: behind the board)."""
        return float(self.target.pose.GetDeterministicValue().inverse().multiply(X_WC).translation()[2])

    def points_in_camera(self, X_WC: RigidTransform) -> np.ndarray:
        """m̄_i (4, 3), m: the target points in the camera frame at ``X_WC``."""
        return points_in_camera(X_WC, self.target_points_world())

    def goal_features(self) -> np.ndarray:
        return project_points(self.A(), self.points_in_camera(self.X_WG())).reshape(8)

    def initial_features(self) -> np.ndarray:
        return project_points(self.A(), self.points_in_camera(self.X_WC_initial())).reshape(8)

    def z1_star_true_m(self) -> float:
        """Ground truth z1* (m): depth of point 1 in the goal frame (for metrics only)."""
        return float(self.points_in_camera(self.X_WG())[0, 2])

    def n_star_true(self) -> np.ndarray:
        """Ground-truth plane normal in the goal frame (for tests and metrics only)."""
        R_GW = self.X_WG().rotation().inverse()
        n = R_GW.multiply(self.target.pose.GetDeterministicValue().rotation().matrix()[:, 2])
        return n if n @ self.points_in_camera(self.X_WG())[0] > 0 else -n


class ScenarioError(ValueError):
    """A scenario that cannot be simulated; the message says what to change."""


__all__ = ["BaselineConfig", "CalibrationErrorConfig", "CameraConfig", "GainsConfig", "HardwareConfig", "RobotConfig",
           "Scenario",
           "ScenarioError", "SpeedLimitsConfig", "TargetConfig"]
