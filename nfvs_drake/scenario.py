"""Scenario configuration: dataclasses loadable with ``pydrake.common.yaml.yaml_load_typed``.

A scenario fixes the camera (eq. 56), the image bounds of the visibility set D (App. C),
the planar 4-point target, the goal and initial camera poses, the gains of the planner
(k1, K, κ; eqs. 28, C.3–C.4) and controller (K_v, K_ω, k2; eqs. 40–42), ẑ1*(0), the
duration and Drake's ``SimulatorConfig``.

Frames: W is the world; the target points are given in the target frame T (on its
z = 0 plane) placed at ``target.pose`` (X_WT). Camera frames follow Drake and the paper:
+z along the optical axis, +x right, +y down. ``goal_camera_pose`` is X_WG (the frame
F*) and ``initial_camera_in_goal`` is X_GC(0), the initial camera pose relative to the
goal camera, which is how the paper's tasks are stated.
"""


import copy
import dataclasses as dc
import math
from pathlib import Path

import numpy as np
from pydrake.common.schema import Rotation, Transform
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed
from pydrake.math import RigidTransform
from pydrake.systems.analysis import SimulatorConfig

from .camera_model import intrinsic_matrix, project_points
from .homography import estimate_projective_homography
from .navigation_function import ImageBounds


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
    kind: str = "ideal"
    # Frame rate of the rendered camera (sample-and-hold of the detected features), Hz.
    frame_rate_hz: float = 30.0
    # After the detector loses a marker the arm holds for this long, then the run ends, s.
    features_lost_hold_s: float = 0.5

    def intrinsic_matrix(self) -> np.ndarray:
        return intrinsic_matrix(self.focal_length_mm, self.ku_px_per_mm, self.kv_px_per_mm, self.u0_px,
                                self.v0_px, math.radians(self.phi_deg))


@dc.dataclass
class ImageBoundsConfig:
    """The visibility set D of the navigation function (C.1), px."""

    u_min: float = 0.0
    u_max: float = 512.0
    v_min: float = 0.0
    v_max: float = 512.0

    def to_bounds(self) -> ImageBounds:
        return ImageBounds(self.u_min, self.u_max, self.v_min, self.v_max)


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

    def planner_limits(self):
        from .time_scaling import SpeedLimits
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
    """Settings of the baseline controllers (``controller: ibvs | pbvs | hbvs``)."""

    # Gain λ of the exponential regulation, 1/s.
    gain: float = 1.0
    # Estimate of the goal depth z1* the baselines use (they do not adapt it), m.
    depth_estimate_m: float = 0.4
    # IBVS interaction matrix at the ``current``, ``desired`` or ``mean`` features.
    ibvs_interaction: str = "current"
    # IBVS depths: ``goal`` (Z = Z*), ``estimated`` (Z*/α_i from the homography) or ``true``.
    ibvs_depth: str = "estimated"


@dc.dataclass
class RobotConfig:
    """What carries the camera. World frame W = the robot base frame for ``iiwa``."""

    # ``free_flying``: the camera moves with its commanded twist (eq. 14);
    # ``iiwa``: the camera rides a simulated KUKA LBR iiwa 14 (nfvs_drake.iiwa_diagram).
    kind: str = "free_flying"
    # Robot model URL; the default ships with nfvs-drake and loads offline.
    model_url: str = "package://nfvs_drake_models/iiwa14/iiwa14.sdf"
    # Extra packages for model_url: name -> folder holding its package.xml.
    packages: dict[str, str] = dc.field(default_factory=dict)
    # X_L7C: the camera frame relative to iiwa_link_7 (flange), m / deg: 6 cm along the
    # flange axis, optical axis = z_L7, image x axis = -x_L7.
    camera_mount: Transform = dc.field(default_factory=lambda: Transform(
        translation=[0.0, 0.0, 0.06], rotation=Rotation(value=Rotation.Rpy(deg=[0.0, 0.0, 180.0]))))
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
    image_bounds: ImageBoundsConfig = dc.field(default_factory=ImageBoundsConfig)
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
    # The planner holds Υ_d once φ falls below this (≈ 4e-6 px image error at 1e-14); it
    # spares the integrator the stiff tail of eq. (28) after arrival. 0 = never hold.
    planner_phi_hold: float = 1e-14
    # Speed limits (time scaling of the planner, saturation of the commanded twist).
    speed_limits: SpeedLimitsConfig = dc.field(default_factory=SpeedLimitsConfig)
    # What carries the camera (free-flying or the iiwa arm).
    robot: RobotConfig = dc.field(default_factory=RobotConfig)
    # ``nf``: the paper's planner + adaptive controller; ``ibvs``, ``pbvs``, ``hbvs``: the
    # baselines of nfvs_drake.baseline_laws, regulating straight to the goal image.
    controller: str = "nf"
    baseline: BaselineConfig = dc.field(default_factory=BaselineConfig)
    # A run ends as ``diverged`` when a target point gets this many times z1* away, -.
    divergence_depth_factor: float = 20.0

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


