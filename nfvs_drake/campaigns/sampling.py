"""Drawing a campaign's samples: initial poses and perturbations, resampled until feasible.

Sample ``i`` of a spec uses only the generator seeded by ``(spec.seed, i)``, so it is the
same whatever the number of workers, the engine or the order samples are drawn in. A draw
is rejected (and counted by reason) unless at t = 0:

- ``camera_behind_board``: the camera is on the board's printed side (+z of the target);
- ``grazing_view``: the camera is farther from the board plane than ``self_occlusion_gamma``
  × the goal distance (else the run would end at once as ``self_occlusion``, eq. 55);
- ``point_behind_camera``: every target point is in front of the camera;
- ``feature_near_border``: every feature is ``initial_pose.feature_margin_px`` inside the
  image bounds (and the goal image still fits, after a board tilt);
- ``outside_workspace``: the camera starts inside the workspace bound;
- ``unreachable``: (iiwa) the arm reaches the initial pose;
- ``invalid_scenario``: any other check of the scenario (e.g. a degenerate image).

The sample is a complete scenario (YAML text, loaded back before it is checked, so what
is checked is exactly what a worker or ``nfvs-drake run`` reads).
"""

from __future__ import annotations

import copy
import dataclasses
import math

import numpy as np
from pydrake.common.eigen_geometry import AngleAxis
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.systems.framework import DiagramBuilder

from ..builders.arm_plant import initial_posture, make_arm_plants
from ..kinds import RobotKind, TargetKind
from ..scenarios import Scenario, ScenarioError, dump_scenario, load_scenario, transform_from_rigid
from .spec import AxisDistribution, CampaignSpec, PoseMode
from .spec_io import CampaignSpecError

REJECTION_REASONS = ("camera_behind_board", "grazing_view", "point_behind_camera", "feature_near_border",
                     "outside_workspace", "unreachable", "invalid_scenario", "oblique_view")


@dataclasses.dataclass
class SampleParameters:
    """What was drawn for one sample (the columns of results.csv before the outcome)."""

    sample: int
    rotation_deg: float
    axis: list[float]  # unit, goal camera frame
    translation_m: list[float]  # goal camera frame (added after the rotation)
    pixel_noise_px: float
    focal_length_error: list[float]  # u, v
    principal_point_offset_px: list[float]  # u, v
    z1_hat_error: float
    board_tilt_deg: float
    attempts: int  # draws until this one was feasible
    rejections: dict[str, int]  # reason -> rejected draws (REJECTION_REASONS)
    variant: str = ""  # the spec's variant ('' without variants)
    tag_dropout: float = 0.0
    frame_rate_hz: float = 0.0  # of the camera, Hz
    target_scale: float = 1.0


@dataclasses.dataclass
class Sample:
    parameters: SampleParameters
    scenario_yaml: str  # the complete scenario (controller: the spec's first)


def _uniform(rng, r) -> float:
    lo, hi = float(r[0]), float(r[1])
    return lo if lo == hi else float(rng.uniform(lo, hi))


def _axis(rng, spec: CampaignSpec) -> np.ndarray:
    p = spec.initial_pose
    if p.axis == AxisDistribution.OPTICAL_AXIS:
        return np.array([0.0, 0.0, 1.0 if rng.uniform() < 0.5 else -1.0])
    if p.axis == AxisDistribution.FIXED:
        a = np.asarray(p.fixed_axis, dtype=float)
        return a / np.linalg.norm(a)
    v = rng.standard_normal(3)
    return v / np.linalg.norm(v)


