"""The default Meshcat view of an arm run: from above and in front of the board, so the
arm, the camera and the printed face of the board are all in sight (not the viewer's own
default at table height, which shows the board edge-on)."""

from __future__ import annotations

import numpy as np

from ..scenarios import Scenario

# Where the viewer stands relative to the board centre: beyond the board as seen from the
# robot base, turned 35° sideways, 0.8 m up, m.
VIEW_DISTANCE_M = 0.9
VIEW_HEIGHT_M = 0.8
VIEW_SIDE_DEG = 35.0


def default_view(scenario: Scenario) -> tuple[np.ndarray, np.ndarray]:
    """(camera position, look-at point) in the world (robot base) frame, m."""
    board = np.mean(scenario.target_points_world(), axis=0)
    away = board[:2] / max(np.linalg.norm(board[:2]), 1e-9)  # from the base towards the board
    c, s = np.cos(np.radians(VIEW_SIDE_DEG)), np.sin(np.radians(VIEW_SIDE_DEG))
    side = np.array([c * away[0] - s * away[1], s * away[0] + c * away[1]])
    eye = np.r_[board[:2] + VIEW_DISTANCE_M * side, board[2] + VIEW_HEIGHT_M]
    target = np.r_[0.5 * board[:2], board[2] + 0.3]  # between the base and the board, above the table
    return eye, target


def set_default_view(meshcat, scenario: Scenario) -> None:
    """Point Meshcat's default camera at the scene of ``scenario`` (before the HTML is written)."""
    eye, target = default_view(scenario)
    meshcat.SetCameraPose(eye, target)


__all__ = ["default_view", "set_default_view"]