def validate(s: Scenario) -> Scenario:
    """Check a scenario and raise :class:`ScenarioError` with an actionable message."""
    def fail(msg):
        raise ScenarioError(f"scenario '{s.name}': {msg}")

    pts = np.asarray(s.target.points, dtype=float)
    if pts.shape != (4, 3):
        fail(f"target.points must be 4 points [x, y, z] in m, got shape {pts.shape}")
    if not np.all(np.isfinite(pts)):
        fail("target.points contain NaN or inf")
    if np.any(np.abs(pts[:, 2]) > 1e-12):
        fail("target.points must lie on the target plane z = 0 (they are coplanar by assumption, section 2)")
    try:
        estimate_projective_homography(pts[:, :2], pts[:, :2])
    except ValueError as err:
        fail(f"target.points: {err}")
    try:
        s.A()
    except ValueError as err:
        fail(f"camera: {err}")
    b = s.image_bounds
    if not (b.u_max > b.u_min and b.v_max > b.v_min):
        fail("image_bounds must satisfy u_max > u_min and v_max > v_min")
    bounds = b.to_bounds()
    if len(s.gains.K) != 8 or min(s.gains.K) <= 0:
        fail("gains.K must have 8 positive diagonal entries")
    if len(s.gains.K_v) != 3 or len(s.gains.K_omega) != 3 or min(*s.gains.K_v, *s.gains.K_omega) <= 0:
        fail("gains.K_v and gains.K_omega must have 3 positive entries each")
    for name in ("k1", "k2", "kappa"):
        if not getattr(s.gains, name) > 0:
            fail(f"gains.{name} must be positive")
    if not s.z1_hat_initial_m > 0:
        fail("z1_hat_initial_m must be a positive depth in m")
    if not s.duration_s > 0:
        fail("duration_s must be positive")
    if not s.log_period_s >= 0:
        fail("log_period_s must be >= 0 (0 logs every integrator step)")
    lim = s.speed_limits
    if min(lim.planner_v_max_mps, lim.planner_omega_max_radps, lim.twist_v_max_mps, lim.twist_omega_max_radps) < 0:
        fail("speed_limits: bounds must be >= 0 (0 switches a bound off)")
    if not lim.z1_star_max_m > 0:
        fail("speed_limits.z1_star_max_m must be a positive depth bound in m")
    if s.controller not in ("nf", "ibvs", "pbvs", "hbvs"):
        fail(f"controller must be one of nf, ibvs, pbvs, hbvs; got '{s.controller}'")
    bl = s.baseline
    if not (bl.gain > 0 and bl.depth_estimate_m > 0):
        fail("baseline.gain and baseline.depth_estimate_m must be positive")
    if bl.ibvs_interaction not in ("current", "desired", "mean"):
        fail(f"baseline.ibvs_interaction must be current, desired or mean; got '{bl.ibvs_interaction}'")
    if bl.ibvs_depth not in ("goal", "estimated", "true"):
        fail(f"baseline.ibvs_depth must be goal, estimated or true; got '{bl.ibvs_depth}'")
    if not s.divergence_depth_factor > 1:
        fail("divergence_depth_factor must be > 1")
    c = s.camera
    if c.kind not in ("ideal", "rendered"):
        fail(f"camera.kind must be 'ideal' or 'rendered', got '{c.kind}'")
    if c.kind == "rendered" and s.robot.kind != "iiwa":
        fail("camera.kind 'rendered' needs robot.kind 'iiwa' (the RgbdSensor rides the arm)")
    if not (c.frame_rate_hz > 0 and c.features_lost_hold_s >= 0):
        fail("camera.frame_rate_hz must be positive and camera.features_lost_hold_s >= 0")
    if not s.target.marker_radius_m > 0:
        fail("target.marker_radius_m must be positive (m)")
    if c.kind == "rendered":
        for label, X in (("goal", s.X_WG()), ("initial", s.X_WC_initial())):
            P = s.points_in_camera(X)
            if np.all(P[:, 2] > 0):
                r_px = s.A()[0, 0] * s.target.marker_radius_m / P[:, 2]
                m_px = np.array([bounds.border_margin(p) for p in project_points(s.A(), P)])
                bad = np.flatnonzero(r_px + 1.0 >= m_px)
                if len(bad):
                    fail(f"rendered camera: in the {label} image marker(s) {bad.tolist()} (radius about "
                         f"{r_px.max():.0f} px) would be cut by the image border; use a smaller "
                         "target.marker_radius_m or move the markers inside the image")
    r = s.robot
    if r.kind not in ("free_flying", "iiwa"):
        fail(f"robot.kind must be 'free_flying' or 'iiwa', got '{r.kind}'")
    if not (r.control_period_s > 0 and r.kp > 0 and r.kd > 0):
        fail("robot.control_period_s, robot.kp and robot.kd must be positive")
    if not 0 < r.joint_velocity_fraction <= 1:
        fail("robot.joint_velocity_fraction must be in (0, 1]")
    if not r.joint_limit_margin_rad >= 0:
        fail("robot.joint_limit_margin_rad must be >= 0")
    if len(r.ik_seed_deg) != 7:
        fail("robot.ik_seed_deg must have 7 joint angles (deg)")
    n = np.asarray(s.n_star_prior, dtype=float)
    if n.shape != (3,) or not np.all(np.isfinite(n)) or np.linalg.norm(n) == 0:
        fail("n_star_prior must be a non-zero 3-vector")
    for label, X in (("goal", s.X_WG()), ("initial", s.X_WC_initial())):
        P = s.points_in_camera(X)
        if np.any(P[:, 2] <= 1e-6):
            fail(f"the {label} camera has target point(s) {np.flatnonzero(P[:, 2] <= 1e-6).tolist()} at or behind it; "
                 "the camera must look at the target plane from its front side")
        p = project_points(s.A(), P)
        margin = bounds.border_margin(p)
        if margin <= 0:
            fail(f"in the {label} image a target point is outside the image bounds (margin {margin:.1f} px); "
                 "move the camera so all four points are visible")
        try:
            estimate_projective_homography(p, p)
        except ValueError as err:
            fail(f"{label} image: {err}")
    return s


