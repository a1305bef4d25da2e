"""Scenarios: the schema (dataclasses for ``yaml_load_typed``), their validation, the
built-in scenarios, and YAML I/O with overlays."""

from .builtins import builtin_scenarios, iiwa_variant, stress_scenarios, transform_from_rigid, transform_from_xyz_rpy
from .io import apply_overlay, apply_overlay_file, dump_scenario, get_scenario, load_scenario, overlay_from_assignment
from .schema import (
                     BaselineConfig,
                     CameraConfig,
                     GainsConfig,
                     RobotConfig,
                     Scenario,
                     ScenarioError,
                     SpeedLimitsConfig,
                     TargetConfig,
)
from .validation import validate

__all__ = ["BaselineConfig", "CameraConfig", "GainsConfig", "RobotConfig", "Scenario", "ScenarioError",
           "SpeedLimitsConfig", "TargetConfig", "apply_overlay", "apply_overlay_file", "builtin_scenarios",
           "dump_scenario", "get_scenario", "iiwa_variant", "load_scenario", "overlay_from_assignment",
           "stress_scenarios", "transform_from_rigid", "transform_from_xyz_rpy", "validate"]
