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
import math

import numpy as np
from pydrake.common.schema import Rotation, Transform
from pydrake.math import RigidTransform
from pydrake.systems.analysis import SimulatorConfig

from ..core.camera_model import intrinsic_matrix, project_points
from ..core.navigation_function import ImageBounds
from ..core.time_scaling import SpeedLimits
from ..kinds import CameraKind, ControllerKind, IbvsDepth, IbvsInteraction, RobotKind
from ..robot.iiwa_model import CAMERA_MOUNT_RPY_DEG, CAMERA_MOUNT_XYZ_M, DEFAULT_IIWA_URL


@dc.dataclass
class CameraConfig:
    """Intrinsics of eq. (56) and the image size."""

    # Image size, px.
    width: int = 512
    height: int = 512
    # Focal length f, mm.
    focal_length_mm: float = 12.5
    # Pixel scale factors k_u, k_v, px/mm.
    ku_px_per_mm: float = 101.4
    kv_px_per_mm: float = 101.4
    # Principal point (u0, v0), px.
    u0_px: float = 257.0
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

    def intrinsic_matrix(self) -> np.ndarray:
        return intrinsic_matrix(self.focal_length_mm, self.ku_px_per_mm, self.kv_px_per_mm, self.u0_px,
                                self.v0_px, math.radians(self.phi_deg))


@dc.dataclass
class TargetConfig:
    """Four coplanar, non-collinear target points."""

    # Points O_1..O_4 in the target frame T (m); their z must be 0 (the plane π).
    points: list[list[float]] = dc.field(default_factory=lambda: [
        [-0.040, -0.040, 0.0], [0.042, -0.036, 0.0], [0.045, 0.040, 0.0], [-0.036, 0.044, 0.0]])
    # Pose X_WT of the target frame in the world.
    pose: Transform = dc.field(default_factory=Transform)
    # Radius of the coloured marker discs centred on the points (rendered camera), m.
    marker_radius_m: float = 0.008


@dc.dataclass
class GainsConfig:
    """Planner and controller gains (section 5)."""

    # Planner gain k1 of K(Υ_d) = k1 (LᵀL)⁻¹ (eq. 28).
    k1: float = 400000.0
    # Diagonal of the NF gain K (eq. C.3), 8 entries.
    K: list[float] = dc.field(default_factory=lambda: [10.0, 10.0, 10.0, 18.0, 13.0, 15.0, 10.0, 10.0])
    # NF exponent κ (eq. C.4).
    kappa: float = 8.0
    # Diagonals of K_v and K_ω (eqs. 40–41).
    K_v: list[float] = dc.field(default_factory=lambda: [1.0, 1.0, 1.0])
    K_omega: list[float] = dc.field(default_factory=lambda: [0.3, 0.3, 0.3])
    # Adaptation gain k2 (eq. 42).
    k2: float = 0.04


@dc.dataclass
class SpeedLimitsConfig:
    """Speed bounds for running on a robot (0 = off). See ``nfvs_drake.time_scaling``."""

    # Time scaling of the planner (eq. 28 times s > 0): bound on the desired camera twist
    # of eq. (B.3), m/s and rad/s.
    planner_v_max_mps: float = 0.0
    planner_omega_max_radps: float = 0.0
    # Upper bound of the unknown goal depth z1* (m) used to evaluate eq. (B.3).
    z1_star_max_m: float = 1.0
    # Whole-vector saturation of the controller's commanded twist (direction kept), m/s, rad/s.
    twist_v_max_mps: float = 0.0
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
    # Period of the camera-twist -> joint-velocity conversion (zero-order hold), s.
    control_period_s: float = 0.005
    # Joint PD gains of Drake's InverseDynamicsController (1/s^2 and 1/s).
    kp: float = 400.0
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
class Scenario:
    """One visual-servo run (see the module docstring for frames and units)."""

    # Short name used for output folders and tables.
    name: str = "custom"
    # Free text: what the task is and how its poses were chosen.
    description: str = ""
    camera: CameraConfig = dc.field(default_factory=CameraConfig)
    # The visibility set D of the navigation function (C.1), px.
    image_bounds: ImageBounds = dc.field(default_factory=ImageBounds)
    target: TargetConfig = dc.field(default_factory=TargetConfig)
    # X_WG: the goal camera pose F* in the world.
    goal_camera_pose: Transform = dc.field(default_factory=Transform)
    # X_GC(0): the initial camera pose relative to the goal camera.
    initial_camera_in_goal: Transform = dc.field(default_factory=Transform)
    gains: GainsConfig = dc.field(default_factory=GainsConfig)
    # Initial depth estimate ẑ1*(0), m (eq. 42).
    z1_hat_initial_m: float = 0.3
    # Prior (best guess) of the plane normal n* in the goal camera frame (footnote 2).
    n_star_prior: list[float] = dc.field(default_factory=lambda: [0.0, 0.0, 1.0])
    # Simulated time, s.
    duration_s: float = 10.0
    # Drake integrator settings (error-controlled RK3 by default).
    simulator: SimulatorConfig = dc.field(default_factory=lambda: SimulatorConfig(
        integration_scheme="runge_kutta3", accuracy=1e-4, max_step_size=0.05, use_error_control=True))
    # Period of the logged signals, s; 0 logs at every integrator step (no extra steps).
    log_period_s: float = 0.0
    # Feature error (px, max over the 8 coordinates) under which the run counts as converged.
    convergence_threshold_px: float = 1.0
    # The planner holds Υ_d once φ falls below this; it spares the integrator the stiff tail
    # of eq. (28) after arrival. φ = 1e-10 means p̄_d within 1.1e-3 px of p̄* (max over the
    # 8 coordinates, paper gains; φ scales with the squared error: 1e-14 ↔ 1e-5 px). At
    # 1e-14 (0.2's value) task 3's desired image never got there: RK3 at its stability limit
    # of the stiff tail (≈ 460 s⁻¹) kept φ at ≈ 3e-12 for 10 s. 0 = never hold.
    planner_phi_hold: float = 1e-10
    # Speed limits (time scaling of the planner, saturation of the commanded twist).
    speed_limits: SpeedLimitsConfig = dc.field(default_factory=SpeedLimitsConfig)
    # What carries the camera (free-flying or the iiwa arm).
    robot: RobotConfig = dc.field(default_factory=RobotConfig)
    # ``nf``: the paper's planner + adaptive controller; ``ibvs``, ``pbvs``, ``2.5d``: the
    # baselines of nfvs_drake.core.baseline_laws, regulating straight to the goal image
    # (``hbvs``, the old name of ``2.5d``, still loads with a deprecation warning).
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
    planner_stall_ratio: float = 1e-6
    planner_stall_time_s: float = 0.5

    # ----- derived quantities -----
    def A(self) -> np.ndarray:
        return self.camera.intrinsic_matrix()

    def target_points_world(self) -> np.ndarray:
        X_WT = self.target.pose.GetDeterministicValue()
        return X_WT.multiply(np.asarray(self.target.points, dtype=float).T).T

    def X_WG(self) -> RigidTransform:
        return self.goal_camera_pose.GetDeterministicValue()

    def X_WC_initial(self) -> RigidTransform:
        return self.X_WG().multiply(self.initial_camera_in_goal.GetDeterministicValue())

    def points_in_camera(self, X_WC: RigidTransform) -> np.ndarray:
        return X_WC.inverse().multiply(self.target_points_world().T).T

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


__all__ = ["BaselineConfig", "CameraConfig", "GainsConfig", "RobotConfig", "Scenario", "ScenarioError",
           "SpeedLimitsConfig", "TargetConfig"]