def load_scenario(path_or_text: str | Path) -> Scenario:
    """Load and validate a scenario YAML file (or YAML text)."""
    p = Path(path_or_text)
    try:
        if p.suffix in (".yaml", ".yml"):
            if not p.exists():
                raise ScenarioError(f"scenario file '{p}' does not exist")
            s = yaml_load_typed(schema=Scenario, filename=str(p))
        else:
            s = yaml_load_typed(schema=Scenario, data=str(path_or_text))
    except ScenarioError:
        raise
    except Exception as err:  # yaml_load_typed raises RuntimeError for schema errors
        raise ScenarioError(f"invalid scenario {'file ' + str(p) if p.suffix else 'text'}: {err}") from None
    return validate(s)


def dump_scenario(s: Scenario, header: str = "") -> str:
    text = yaml_dump_typed(s)
    if header:
        text = "".join(f"# {line}\n" if line else "#\n" for line in header.splitlines()) + text
    return text


# ----------------------------------------------------------------------------------------
# Built-in scenarios: the four tasks of section 5 (Gans, Hutchinson & Corke 2003).
# ----------------------------------------------------------------------------------------
_K_A = [10.0, 10.0, 10.0, 18.0, 13.0, 15.0, 10.0, 10.0]  # tasks 1 and 4
_K_B = [30.0, 20.0, 10.0, 28.0, 33.0, 25.0, 10.0, 40.0]  # tasks 2 and 3
GOAL_DEPTH_M = 0.4


def _goal_pose() -> Transform:
    # Camera 0.4 m above the target, looking straight down (optical axis = −z_W).
    return Transform(translation=[0.0, 0.0, GOAL_DEPTH_M], rotation=Rotation(value=Rotation.Rpy(deg=[180.0, 0.0, 0.0])))


def _transform(xyz, rpy_deg) -> Transform:
    return Transform(translation=list(map(float, xyz)), rotation=Rotation(value=Rotation.Rpy(deg=list(map(float, rpy_deg)))))


def _task(name, description, X_GC0: Transform, k1, k2, K, duration) -> Scenario:
    return Scenario(name=name, description=description, goal_camera_pose=_goal_pose(), initial_camera_in_goal=X_GC0,
                    gains=GainsConfig(k1=k1, k2=k2, K=list(K)), duration_s=duration)


def max_y_rotation_deg(base: Scenario, margin_px: float = 10.0, step_deg: float = 0.1) -> float:
    """Largest pure rotation about the camera y-axis (deg, multiple of ``step_deg``) that
    keeps every point at least ``margin_px`` inside the image at t = 0."""
    s = copy.deepcopy(base)
    bounds = s.image_bounds.to_bounds()
    angle = 0.0
    while True:
        s.initial_camera_in_goal = _transform([0, 0, 0], [0, angle + step_deg, 0])
        if bounds.border_margin(s.initial_features()) < margin_px:
            return round(angle, 6)
        angle += step_deg


