"""The scenario's target as visual geometry: the coloured discs or the AprilTag board."""

from __future__ import annotations

from pydrake.multibody.plant import MultibodyPlant

from ..kinds import TargetKind
from ..scenarios import Scenario
from ..vision.target_board import add_tag_board, add_target_board


def add_scenario_target(plant: MultibodyPlant, s: Scenario) -> None:
    """Register ``s.target`` on the world body of ``plant`` at ``target.pose`` (before Finalize)."""
    X_WT = s.target.pose.GetDeterministicValue()
    if s.target.kind == TargetKind.APRILTAG_BOARD:
        add_tag_board(plant, X_WT, s.target.board.layout(), s.target.board.margin_m)
    else:
        add_target_board(plant, X_WT, s.target.points, s.target.marker_radius_m)


__all__ = ["add_scenario_target"]