def _draw(rng, spec: CampaignSpec, base: Scenario, index: int, attempt: int) -> tuple[SampleParameters, Scenario]:
    p, q = spec.initial_pose, spec.perturbations
    angle = _uniform(rng, p.rotation_deg)
    axis = _axis(rng, spec)
    offset = np.array([_uniform(rng, [-h, h]) for h in p.translation_m])
    sigma = _uniform(rng, q.pixel_noise_px)
    focal = [_uniform(rng, q.focal_length_error) for _ in range(2)]
    principal = [_uniform(rng, q.principal_point_offset_px) for _ in range(2)]
    z_err = _uniform(rng, q.z1_hat_error)
    tilt = _uniform(rng, q.board_tilt_deg)
    tilt_azimuth = float(rng.uniform(0.0, 2.0 * math.pi))
    noise_seed = int(np.random.SeedSequence([spec.seed, spec.draw_index_of(index), attempt]).generate_state(1)[0])
    # (drawn after the original draws, and only when not fixed: earlier specs keep their samples)
    dropout = _uniform(rng, q.tag_dropout)
    rate = _uniform(rng, q.frame_rate_hz) if q.frame_rate_hz else spec.camera_frame_rate_hz
    scale = _uniform(rng, q.target_scale)
    level = spec.noise_level_of(index)
    sigma = sigma if level is None else level
    variant = spec.variant_of(index)

    s = copy.deepcopy(base)
    s.name = f"{spec.name}_{index:04d}"
    if scale != 1.0:  # the target's size, about the target frame's origin
        b = s.target.board
        b.tag_size_m, b.gap_m, b.margin_m = b.tag_size_m * scale, b.gap_m * scale, b.margin_m * scale
        s.target.points = (np.asarray(s.target.points, dtype=float) * scale).tolist()
        s.target.marker_radius_m *= scale
        if s.target.kind == TargetKind.APRILTAG_BOARD:
            s.target.points = b.layout().outer_corners().tolist()
    if tilt > 0:  # about an axis in the board plane through the points' centroid (target frame)
        X_WT = s.target.pose.GetDeterministicValue()
        c = np.mean(np.asarray(s.target.points, dtype=float), axis=0)
        R = RotationMatrix(AngleAxis(math.radians(tilt), [math.cos(tilt_azimuth), math.sin(tilt_azimuth), 0.0]))
        s.target.pose = transform_from_rigid(X_WT.multiply(RigidTransform(R, c - R.multiply(c))))
    R_GC = RotationMatrix(AngleAxis(math.radians(angle), axis))
    if p.mode == PoseMode.ORBIT:
        centroid = s.points_in_camera(s.X_WG()).mean(axis=0)  # in the goal camera frame
        position = centroid - R_GC.multiply(centroid) + offset
    else:
        position = offset
    s.initial_camera_in_goal = transform_from_rigid(RigidTransform(R_GC, position))
    s.camera.pixel_noise_px = sigma
    s.camera.noise_seed = noise_seed
    s.camera.sampled = spec.is_sampled()
    s.camera.tag_dropout = dropout
    s.camera.frame_rate_hz = rate
    s.calibration.focal_length_error = focal
    s.calibration.principal_point_offset_px = principal
    s.z1_hat_initial_m = s.z1_star_true_m() * (1.0 + z_err)
    s.baseline.depth_estimate_m = s.z1_hat_initial_m
    s.workspace_max_distance_m = spec.workspace_max_distance_m
    s.controller = spec.controllers[0]
    s.description = (f"Campaign '{spec.name}' sample {index} (seed {spec.seed}) on {base.name}: initial rotation "
                     f"{angle:.2f} deg about {np.round(axis, 4).tolist()} ({p.mode}), translation "
                     f"{np.round(offset, 4).tolist()} m; pixel noise {sigma:.3g} px; focal-length error "
                     f"{np.round(focal, 4).tolist()}; principal-point offset {np.round(principal, 2).tolist()} px; "
                     f"ẑ1*(0) error {z_err:+.3f}; board tilt {tilt:.2f} deg"
                     + (f"; variant '{variant.name}'" if variant else "")
                     + (f"; tag dropout {dropout:.3g}" if dropout else "")
                     + (f"; target scale {scale:.3g}" if scale != 1.0 else "")
                     + (f"; {rate:g} Hz frames" if q.frame_rate_hz else "") + ".")
    params = SampleParameters(sample=index, rotation_deg=angle, axis=axis.tolist(), translation_m=offset.tolist(),
                              pixel_noise_px=sigma, focal_length_error=focal, principal_point_offset_px=principal,
                              z1_hat_error=z_err, board_tilt_deg=tilt, attempts=attempt + 1, rejections={},
                              variant=variant.name if variant else "", tag_dropout=dropout, frame_rate_hz=rate,
                              target_scale=scale)
    return params, s


