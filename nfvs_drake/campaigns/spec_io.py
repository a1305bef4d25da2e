"""Loading, checking and writing campaign specs; the base scenario a spec names."""

from __future__ import annotations

import copy
import math
from pathlib import Path

from pydrake.common.yaml import yaml_dump_typed, yaml_load, yaml_load_typed

from ..kinds import ControllerKind, KindError, RobotKind, parse_kind
from ..scenarios import Scenario, ScenarioError, apply_overlay, get_scenario
from ..scenarios.yaml_fields import check_yaml_fields
from .spec import AxisDistribution, CampaignSpec, CampaignVariant, PoseMode


class CampaignSpecError(ScenarioError):
    """A campaign spec that cannot be run; the message names the field."""


def _range(value, field: str, low: float = -math.inf, high: float = math.inf, unit: str = "") -> str | None:
    if len(value) != 2:
        return f"{field} must be a range [low, high]{unit}, got {value!r}"
    lo, hi = value
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return f"{field} must be finite, got {value!r}"
    if lo > hi:
        return f"{field}: low {lo:g} is above high {hi:g}; write [low, high]"
    if lo < low or hi > high:
        return f"{field} must lie within [{low:g}, {high:g}]{unit}, got {value!r}"
    return None


def _resolve(path_or_name: str, folder: Path) -> str:
    if path_or_name.endswith((".yaml", ".yml")) and not Path(path_or_name).is_absolute():
        return str((folder / path_or_name).resolve())
    return path_or_name


def check_spec(spec: CampaignSpec) -> CampaignSpec:
    """Raise CampaignSpecError naming the field unless ``spec`` can be run; normalises the
    controller and robot spellings. Returns ``spec``."""
    def fail(msg):
        raise CampaignSpecError(f"campaign spec: {msg}")

    try:
        spec.controllers = [parse_kind(ControllerKind, c, "controllers").value for c in spec.controllers]
        spec.robot = parse_kind(RobotKind, spec.robot, "robot").value
    except KindError as err:
        fail(str(err))
    if not spec.controllers:
        fail("controllers must name at least one of nf, ibvs, pbvs, 2.5d")
    if len(set(spec.controllers)) != len(spec.controllers):
        fail(f"controllers lists a controller twice: {spec.controllers}")
    for name in ("samples", "seed"):
        value = getattr(spec, name)
        if not (isinstance(value, int) and value >= (1 if name == "samples" else 0)):
            fail(f"{name} must be an integer >= {1 if name == 'samples' else 0}, got {value!r}")
    for name in ("duration_s", "success_threshold_px", "camera_frame_rate_hz"):
        value = getattr(spec, name)
        if not (math.isfinite(value) and value > 0):
            fail(f"{name} must be a positive number, got {value!r}")
    if not (math.isfinite(spec.workspace_max_distance_m) and spec.workspace_max_distance_m >= 0):
        fail(f"workspace_max_distance_m must be >= 0 m (0 = no bound), got {spec.workspace_max_distance_m!r}")
    p = spec.initial_pose
    if p.mode not in PoseMode.ALL:
        fail(f"initial_pose.mode must be one of {', '.join(PoseMode.ALL)}, got {p.mode!r}")
    if p.axis not in AxisDistribution.ALL:
        fail(f"initial_pose.axis must be one of {', '.join(AxisDistribution.ALL)}, got {p.axis!r}")
    if len(p.fixed_axis) != 3 or not all(math.isfinite(v) for v in p.fixed_axis) or not any(p.fixed_axis):
        fail(f"initial_pose.fixed_axis must be a non-zero 3-vector, got {p.fixed_axis!r}")
    if len(p.translation_m) != 3 or not all(math.isfinite(v) and v >= 0 for v in p.translation_m):
        fail(f"initial_pose.translation_m must hold 3 half-ranges >= 0 (m), got {p.translation_m!r}")
    if not (math.isfinite(p.feature_margin_px) and p.feature_margin_px >= 0):
        fail(f"initial_pose.feature_margin_px must be >= 0 px, got {p.feature_margin_px!r}")
    if not (math.isfinite(p.max_view_angle_deg) and 0 < p.max_view_angle_deg <= 90):
        fail(f"initial_pose.max_view_angle_deg must be in (0, 90] deg (90 = no limit), got {p.max_view_angle_deg!r}")
    if not (isinstance(p.max_attempts, int) and p.max_attempts >= 1):
        fail(f"initial_pose.max_attempts must be an integer >= 1, got {p.max_attempts!r}")
    q = spec.perturbations
    for message in (
        _range(p.rotation_deg, "initial_pose.rotation_deg", 0.0, 180.0, " deg"),
        _range(q.pixel_noise_px, "perturbations.pixel_noise_px", 0.0, 50.0, " px"),
        _range(q.focal_length_error, "perturbations.focal_length_error", -0.49, 0.49),
        _range(q.principal_point_offset_px, "perturbations.principal_point_offset_px", -200.0, 200.0, " px"),
        _range(q.z1_hat_error, "perturbations.z1_hat_error", -0.95, 10.0),
        _range(q.board_tilt_deg, "perturbations.board_tilt_deg", 0.0, 80.0, " deg"),
        _range(q.tag_dropout, "perturbations.tag_dropout", 0.0, 0.99),
        _range(q.target_scale, "perturbations.target_scale", 0.05, 20.0),
        _range(q.frame_rate_hz, "perturbations.frame_rate_hz", 0.1, 10000.0, " Hz") if q.frame_rate_hz else None,
    ):
        if message:
            fail(message)
    levels = q.pixel_noise_levels_px
    if not all(isinstance(v, (int, float)) and math.isfinite(v) and 0 <= v <= 50 for v in levels):
        fail(f"perturbations.pixel_noise_levels_px must be noise levels in [0, 50] px, got {levels!r}")
    if levels and max(q.pixel_noise_px) > 0:
        fail("perturbations.pixel_noise_levels_px and perturbations.pixel_noise_px are exclusive: give the levels "
             "and leave pixel_noise_px at [0, 0]")
    names = [v.name for v in spec.variants]
    if len(set(names)) != len(names) or not all(n and n.replace("_", "").replace("-", "").isalnum() for n in names):
        fail(f"variants need distinct names of letters, digits, '_' or '-', got {names!r}")
    return spec


