"""Checks of a :class:`~nfvs_drake.scenarios.schema.Scenario` before it is simulated.

:func:`validate` raises :class:`~nfvs_drake.scenarios.schema.ScenarioError` with a message
that names the field and says what to change, and normalises the kind fields to the
spellings of :mod:`nfvs_drake.kinds` (a deprecated spelling is replaced, with a warning).
"""

from __future__ import annotations

import dataclasses
import difflib
import math

import numpy as np
from pydrake.systems.analysis import GetIntegrationSchemes

from ..core.camera_model import project_points
from ..core.frame_rate_bound import gains_refused
from ..core.homography import estimate_projective_homography
from ..core.navigation_function import ImageBounds
from ..kinds import (
    CameraKind,
    ControllerKind,
    DistortionModel,
    FilterKind,
    IbvsDepth,
    IbvsInteraction,
    KindError,
    RobotKind,
    TargetKind,
    parse_kind,
)
from ..robot.iiwa_model import RobotModelError, model_url_from
from .hardware_checks import check_hardware
from .lab_checks import apply_files, check_board, check_lens
from .schema import Scenario, ScenarioError


def validate(s: Scenario) -> Scenario:
    """Check ``s`` (and normalise its kind fields in place); returns ``s``."""
    def fail(msg):
        raise ScenarioError(f"scenario '{s.name}': {msg}")

    with np.errstate(over="ignore", invalid="ignore"):  # absurd magnitudes are reported by the checks
        for check in (apply_files, _check_numbers, _check_kinds, check_board, check_lens, _check_target,
                      _check_camera, _check_gains, _check_normal_estimator, _check_run, _check_baseline, _check_robot, check_hardware,
                      _check_views):
            message = check(s)
            if message:
                fail(message)
    return s


def _numbers(node, path: str):
    """(dotted field, value) of every number and number list in a schema dataclass."""
    for f in dataclasses.fields(node):
        value, name = getattr(node, f.name), f"{path}{f.name}"
        if dataclasses.is_dataclass(value):
            yield from _numbers(value, f"{name}.")
        elif isinstance(value, (int, float, list)) and not isinstance(value, bool):
            yield name, value


def _check_numbers(s: Scenario) -> str | None:
    """Every number finite (a NaN or inf gain, duration or coordinate is never meant),
    the integral fields integral and positive, the poses deterministic and finite, the
    integrator settings usable."""
    for name, value in _numbers(s, ""):
        arr = np.asarray(value, dtype=object).ravel()
        if not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in arr):
            return f"{name} must hold numbers, got {value!r}"
        if not np.all(np.isfinite(np.asarray(arr, dtype=float))):
            return f"{name} must be finite, got {value!r}"
    for name in ("width", "height"):
        value = getattr(s.camera, name)
        if not (isinstance(value, int) and value > 0):
            return f"camera.{name} must be a positive whole number of px, got {value!r}"
    for name in ("goal_camera_pose", "initial_camera_in_goal", "target.pose", "robot.camera_mount"):
        pose = s
        for part in name.split("."):
            pose = getattr(pose, part)
        if not pose.IsDeterministic():
            return f"{name} must be a deterministic pose (random poses belong to a Monte Carlo spec)"
        try:
            X = pose.GetDeterministicValue().GetAsMatrix4()
        except (RuntimeError, ValueError) as err:  # e.g. a NaN or inf angle
            return f"{name} must have a finite translation and rotation ({str(err).splitlines()[0]})"
        if not np.all(np.isfinite(X)):
            return f"{name} must have a finite translation and rotation"
    sim = s.simulator
    for name in ("accuracy", "max_step_size", "target_realtime_rate", "start_time"):
        value = getattr(sim, name)
        if not math.isfinite(value) or value < 0 or (name in ("accuracy", "max_step_size") and value == 0):
            return (f"simulator.{name} must be a finite number "
                    f"{'> 0' if name in ('accuracy', 'max_step_size') else '>= 0'}, got {value!r}")
    if sim.start_time != 0:
        return "simulator.start_time must be 0 (a run starts at t = 0)"
    if sim.integration_scheme not in GetIntegrationSchemes():
        close = difflib.get_close_matches(sim.integration_scheme, GetIntegrationSchemes(), n=1)
        hint = f"did you mean '{close[0]}'?" if close else f"use one of {', '.join(GetIntegrationSchemes())}"
        return f"simulator.integration_scheme '{sim.integration_scheme}' is not one of Drake's; {hint}"
    return None