def _rejection(s: Scenario, spec: CampaignSpec, arm_check) -> str | None:
    """The first reason (REJECTION_REASONS) the start of ``s`` is infeasible, else None."""
    height = s.height_above_board_m(s.X_WC_initial())
    if height <= 0:
        return "camera_behind_board"
    if height <= s.self_occlusion_gamma * s.height_above_board_m(s.X_WG()):
        return "grazing_view"
    limit = spec.initial_pose.max_view_angle_deg
    if limit < 90.0:  # the board seen too obliquely for a detector to read it
        X = s.X_WC_initial()
        ray = s.target_points_world().mean(axis=0) - X.translation()
        normal = s.target.pose.GetDeterministicValue().rotation().matrix()[:, 2]
        if math.degrees(math.acos(min(1.0, float(-ray @ normal) / float(np.linalg.norm(ray))))) > limit:
            return "oblique_view"
    for X in (s.X_WC_initial(), s.X_WG()):
        if np.any(s.points_in_camera(X)[:, 2] <= 0):
            return "point_behind_camera"
    margin = spec.initial_pose.feature_margin_px
    if (s.image_bounds.border_margin(s.initial_features()) < margin
            or s.image_bounds.border_margin(s.goal_features()) < margin):
        return "feature_near_border"
    if s.workspace_max_distance_m > 0 and s.initial_goal_distance_m() >= s.workspace_max_distance_m:
        return "outside_workspace"
    if arm_check is not None and not arm_check(s):
        return "unreachable"
    return None


class ArmReach:
    """Whether the iiwa reaches a scenario's goal and initial camera poses (IK), with the
    arm's plants built once."""

    def __init__(self, base: Scenario):
        # The builder owns the scene's plant and scene graph: it must live as long as they do.
        self._builder = DiagramBuilder()
        self._plants = make_arm_plants(base, self._builder)

    def __call__(self, s: Scenario) -> bool:
        try:
            initial_posture(s, self._plants.control_plant, self._plants.control_arm)
        except ScenarioError:
            return False
        return True


def draw_sample(spec: CampaignSpec, base: Scenario, index: int, arm_check=None) -> Sample:
    """Sample ``index``: drawn, written as YAML, loaded back and checked; resampled (same
    generator) until feasible. Raises CampaignSpecError after ``max_attempts`` draws."""
    rng = np.random.default_rng([spec.seed, spec.draw_index_of(index)])
    rejections = dict.fromkeys(REJECTION_REASONS, 0)
    for attempt in range(spec.initial_pose.max_attempts):
        params, s = _draw(rng, spec, base, index, attempt)
        reason = _rejection(s, spec, arm_check)
        text = None
        if reason is None:
            header = (f"Sample {index} of campaign '{spec.name}' (seed {spec.seed}); re-run it alone with\n"
                      f"  nfvs-drake run THIS_FILE            (controller {spec.controllers[0]})\n"
                      + "".join(f"  nfvs-drake run THIS_FILE --controller {c}\n" for c in spec.controllers[1:]))
            try:
                text = dump_scenario(s, header)
                load_scenario(text)  # the exact scenario a worker runs (poses round-trip through YAML)
            except ScenarioError:
                reason = "invalid_scenario"
        if reason is None:
            params.rejections = rejections
            return Sample(parameters=params, scenario_yaml=text)
        rejections[reason] += 1
    counts = ", ".join(f"{k} {v}" for k, v in rejections.items() if v)
    raise CampaignSpecError(
        f"campaign spec: sample {index}: no feasible start in initial_pose.max_attempts = "
        f"{spec.initial_pose.max_attempts} draws ({counts}); narrow initial_pose.rotation_deg or "
        "initial_pose.translation_m, or lower initial_pose.feature_margin_px")


def arm_check_for(spec: CampaignSpec, base: Scenario):
    """The reachability check of the spec's robot (None for the free-flying camera)."""
    return ArmReach(base) if spec.robot == RobotKind.IIWA else None


__all__ = ["REJECTION_REASONS", "ArmReach", "Sample", "SampleParameters", "arm_check_for", "draw_sample"]