def load_spec(path: str | Path, *, samples: int | None = None, seed: int | None = None) -> CampaignSpec:
    """Load and check the spec file ``path`` (``samples`` / ``seed`` override its fields);
    a relative ``scenario`` path is made relative to the spec's folder."""
    p = Path(path)
    if not p.is_file():
        raise CampaignSpecError(f"campaign spec {str(p)!r} does not exist")
    try:
        data = yaml_load(filename=str(p))
    except Exception as err:
        raise CampaignSpecError(f"campaign spec {p}: cannot read it as YAML: "
                                f"{(str(err).strip().splitlines() or [type(err).__name__])[0]}") from None
    try:
        check_yaml_fields(data, CampaignSpec)
        spec = yaml_load_typed(schema=CampaignSpec, filename=str(p), defaults=CampaignSpec())
    except ScenarioError as err:
        raise CampaignSpecError(f"campaign spec {p}: {str(err).replace('the scenario', 'the spec')}") from None
    except Exception as err:
        raise CampaignSpecError(f"campaign spec {p}: {err}") from None
    if samples is not None:
        spec.samples = samples
    if seed is not None:
        spec.seed = seed
    spec.scenario = _resolve(spec.scenario, p.parent)
    for v in spec.variants:
        v.scenario = _resolve(v.scenario, p.parent) if v.scenario else ""
    return check_spec(spec)


def base_scenario(spec: CampaignSpec, variant: CampaignVariant | None = None) -> Scenario:
    """The spec's base scenario with its overlay (then the variant's), robot and run settings
    applied (before any sample's pose or perturbation)."""
    field = f"variants[{variant.name}]." if variant is not None and variant.scenario else ""
    try:
        s = copy.deepcopy(get_scenario(variant.scenario if field else spec.scenario))
    except ScenarioError as err:
        raise CampaignSpecError(f"campaign spec {field}scenario: {err}") from None
    overlays = [("overlay", spec.overlay)] + ([(f"variants[{variant.name}].overlay", variant.overlay)] if variant else [])
    for name, text in overlays:
        if text.strip():
            try:
                s = apply_overlay(s, text, f"campaign spec {name}")
            except ScenarioError as err:
                raise CampaignSpecError(f"campaign spec {name}: {err}") from None
    s.robot.kind = spec.robot
    s.duration_s = spec.duration_s
    s.convergence_threshold_px = spec.success_threshold_px
    s.camera.frame_rate_hz = spec.camera_frame_rate_hz
    return s


def dump_spec(spec: CampaignSpec) -> str:
    """The spec as YAML (every field: the record of what a campaign folder holds)."""
    return yaml_dump_typed(spec)


def spec_differences(a: CampaignSpec, b: CampaignSpec, prefix: str = "") -> list[str]:
    """Dotted names of the fields where ``a`` and ``b`` differ."""
    out = []
    for name in a.__dataclass_fields__:
        x, y = getattr(a, name), getattr(b, name)
        if hasattr(x, "__dataclass_fields__"):
            out += spec_differences(x, y, f"{prefix}{name}.")
        elif x != y:
            out.append(f"{prefix}{name}")
    return out


__all__ = ["CampaignSpecError", "base_scenario", "check_spec", "dump_spec", "load_spec", "spec_differences"]