def _check_kinds(s: Scenario) -> str | None:
    try:
        s.controller = parse_kind(ControllerKind, s.controller, "controller").value
        s.camera.kind = parse_kind(CameraKind, s.camera.kind, "camera.kind").value
        s.robot.kind = parse_kind(RobotKind, s.robot.kind, "robot.kind").value
        s.baseline.ibvs_interaction = parse_kind(IbvsInteraction, s.baseline.ibvs_interaction,
                                                 "baseline.ibvs_interaction").value
        s.baseline.ibvs_depth = parse_kind(IbvsDepth, s.baseline.ibvs_depth, "baseline.ibvs_depth").value
        s.target.kind = parse_kind(TargetKind, s.target.kind, "target.kind").value
        s.camera.distortion_model = parse_kind(DistortionModel, s.camera.distortion_model,
                                               "camera.distortion_model").value
        s.measurement_filter.kind = parse_kind(FilterKind, s.measurement_filter.kind, "measurement_filter.kind").value
    except KindError as err:
        return str(err)
    return None


def _check_target(s: Scenario) -> str | None:
    pts = np.asarray(s.target.points, dtype=float)
    if pts.shape != (4, 3):
        return f"target.points must be 4 points [x, y, z] in m, got shape {pts.shape}"
    if not np.all(np.isfinite(pts)):
        return "target.points contain NaN or inf"
    if np.any(np.abs(pts[:, 2]) > 1e-12):
        return "target.points must lie on the target plane z = 0 (they are coplanar by assumption, section 2)"
    try:
        estimate_projective_homography(pts[:, :2], pts[:, :2])
    except ValueError as err:
        return f"target.points: {err}"
    if not s.target.marker_radius_m > 0:
        return "target.marker_radius_m must be positive (m)"
    n = np.asarray(s.n_star_prior, dtype=float)
    with np.errstate(over="ignore"):
        size = np.linalg.norm(n) if n.shape == (3,) else 0.0
    if n.shape != (3,) or not np.all(np.isfinite(n)) or not 0 < size < np.inf:
        return "n_star_prior must be a non-zero 3-vector of finite length (its direction is the prior normal)"
    return None


def _check_camera(s: Scenario) -> str | None:
    try:
        s.A()
    except ValueError as err:
        return f"camera: {err}"
    b, c = s.image_bounds, s.camera
    if not (b.u_max > b.u_min and b.v_max > b.v_min):
        return "image_bounds must satisfy u_max > u_min and v_max > v_min"
    # Left at its default (the paper's 512 × 512 image) for a camera of another size — a
    # calibration file's — the visibility set D becomes that camera's whole image.
    if b == ImageBounds() and (b.u_max, b.v_max) != (c.width, c.height):
        b.u_max, b.v_max = float(c.width), float(c.height)
    if b.u_min < 0 or b.v_min < 0 or b.u_max > c.width or b.v_max > c.height:
        return (f"image_bounds (u {b.u_min:g}..{b.u_max:g}, v {b.v_min:g}..{b.v_max:g} px) exceed the camera's "
                f"{c.width}×{c.height} image; set them inside it (e.g. u_max: {c.width}, v_max: {c.height})")
    if not (c.frame_rate_hz > 0 and c.features_lost_hold_s >= 0):
        return "camera.frame_rate_hz must be positive and camera.features_lost_hold_s >= 0"
    if not c.pixel_noise_px >= 0:
        return f"camera.pixel_noise_px must be >= 0 (a standard deviation in px), got {c.pixel_noise_px}"
    if c.pixel_noise_px > 0 and c.kind == CameraKind.RENDERED:
        return "camera.pixel_noise_px applies to the ideal camera (the rendered camera's noise is its images'); set it to 0"
    if not (isinstance(c.noise_seed, int) and c.noise_seed >= 0):
        return f"camera.noise_seed must be an integer >= 0, got {c.noise_seed!r}"
    cal = s.calibration
    if len(cal.focal_length_error) != 2 or len(cal.principal_point_offset_px) != 2:
        return "calibration.focal_length_error and calibration.principal_point_offset_px need 2 entries (u, v)"
    if not all(-0.5 < e < 0.5 for e in cal.focal_length_error):
        return (f"calibration.focal_length_error must be relative errors in (-0.5, 0.5), got "
                f"{cal.focal_length_error}")
    if not all(abs(d) < 0.5 * min(c.width, c.height) for d in cal.principal_point_offset_px):
        return (f"calibration.principal_point_offset_px must stay within half the image size, got "
                f"{cal.principal_point_offset_px}")
    return None


def _check_normal_estimator(s: Scenario) -> str | None:
    """The ``normal_estimator`` section's values, as the estimator checks them (the message names the field)."""
    c = s.normal_estimator
    try:
        c.settings(c.pixel_noise_px, c.continuous_frame_interval_s)
    except (TypeError, ValueError) as err:
        return str(err)
    return None