def builtin_scenarios() -> dict[str, Scenario]:
    """The paper's four tasks with its camera and per-task gains (section 5)."""
    t3 = _task("task3", "", _transform([0, 0, 0], [0, 0, 0]), 1e6, 0.04, _K_B, 10.0)
    y_deg = max_y_rotation_deg(t3)
    t3.initial_camera_in_goal = _transform([0, 0, 0], [0, y_deg, 0])
    t3.description = (f"Task 3, camera y-axis rotation: a pure rotation of {y_deg:.1f} deg about the camera y-axis, "
                      "the largest (0.1 deg steps) that keeps every point >= 10 px inside the image at t = 0. "
                      "Paper gains of section 5.3.")
    tasks = [
        _task("task1", "Task 1, optical-axis rotation: a pure rotation of 90 deg about the optical axis (camera z). "
              "Paper gains of section 5.1.", _transform([0, 0, 0], [0, 0, 90]), 4e5, 0.04, _K_A, 10.0),
        _task("task2", "Task 2, optical-axis translation: the camera starts 0.2 m behind the goal along its optical "
              "axis (initial depth 0.6 m = 1.5 x the goal depth 0.4 m). Paper gains of section 5.2.",
              _transform([0, 0, -0.2], [0, 0, 0]), 1e4, 0.0004, _K_B, 12.0),
        t3,
        _task("task4", "Task 4, general motion: relative to the goal camera, a rotation rpy (12, -10, 45) deg (about "
              "an oblique axis, 48 deg in all) and a translation (-0.011, 0.132, -0.082) m chosen so that the camera "
              "looks at the target centre from 0.5 m. Paper gains of section 5.4.",
              _transform([-0.011, 0.132, -0.082], [12, -10, 45]), 2e5, 0.004, _K_A, 10.0),
    ]
    tasks += [iiwa_variant(t) for t in tasks]
    tasks += stress_scenarios()
    return {s.name: s for s in sorted(tasks, key=lambda s: s.name)}


def _looking_at_target(base: Scenario, rpy_deg, distance_m: float) -> Transform:
    """X_GC(0) with rotation rpy (relative to the goal camera) whose optical axis passes
    through the target centroid at ``distance_m``."""
    from pydrake.math import RollPitchYaw

    c = base.points_in_camera(base.X_WG()).mean(axis=0)
    R = RollPitchYaw(np.radians(rpy_deg)).ToRotationMatrix().matrix()
    return _transform(c - R @ np.array([0.0, 0.0, distance_m]), rpy_deg)


def stress_scenarios() -> list[Scenario]:
    """Cases where classical visual servoing is known to misbehave (Chaumette 1998; Gans,
    Hutchinson & Corke 2003), free-flying camera: optical-axis rotations of 160° and 180°
    (task-1 gains) and a large general motion (task-4 gains)."""
    rot = [_task(f"rot{a}", f"Optical-axis rotation of {a} deg (camera z), no translation; task-1 gains. "
                 "IBVS retreats by 1/cos(theta/2) and diverges at 180 deg (Chaumette 1998).",
                 _transform([0, 0, 0], [0, 0, a]), 4e5, 0.04, _K_A, 15.0) for a in (160, 180)]
    g = _task("general_large", "", _transform([0, 0, 0], [0, 0, 0]), 2e5, 0.004, _K_A, 15.0)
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
    s.target.pose = _transform(IIWA_TARGET_XYZ_M, [0.0, 0.0, yaw])
    s.goal_camera_pose = _transform([IIWA_TARGET_XYZ_M[0], IIWA_TARGET_XYZ_M[1], GOAL_DEPTH_M],
                                    [180.0, 0.0, yaw])
    s.gains.k2 = t.gains.k2 / IIWA_K2_DIVISOR
    s.speed_limits = SpeedLimitsConfig(z1_star_max_m=1.5 * GOAL_DEPTH_M, **IIWA_PLANNER_LIMITS, **IIWA_TWIST_LIMITS)
    # Joint commands at 50 Hz (the camera runs at 30 Hz); error control at 1e-3 changes the
    # trajectories by < 0.01 px against 1e-4 (measured) and halves the cost.
    s.robot = RobotConfig(kind="iiwa", control_period_s=0.02, joint_velocity_fraction=0.95)
    s.simulator.accuracy = 1e-3
    if t.name == "task3":
        # Its points start 10 px from the border: 8 mm discs (25 px) would be cut there.
        s.target.marker_radius_m = 0.0025
    s.duration_s = 15.0
    return s


def get_scenario(name_or_path: str) -> Scenario:
    """A built-in scenario by name, or a YAML file path."""
    builtins = builtin_scenarios()
    if name_or_path in builtins:
        return validate(builtins[name_or_path])
    if Path(name_or_path).suffix in (".yaml", ".yml"):
        return load_scenario(name_or_path)
    raise ScenarioError(f"unknown scenario '{name_or_path}': use one of {sorted(builtins)} or a path to a .yaml file")
