"""The planar target as visual geometry: a white board with one coloured disc centred on
each target point, for rendering (RgbdSensor) and for Meshcat."""

from __future__ import annotations

import numpy as np
from pydrake.geometry import Box, Cylinder
from pydrake.math import RigidTransform
from pydrake.multibody.plant import MultibodyPlant

# Colour of the disc on point i (RGB in 0..1); MarkerDetector classifies pixels by these.
MARKER_COLORS = [(0.9, 0.1, 0.1), (0.1, 0.75, 0.1), (0.1, 0.2, 0.95), (0.95, 0.85, 0.1)]
# The board extends this far beyond the points' bounding box, m.
BOARD_MARGIN_M = 0.03
# Board thickness and disc height, m. The discs sit 0.1 mm above the printed face (z = 0).
BOARD_THICKNESS_M = 0.005
MARKER_HEIGHT_M = 0.0002


def add_target_board(plant: MultibodyPlant, X_WT: RigidTransform, points_T, marker_radius_m: float) -> None:
    """Register the board and the 4 discs on the world body of ``plant`` (before Finalize).

    ``X_WT``: pose of the target frame T in the world; ``points_T``: the 4 target points
    in T (m, on the plane z = 0, which is the board's printed face; its normal +z_T points
    towards the cameras); ``marker_radius_m``: disc radius, m.
    """
    pts = np.asarray(points_T, dtype=float)
    lo, hi = pts[:, :2].min(axis=0) - BOARD_MARGIN_M, pts[:, :2].max(axis=0) + BOARD_MARGIN_M
    centre = np.r_[(lo + hi) / 2, -BOARD_THICKNESS_M / 2]
    world = plant.world_body()
    plant.RegisterVisualGeometry(world, X_WT.multiply(RigidTransform(centre)), Box(*(hi - lo), BOARD_THICKNESS_M),
                                 "target_board", np.array([0.95, 0.95, 0.95, 1.0]))
    for i, (p, rgb) in enumerate(zip(pts, MARKER_COLORS)):
        plant.RegisterVisualGeometry(world, X_WT.multiply(RigidTransform(p + [0, 0, 0.0001])),
                                     Cylinder(marker_radius_m, MARKER_HEIGHT_M), f"target_marker_{i + 1}",
                                     np.array([*rgb, 1.0]))


__all__ = ["BOARD_MARGIN_M", "MARKER_COLORS", "add_target_board"]
