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
    n = np.asarray(s.n_star_prior, dtype=float)
    if n.shape != (3,) or not np.all(np.isfinite(n)) or np.linalg.norm(n) == 0:
        fail("n_star_prior must be a non-zero 3-vector")
    bounds = b.to_bounds()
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
    return {s.name: s for s in sorted(tasks, key=lambda s: s.name)}


def get_scenario(name_or_path: str) -> Scenario:
    """A built-in scenario by name, or a YAML file path."""
    builtins = builtin_scenarios()
    if name_or_path in builtins:
        return validate(builtins[name_or_path])
    if Path(name_or_path).suffix in (".yaml", ".yml"):
        return load_scenario(name_or_path)
    raise ScenarioError(f"unknown scenario '{name_or_path}': use one of {sorted(builtins)} or a path to a .yaml file")