def _check_gains(s: Scenario) -> str | None:
    g = s.gains
    if len(g.K) != 8 or min(g.K) <= 0:
        return "gains.K must have 8 positive diagonal entries"
    if len(g.K_v) != 3 or len(g.K_omega) != 3 or min(*g.K_v, *g.K_omega) <= 0:
        return "gains.K_v and gains.K_omega must have 3 positive entries each"
    for name in ("k1", "k2", "kappa"):
        if not getattr(g, name) > 0:
            return f"gains.{name} must be positive"
    if not s.z1_hat_initial_m > 0:
        return "z1_hat_initial_m must be a positive depth in m"
    lim = s.speed_limits
    if min(lim.planner_v_max_mps, lim.planner_omega_max_radps, lim.twist_v_max_mps, lim.twist_omega_max_radps) < 0:
        return "speed_limits: bounds must be >= 0 (0 switches a bound off)"
    if not lim.z1_star_max_m > 0:
        return "speed_limits.z1_star_max_m must be a positive depth bound in m"
    if s.controller == ControllerKind.NF and s.measures_at_frame_rate() and s.camera.frame_rate_hz > 0:
        return gains_refused(g.K_v, g.K_omega, s.z1_hat_initial_m, 1.0 / s.camera.frame_rate_hz)
    return None


def _check_run(s: Scenario) -> str | None:
    if not s.duration_s > 0:
        return "duration_s must be positive"
    if not s.log_period_s >= 0:
        return "log_period_s must be >= 0 (0 logs every integrator step)"
    if not s.divergence_depth_factor > 1:
        return "divergence_depth_factor must be > 1"
    if not 0 <= s.self_occlusion_gamma < 1:
        return "self_occlusion_gamma must be in [0, 1) (γ = d/d* is 1 at the goal)"
    if not (s.planner_stall_phi > 0 and 0 <= s.planner_stall_ratio < 1 and s.planner_stall_time_s > 0):
        return "planner_stall_phi and planner_stall_time_s must be positive, planner_stall_ratio in [0, 1)"
    if not s.workspace_max_distance_m >= 0:
        return "workspace_max_distance_m must be >= 0 (m from the goal camera; 0 = no bound)"
    start = s.initial_goal_distance_m()
    if s.workspace_max_distance_m > 0 and start >= s.workspace_max_distance_m:
        return (f"workspace_max_distance_m: the initial camera is already {start:.3g} m from the goal, "
                f"outside the bound of {s.workspace_max_distance_m:g} m")
    return None


def _check_baseline(s: Scenario) -> str | None:
    if not (s.baseline.gain > 0 and s.baseline.depth_estimate_m > 0):
        return "baseline.gain and baseline.depth_estimate_m must be positive"
    return None


def _check_robot(s: Scenario) -> str | None:
    r = s.robot
    if not (r.control_period_s > 0 and r.kp > 0 and r.kd > 0):
        return "robot.control_period_s, robot.kp and robot.kd must be positive"
    if not 0 < r.joint_velocity_fraction <= 1:
        return "robot.joint_velocity_fraction must be in (0, 1]"
    if not r.joint_limit_margin_rad >= 0:
        return "robot.joint_limit_margin_rad must be >= 0"
    if r.kind == RobotKind.IIWA:
        try:
            model_url_from(r.model_url)
        except RobotModelError as err:
            return f"robot.model_url: {err}"
    if len(r.ik_seed_deg) != 7:
        return "robot.ik_seed_deg must have 7 joint angles (deg)"
    return None


def _check_views(s: Scenario) -> str | None:
    """The goal and initial images: every point in front of the camera and inside the
    image, in general position; with the rendered camera no marker cut by the border."""
    bounds = s.image_bounds
    for label, field, X in (("goal", "goal_camera_pose", s.X_WG()),
                            ("initial", "initial_camera_in_goal", s.X_WC_initial())):
        height = s.height_above_board_m(X)
        if height <= 0:
            return (f"{field}: the {label} camera is behind the board (z = {height:.3f} m in the "
                    "target frame T): the markers are printed on the board's +z_T face, so it sees only the back; "
                    "move the camera to the +z_T side or turn the board (target.pose)")
        P = s.points_in_camera(X)
        if np.any(P[:, 2] <= 1e-6):
            return (f"{field}: the {label} camera has target point(s) {np.flatnonzero(P[:, 2] <= 1e-6).tolist()} "
                    "at or behind it; the camera must look at the target plane from its front side")
        p = project_points(s.A(), P)
        margin = bounds.border_margin(p)
        if margin <= 0:
            return (f"{field}: in the {label} image a target point is outside image_bounds (margin {margin:.1f} px); "
                    "move the camera so all four points are visible")
        try:
            estimate_projective_homography(p, p)
        except ValueError as err:
            return f"{field}: the {label} image: {err}"
        if s.camera.kind == CameraKind.RENDERED:
            r_px = s.A()[0, 0] * s.target.marker_radius_m / P[:, 2]
            m_px = np.array([bounds.border_margin(q) for q in p])
            bad = np.flatnonzero(r_px + 1.0 >= m_px)
            if len(bad):
                return (f"{field}: rendered camera: in the {label} image marker(s) {bad.tolist()} (radius about "
                        f"{r_px.max():.0f} px) would be cut by the image border; use a smaller "
                        "target.marker_radius_m or move the markers inside the image")
    return None


__all__ = ["validate"]
